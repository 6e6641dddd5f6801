// libFuzzer target: the user's YAML files for the runtime (files/user_files.h). The input's first
// byte picks the reader ('a': an actor calibration, anything else: a joint map with or without a
// saved mapping); the rest is the file's text.
#include "files/user_files.h"

#include <cstdint>
#include <string>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const std::string text(reinterpret_cast<const char*>(data) + 1, size - 1);
  if (data[0] == 'a')
    (void)decouple::parse_actor(text, "fuzz.yaml");
  else
    (void)decouple::parse_joint_map(text, "fuzz.yaml");
  return 0;
}
