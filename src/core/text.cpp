#include "core/text.h"

#include <cstdlib>

namespace decouple {

std::string shortest_text(double v) {
  // The shortest %g that reads back; fixed notation wins over a shorter exponent form up to 12
  // characters (100000, not 1e+05).
  std::string shortest, fixed;
  char buffer[64];
  for (int digits = 1; digits <= 17; ++digits) {
    std::snprintf(buffer, sizeof buffer, "%.*g", digits, v);
    if (std::strtod(buffer, nullptr) != v) continue;
    const std::string text = buffer;
    if (shortest.empty() || text.size() < shortest.size()) shortest = text;
    if (text.find('e') == std::string::npos && text.size() <= 12 && (fixed.empty() || text.size() < fixed.size())) fixed = text;
  }
  if (!fixed.empty()) return fixed;
  return shortest.empty() ? buffer : shortest;  // NaN never reads back equal
}

std::string yaml_quoted(const std::string& text) {
  std::string out = "\"";
  for (const char c : text) {
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (static_cast<unsigned char>(c) < 0x20) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\x%02x", static_cast<unsigned char>(c));
      out += buf;
    } else {
      out += c;
    }
  }
  return out + "\"";
}

}  // namespace decouple
