// libFuzzer target: the BVH file reader, then the writer and the reader again on what it accepted
// (a clip the reader takes must survive a round trip without a crash or a different shape).
#include "motion/bvh.h"

#include <cstdint>
#include <cstdlib>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  decouple::Result<decouple::Clip> clip = decouple::parse_bvh(text, "fuzz.bvh");
  if (!clip.ok()) return 0;
  const std::string written = decouple::format_bvh(clip.value());
  decouple::Result<decouple::Clip> again = decouple::parse_bvh(written, "written.bvh");
  // The writer's output of a clip the reader took must read back with the same shape.
  if (!again.ok() || again.value().num_frames != clip.value().num_frames || again.value().num_joints() != clip.value().num_joints())
    std::abort();
  return 0;
}
