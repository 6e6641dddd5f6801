#include "core/text.h"

#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <string_view>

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

char* write_fixed(char* at, double v, int decimals, bool trim) {
  static constexpr double kScale[] = {1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16, 1e17};
  static constexpr std::uint64_t kPower[] = {1ull,
                                             10ull,
                                             100ull,
                                             1000ull,
                                             10000ull,
                                             100000ull,
                                             1000000ull,
                                             10000000ull,
                                             100000000ull,
                                             1000000000ull,
                                             10000000000ull,
                                             100000000000ull,
                                             1000000000000ull,
                                             10000000000000ull,
                                             100000000000000ull,
                                             1000000000000000ull,
                                             10000000000000000ull,
                                             100000000000000000ull};
  if (decimals >= 0 && decimals <= 17 && std::isfinite(v)) {
    // v * 10^d = p + e exactly (e from the fused multiply-add), so rounding p + e to an integer is
    // rounding the exact value: below 2^50, |e| <= 1/8 and one step from nearbyint(p) suffices.
    const double s = kScale[decimals];
    const double p = v * s;
    if (std::abs(p) < 1125899906842624.0) {
      const double e = std::fma(v, s, -p);
      double n = std::nearbyint(p);
      const double rest = (p - n) + e;
      if (std::abs(std::abs(rest) - 0.5) > 1e-9) {  // a tie (or near one) goes to to_chars below
        if (rest > 0.5) n += 1.0;
        if (rest < -0.5) n -= 1.0;
        const std::uint64_t u = static_cast<std::uint64_t>(std::abs(n));
        // A division by a constant compiles to a multiply; by a table entry it is a slow divide,
        // so the counts of decimals files use are spelt out.
        std::uint64_t whole;
        switch (decimals) {
          case 3:
            whole = u / 1000u;
            break;
          case 5:
            whole = u / 100000u;
            break;
          case 6:
            whole = u / 1000000u;
            break;
          default:
            whole = u / kPower[decimals];
        }
        const std::uint64_t fraction = u - whole * kPower[decimals];
        if (trim && u == 0) {  // "-0.000" trimmed is "0"
          *at = '0';
          return at + 1;
        }
        *at = '-';  // kept only for a negative value (no branch on the sign)
        at += std::signbit(v) ? 1 : 0;
        static constexpr char kPairs[] =
            "0001020304050607080910111213141516171819202122232425262728293031323334353637383940414243444546474849"
            "5051525354555657585960616263646566676869707172737475767778798081828384858687888990919293949596979899";
        if (whole < 10) {
          *at++ = static_cast<char>('0' + whole);
        } else if (whole < 100) {
          std::memcpy(at, &kPairs[2 * whole], 2);
          at += 2;
        } else {
          at = std::to_chars(at, at + 24, whole).ptr;
        }
        if (decimals == 0) return at;
        *at++ = '.';
        if (decimals == 6) {
          // Three independent pairs: two short division chains instead of one of three.
          const auto f = static_cast<std::uint32_t>(fraction);
          const std::uint32_t high = f / 10000u, low4 = f - high * 10000u, middle = low4 / 100u, low = low4 - middle * 100u;
          std::memcpy(at, &kPairs[2 * high], 2);
          std::memcpy(at + 2, &kPairs[2 * middle], 2);
          std::memcpy(at + 4, &kPairs[2 * low], 2);
        } else {
          // Two digits per division, right to left (the division by 100 compiles to a multiply).
          char* digit = at + decimals;
          std::uint64_t left = fraction;
          for (; digit - at >= 2; left /= 100) {
            digit -= 2;
            std::memcpy(digit, &kPairs[2 * (left % 100)], 2);
          }
          if (digit > at) *--digit = static_cast<char>('0' + left % 10);
        }
        char* end = at + decimals;
        if (trim) {  // trailing zeros, then a bare point
          while (end > at && end[-1] == '0') --end;
          if (end == at) --end;
        }
        at = end;
        return at;
      }
    }
  }
  char buf[kFixedTextCapacity];
  char* end = nullptr;
  bool fixed = true;
  auto [ptr, ec] = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::fixed, decimals);
  end = ptr;
  if (ec != std::errc()) {  // a NaN, an infinity or a precision too long: the shortest exact form
    end = std::to_chars(buf, buf + sizeof buf, v).ptr;
    fixed = false;
  }
  std::string_view text(buf, end - buf);
  if (trim && fixed) {
    if (text.find('.') != std::string_view::npos) {
      while (text.back() == '0') text.remove_suffix(1);
      if (text.back() == '.') text.remove_suffix(1);
    }
    if (text == "-0") text = "0";
  }
  std::memcpy(at, text.data(), text.size());
  return at + text.size();
}

void append_fixed(std::string& out, double v, int decimals, bool trim) {
  char buf[kFixedTextCapacity];
  out.append(buf, write_fixed(buf, v, decimals, trim));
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
