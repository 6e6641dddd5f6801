#pragma once
// What the machine lets this process use, for refusing work that cannot fit before it starts.

#include "core/result.h"

#include <cstdint>
#include <string>

namespace decouple {

/// Bytes of memory this process can still get: the kernel's MemAvailable (free memory plus
/// reclaimable caches), lowered to what is left under a cgroup memory limit when one is set
/// (containers, systemd slices). 0 when neither can be read (then callers should not refuse).
std::uint64_t available_memory_bytes();

/// A memory size for messages: "740 MiB", "23.4 GiB".
std::string memory_text(double bytes);

/// Refuses work whose `estimated_bytes` exceed available_memory_bytes(): the message
/// "WHAT: error: needs about N, more than the M this machine has available" (with `hint` after
/// it) names the estimate and the machine's memory. Success when memory is unknown.
Status check_memory_estimate(const std::string& what, double estimated_bytes, const std::string& hint);

}  // namespace decouple
