// Fuzz target `state_file`: decode_state, the loader of the daemon's state file.
// Properties: any bytes either decode or are refused with a sentence; what decodes re-encodes to a file that
// decodes to the same state (encode is a fixed point after one round: encode(decode(encode(x))) == encode(x)).
#include <cstddef>
#include <cstdint>
#include <string>

#include "fuzz_check.hpp"
#include "state_store.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  r2r::daemon::PersistedState s;
  std::string why;
  if (!r2r::daemon::decode_state(bytes, &s, &why)) {
    R2R_FUZZ_CHECK(!why.empty(), "a refused state file comes with the reason");
    return 0;
  }
  const std::string once = r2r::daemon::encode_state(s);
  r2r::daemon::PersistedState again;
  std::string why2;
  R2R_FUZZ_CHECK(r2r::daemon::decode_state(once, &again, &why2), "an encoded state decodes");
  R2R_FUZZ_CHECK(r2r::daemon::encode_state(again) == once, "decode(encode(x)) encodes to the same bytes");
  R2R_FUZZ_CHECK(again.operations == s.operations && again.strategy_state == s.strategy_state &&
                     again.strategy.id == s.strategy.id && again.alarm == s.alarm,
                 "decode(encode(x)) keeps the operation count, the strategy and its state");
  return 0;
}
