#include "core/machine.h"

#include "core/text.h"

#include <algorithm>
#include <fstream>
#include <sstream>

namespace decouple {
namespace {

// The first number in the file at `path`, or 0 when it is missing or says "max".
std::uint64_t read_number(const std::string& path) {
  std::ifstream in(path);
  std::uint64_t v = 0;
  return (in >> v) ? v : 0;
}

}  // namespace

std::uint64_t available_memory_bytes() {
  std::uint64_t available = 0;
  std::ifstream meminfo("/proc/meminfo");
  for (std::string line; std::getline(meminfo, line);) {
    if (line.rfind("MemAvailable:", 0) != 0) continue;
    std::istringstream fields(line.substr(13));
    std::uint64_t kib = 0;
    if (fields >> kib) available = kib * 1024;
    break;
  }
  // A cgroup limit: v2 ("0::PATH", memory.max) or v1 ("N:memory:PATH", memory.limit_in_bytes).
  std::ifstream cgroup("/proc/self/cgroup");
  for (std::string entry; std::getline(cgroup, entry);) {
    std::string limit_file, usage_file;
    if (entry.rfind("0::", 0) == 0) {
      const std::string dir = "/sys/fs/cgroup" + entry.substr(3);
      limit_file = dir + "/memory.max";
      usage_file = dir + "/memory.current";
    } else if (const auto at = entry.find(":memory:"); at != std::string::npos) {
      const std::string dir = "/sys/fs/cgroup/memory" + entry.substr(at + 8);
      limit_file = dir + "/memory.limit_in_bytes";
      usage_file = dir + "/memory.usage_in_bytes";
    } else {
      continue;
    }
    const std::uint64_t limit = read_number(limit_file), used = read_number(usage_file);
    if (limit > 0 && limit > used) available = available == 0 ? limit - used : std::min(available, limit - used);
  }
  return available;
}

std::string memory_text(double bytes) {
  constexpr double kMiB = 1024.0 * 1024.0, kGiB = 1024.0 * kMiB;
  if (bytes >= kGiB) return number_text(bytes / kGiB, 3) + " GiB";
  return number_text(std::max(1.0, bytes / kMiB), 3) + " MiB";
}

Status check_memory_estimate(const std::string& what, double estimated_bytes, const std::string& hint) {
  const std::uint64_t available = available_memory_bytes();
  if (available == 0 || estimated_bytes <= static_cast<double>(available)) return Status::success();
  return error_at(what, "needs about " + memory_text(estimated_bytes) + " of memory, more than the " +
                            memory_text(static_cast<double>(available)) + " this machine has available" +
                            (hint.empty() ? "" : "; " + hint));
}

}  // namespace decouple
