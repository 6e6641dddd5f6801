// libFuzzer target: the live stream's readers, as `decouple stream` uses them: the header up to the
// Frame Time line (parse_bvh_header), then every following line through one BvhLineReader.
#include "motion/bvh.h"

#include <cstdint>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  const std::size_t frame_time = text.find("Frame Time");
  if (frame_time == std::string_view::npos) return 0;
  const std::size_t header_end = text.find('\n', frame_time);
  const std::string_view header = text.substr(0, header_end == std::string_view::npos ? text.size() : header_end + 1);
  decouple::Result<decouple::BvhHeader> parsed = decouple::parse_bvh_header(header, "stdin");
  if (!parsed.ok()) return 0;
  const decouple::Skeleton& skeleton = parsed.value().skeleton;
  std::vector<decouple::Quat> rotations(skeleton.size());
  std::vector<Eigen::Vector3d> translations(std::max(1, skeleton.translated_joint_count()));
  decouple::BvhLineReader reader(skeleton);
  int line_number = 0;
  for (std::size_t at = header.size(); at < text.size();) {
    std::size_t end = text.find('\n', at);
    if (end == std::string_view::npos) end = text.size();
    (void)reader.parse(text.substr(at, end - at), rotations.data(), translations.data(), "stdin", ++line_number);
    at = end + 1;
  }
  return 0;
}
