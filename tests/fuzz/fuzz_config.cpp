// libFuzzer target: the YAML config reader and the --set parser. The input's first line holds
// --set assignments separated by ';', the rest is the YAML document; the whole experiment config
// is read through its settings tables (ranges, choices, unknown keys), as decouple-train reads it
// before it resolves clip globs.
#include "config/config_reader.h"
#include "data/experiment.h"

#include <cstdint>
#include <sstream>
#include <string>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string input(reinterpret_cast<const char*>(data), size);
  const std::size_t newline = input.find('\n');
  const std::string sets = newline == std::string::npos ? "" : input.substr(0, newline);
  const std::string yaml = newline == std::string::npos ? input : input.substr(newline + 1);
  decouple::Result<decouple::ConfigMap> m = decouple::ConfigMap::parse(yaml, "fuzz.yaml");
  if (!m.ok()) return 0;
  std::istringstream list(sets);
  for (std::string assignment; std::getline(list, assignment, ';');)
    if (!m.value().apply_override(assignment).ok()) return 0;
  (void)decouple::read_experiment(m.value());
  return 0;
}
