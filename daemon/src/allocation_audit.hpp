// Counts heap allocations made by the plant thread, so that "the plant thread does not allocate on its path"
// is a measured fact (r2rctl status: plant.allocations) rather than a hope. This file's .cpp replaces the
// global operator new/delete of any binary that links r2rd_core: a thread-local flag decides whether an
// allocation is counted; the allocation itself goes to malloc as usual.
#pragma once

#include <cstdint>

namespace r2r::daemon {

// Count (or stop counting) the allocations of the calling thread.
void audit_allocations_on_this_thread(bool on);
// Allocations counted since the last reset.
std::int64_t audited_allocations();
void reset_audited_allocations();

}  // namespace r2r::daemon
