// libFuzzer target: the ASF skeleton reader, then the AMC motion reader on what it accepted, then
// the BVH writer and reader on the clip. The input is the ASF text, a line "%%AMC%%", then the AMC
// text (the seeds are real CMU pairs cut short).
#include "motion/asf_amc.h"
#include "motion/bvh.h"

#include <cstdint>
#include <cstdlib>
#include <string_view>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view input(reinterpret_cast<const char*>(data), size);
  const std::size_t split = input.find("%%AMC%%\n");
  const std::string_view asf_text = input.substr(0, split);
  const std::string_view amc_text = split == std::string_view::npos ? std::string_view() : input.substr(split + 8);
  decouple::Result<decouple::AsfSkeleton> asf = decouple::parse_asf(asf_text, "fuzz.asf");
  if (!asf.ok()) return 0;
  decouple::Result<decouple::Clip> clip = decouple::parse_amc(amc_text, asf.value(), 120.0, "fuzz.amc");
  if (!clip.ok()) return 0;
  // What the readers accept the writer must write, and the BVH reader read back with its shape.
  decouple::Result<decouple::Clip> again = decouple::parse_bvh(decouple::format_bvh(clip.value()), "written.bvh");
  if (!again.ok() || again.value().num_frames != clip.value().num_frames || again.value().num_joints() != clip.value().num_joints())
    std::abort();
  return 0;
}
