// What the fuzz harnesses use to state a property: a failed check prints what was expected and aborts, which
// libFuzzer reports as a crash (with the input saved) and the replay test as a failure. Not assert(): the
// checks must hold in every build type, NDEBUG included.
#pragma once

#include <cstdio>
#include <cstdlib>

#define R2R_FUZZ_CHECK(cond, what)                                                                    \
  do {                                                                                                \
    if (!(cond)) {                                                                                    \
      std::fprintf(stderr, "%s:%d: fuzz property violated: %s (%s)\n", __FILE__, __LINE__, what, #cond); \
      std::abort();                                                                                   \
    }                                                                                                 \
  } while (false)
