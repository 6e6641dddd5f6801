#pragma once
// Binary records: appending values, reading them back with every read checked against the bytes
// left, and the FNV-1a hash used for cache keys and model checksums. Values are stored in the
// machine's byte order (little-endian on every machine this project builds for).

#include <cstdint>
#include <cstring>
#include <string>
#include <string_view>
#include <type_traits>

namespace decouple {

/// 64-bit FNV-1a of `size` bytes, continuing from `seed` (fine for keys and corruption checks, not
/// a cryptographic hash).
inline std::uint64_t fnv1a(const void* data, std::size_t size, std::uint64_t seed = 0xcbf29ce484222325ull) {
  const auto* p = static_cast<const unsigned char*>(data);
  std::uint64_t h = seed;
  for (std::size_t i = 0; i < size; ++i) {
    h ^= p[i];
    h *= 0x100000001b3ull;
  }
  return h;
}

/// Appends the bytes of a trivially copyable value.
template <class T>
void put_bytes(std::string& out, const T& v) {
  static_assert(std::is_trivially_copyable_v<T>);
  out.append(reinterpret_cast<const char*>(&v), sizeof v);
}

/// Reads from a byte buffer; every read fails (returns false, reads nothing) when too few bytes are
/// left, so a truncated or hostile record can never read past its end.
class ByteReader {
 public:
  explicit ByteReader(std::string_view data) : data_(data) {}
  template <class T>
  bool get(T& v) {
    static_assert(std::is_trivially_copyable_v<T>);
    if (left() < sizeof(T)) return false;
    std::memcpy(&v, data_.data() + pos_, sizeof(T));
    pos_ += sizeof(T);
    return true;
  }
  bool bytes(std::size_t n, std::string_view& out) {
    if (left() < n) return false;
    out = data_.substr(pos_, n);
    pos_ += n;
    return true;
  }
  std::size_t left() const { return data_.size() - pos_; }

 private:
  std::string_view data_;
  std::size_t pos_ = 0;
};

}  // namespace decouple
