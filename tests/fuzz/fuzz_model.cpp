// libFuzzer target: the model file loader. Each input is decoded twice: as it is (the checksum
// rejects nearly every mutation) and with its checksum recomputed, so the fuzzer reaches the
// decoder's size, shape and consistency checks behind it; a model that loads is then verified
// against its references and run, as `decouple check` does.
#include "core/bytes.h"
#include "runtime/decoupler.h"
#include "runtime/model_file.h"

#include <cstdint>
#include <cstring>
#include <string>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::string bytes(reinterpret_cast<const char*>(data), size);
  (void)decouple::decode_model(bytes, "fuzz.dcm");
  constexpr std::size_t kHeader = 32;  // infer/FORMAT.md: magic, version, storage, size, checksum
  if (bytes.size() < kHeader) return 0;
  const std::uint64_t checksum = decouple::fnv1a(bytes.data() + kHeader, bytes.size() - kHeader);
  std::memcpy(&bytes[24], &checksum, sizeof checksum);
  const std::uint64_t payload = bytes.size() - kHeader;
  std::memcpy(&bytes[16], &payload, sizeof payload);
  (void)decouple::Decoupler::from_bytes(bytes, "fuzz.dcm");
  return 0;
}
