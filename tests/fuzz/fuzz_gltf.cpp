// libFuzzer target: the glTF reader (.glb and .gltf bytes through tinygltf, then the skeleton,
// accessors and samplers of formats/gltf.cpp), then the glTF writer and reader on what it
// accepted. The seeds are .glb and .gltf files the writer made from real clips cut short.
#include "core/file_io.h"
#include "formats/gltf.h"

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <unistd.h>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string input(reinterpret_cast<const char*>(data), size);
  decouple::Result<decouple::Clip> clip = decouple::parse_gltf(input, "fuzz.glb");
  if (!clip.ok()) return 0;
  // What the reader accepts the writer must write, and the reader read back with its shape.
  static const std::string path = "/tmp/fuzz_gltf_" + std::to_string(getpid()) + ".glb";
  const decouple::Status written = decouple::write_gltf({{"fuzz", &clip.value()}}, path);
  if (!written.ok()) {
    std::fprintf(stderr, "accepted but not written: %s\n", written.message().c_str());
    std::abort();
  }
  decouple::Result<decouple::Clip> again = decouple::read_gltf(path);
  if (!again.ok()) {
    std::fprintf(stderr, "written but not read back: %s\n", again.status().message().c_str());
    std::abort();
  }
  if (again.value().num_frames != clip.value().num_frames || again.value().num_joints() != clip.value().num_joints()) {
    std::fprintf(stderr, "read back as %d frames of %d joints, written %d of %d\n", again.value().num_frames, again.value().num_joints(),
                 clip.value().num_frames, clip.value().num_joints());
    std::abort();
  }
  return 0;
}
