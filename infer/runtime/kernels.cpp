#include "runtime/kernels.h"

#include <Eigen/Core>

#include <algorithm>
#include <array>
#include <utility>

#if defined(__x86_64__) || defined(__i386__)
#define DECOUPLE_X86 1
#include <cpuid.h>
#include <immintrin.h>
#endif

namespace decouple::kernels {

namespace {

CpuFeatures detect() {
  CpuFeatures f;
#ifdef DECOUPLE_X86
  unsigned a = 0, b = 0, c = 0, d = 0;
  if (!__get_cpuid(1, &a, &b, &c, &d)) return f;
  const bool fma = c & (1u << 12), osxsave = c & (1u << 27), avx = c & (1u << 28), f16c = c & (1u << 29);
  if (!osxsave || !avx) return f;
  // The OS must save the registers too: XCR0 bits 1-2 (xmm, ymm), 5-7 (opmask, zmm).
  unsigned xcr0_low = 0, xcr0_high = 0;
  __asm__ volatile("xgetbv" : "=a"(xcr0_low), "=d"(xcr0_high) : "c"(0));
  if ((xcr0_low & 0x6u) != 0x6u || __get_cpuid_max(0, nullptr) < 7) return f;
  __cpuid_count(7, 0, a, b, c, d);
  const unsigned max_subleaf = a;
  f.avx2_fma = (b & (1u << 5)) && fma;
  f.f16c = f16c;
  const bool avx512 = (b & (1u << 16)) && (b & (1u << 17)) && (b & (1u << 30)) && (b & (1u << 31));  // F, DQ, BW, VL
  f.avx512 = avx512 && f.avx2_fma && f.f16c && (xcr0_low & 0xe0u) == 0xe0u;
  if (f.avx512 && max_subleaf >= 1) {
    __cpuid_count(7, 1, a, b, c, d);
    f.avx512_bf16 = a & (1u << 5);
  }
#endif
  return f;
}

}  // namespace

const CpuFeatures& cpu_features() {
  static const CpuFeatures features = detect();
  return features;
}

bool supported(Isa isa, Element element) {
  const CpuFeatures& f = cpu_features();
  switch (isa) {
    case Isa::kAvx2:
      return f.avx2_fma && f.f16c && element != Element::kBFloat16;
    case Isa::kAvx512:
      return f.avx512 && (element != Element::kBFloat16 || f.avx512_bf16);
  }
  return false;
}

std::string isa_name(Isa isa) { return isa == Isa::kAvx512 ? "avx512" : "avx2"; }

PackedLayer pack(const float* weight, const float* bias, int out, int in, Isa isa, Element element) {
  PackedLayer l;
  l.isa = isa;
  l.element = element;
  l.in = in;
  l.out = out;
  l.lanes = isa == Isa::kAvx512 ? 16 : 8;
  l.cols = (in + 1) / 2 * 2;
  l.rows = (out + l.lanes - 1) / l.lanes * l.lanes;
  l.bias.assign(l.rows, 0.0f);
  std::copy(bias, bias + out, l.bias.begin());
  const std::size_t size = static_cast<std::size_t>(l.rows) * l.cols;
  if (element == Element::kFloat32)
    l.weights32.assign(size, 0.0f);
  else
    l.weights16.assign(size, 0);
  const int chunk_rows = 8 * l.lanes;
  for (int c0 = 0; c0 < l.rows; c0 += chunk_rows) {
    const int rows = std::min(chunk_rows, l.rows - c0);
    const std::size_t base = static_cast<std::size_t>(c0) * l.cols;
    for (int r = 0; r < std::min(rows, out - c0); ++r)
      for (int j = 0; j < in; ++j) {
        const float w = weight[static_cast<std::size_t>(c0 + r) * in + j];
        // float32 and float16: column j's rows are contiguous. bfloat16: column pair j/2's rows
        // are, each row's two columns side by side (what vdpbf16ps multiplies).
        switch (element) {
          case Element::kFloat32:
            l.weights32[base + static_cast<std::size_t>(j) * rows + r] = w;
            break;
          case Element::kFloat16:
            l.weights16[base + static_cast<std::size_t>(j) * rows + r] = Eigen::half(w).x;
            break;
          case Element::kBFloat16:
            l.weights16[base + static_cast<std::size_t>(j / 2) * 2 * rows + 2 * r + j % 2] =
                Eigen::numext::bit_cast<std::uint16_t>(Eigen::bfloat16(w));
            break;
        }
      }
  }
  return l;
}

#ifdef DECOUPLE_X86
namespace {

#define DECOUPLE_AVX2 __attribute__((target("avx2,fma,f16c")))
#define DECOUPLE_AVX512 __attribute__((target("avx512f,avx512dq,avx512bw,avx512vl,avx2,fma,f16c")))
#define DECOUPLE_AVX512_BF16 __attribute__((target("avx512f,avx512dq,avx512bw,avx512vl,avx512bf16,avx2,fma,f16c")))

// U vector registers of output rows for F frames. `w` is the first row's weight in column 0, `step`
// the elements from one column (bfloat16: column pair) to the next, x[f] the inputs, y[f] and `bias`
// start at the first row.
template <int U, int F, Element E>
DECOUPLE_AVX512 void rows_avx512(const void* w, int step, int cols, const float* const* x, float* const* y, const float* bias) {
  __m512 acc[F][U];
  for (int u = 0; u < U; ++u) {
    const __m512 b = _mm512_loadu_ps(bias + 16 * u);
    for (int f = 0; f < F; ++f) acc[f][u] = b;
  }
  for (int j = 0; j < cols; ++j) {
    __m512 wj[U];
    for (int u = 0; u < U; ++u) {
      if constexpr (E == Element::kFloat16)
        wj[u] =
            _mm512_cvtph_ps(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(static_cast<const std::uint16_t*>(w) + j * step + 16 * u)));
      else
        wj[u] = _mm512_loadu_ps(static_cast<const float*>(w) + j * step + 16 * u);
    }
    for (int f = 0; f < F; ++f) {
      const __m512 xj = _mm512_set1_ps(x[f][j]);
      for (int u = 0; u < U; ++u) acc[f][u] = _mm512_fmadd_ps(wj[u], xj, acc[f][u]);
    }
  }
  for (int f = 0; f < F; ++f)
    for (int u = 0; u < U; ++u) _mm512_storeu_ps(y[f] + 16 * u, acc[f][u]);
}

// bfloat16: x[f] are the inputs as bfloat16 pairs (column 2p in the low half of word p).
template <int U, int F>
DECOUPLE_AVX512_BF16 void rows_bf16(const void* w, int step, int pairs, const std::uint32_t* const* x, float* const* y, const float* bias) {
  __m512 acc[F][U];
  for (int u = 0; u < U; ++u) {
    const __m512 b = _mm512_loadu_ps(bias + 16 * u);
    for (int f = 0; f < F; ++f) acc[f][u] = b;
  }
  for (int p = 0; p < pairs; ++p) {
    __m512bh wp[U];
    for (int u = 0; u < U; ++u) wp[u] = (__m512bh)_mm512_loadu_si512(static_cast<const std::uint16_t*>(w) + p * step + 32 * u);
    for (int f = 0; f < F; ++f) {
      const __m512bh xp = (__m512bh)_mm512_set1_epi32(static_cast<int>(x[f][p]));
      for (int u = 0; u < U; ++u) acc[f][u] = _mm512_dpbf16_ps(acc[f][u], wp[u], xp);
    }
  }
  for (int f = 0; f < F; ++f)
    for (int u = 0; u < U; ++u) _mm512_storeu_ps(y[f] + 16 * u, acc[f][u]);
}

DECOUPLE_AVX512_BF16 void to_bfloat16(const float* x, int cols, std::uint32_t* pairs) {
  for (int j = 0; j < cols; j += 16) {
    const __mmask16 m = static_cast<__mmask16>(cols - j >= 16 ? 0xffff : (1u << (cols - j)) - 1);
    const __m256bh h = _mm512_cvtneps_pbh(_mm512_maskz_loadu_ps(m, x + j));
    _mm256_mask_storeu_epi16(reinterpret_cast<std::uint16_t*>(pairs) + j, m, (__m256i)h);
  }
}

template <int U, Element E>
DECOUPLE_AVX2 void rows_avx2(const void* w, int step, int cols, const float* const* x, float* const* y, const float* bias) {
  __m256 acc[U];
  for (int u = 0; u < U; ++u) acc[u] = _mm256_loadu_ps(bias + 8 * u);
  for (int j = 0; j < cols; ++j) {
    const __m256 xj = _mm256_set1_ps(x[0][j]);
    for (int u = 0; u < U; ++u) {
      __m256 wj;
      if constexpr (E == Element::kFloat16)
        wj = _mm256_cvtph_ps(_mm_loadu_si128(reinterpret_cast<const __m128i*>(static_cast<const std::uint16_t*>(w) + j * step + 8 * u)));
      else
        wj = _mm256_loadu_ps(static_cast<const float*>(w) + j * step + 8 * u);
      acc[u] = _mm256_fmadd_ps(wj, xj, acc[u]);
    }
  }
  for (int u = 0; u < U; ++u) _mm256_storeu_ps(y[0] + 8 * u, acc[u]);
}

// Tables of the kernels by register count U = 1..8 (index U - 1).
using RowsFn = void (*)(const void*, int, int, const float* const*, float* const*, const float*);
using RowsBf16Fn = void (*)(const void*, int, int, const std::uint32_t* const*, float* const*, const float*);
template <int F, Element E, int... U>
constexpr std::array<RowsFn, sizeof...(U)> avx512_table(std::integer_sequence<int, U...>) {
  return {&rows_avx512<U + 1, F, E>...};
}
template <int F, int... U>
constexpr std::array<RowsBf16Fn, sizeof...(U)> bf16_table(std::integer_sequence<int, U...>) {
  return {&rows_bf16<U + 1, F>...};
}
template <Element E, int... U>
constexpr std::array<RowsFn, sizeof...(U)> avx2_table(std::integer_sequence<int, U...>) {
  return {&rows_avx2<U + 1, E>...};
}
constexpr int kChunkRegisters = 8;  // a chunk's rows: 8 registers (the single-frame kernels' accumulators)
constexpr int kGroupRegisters = 4;  // registers per call when kMaxFrames frames share the weights
const auto kAvx512F32 = avx512_table<1, Element::kFloat32>(std::make_integer_sequence<int, kChunkRegisters>());
const auto kAvx512F16 = avx512_table<1, Element::kFloat16>(std::make_integer_sequence<int, kChunkRegisters>());
const auto kAvx512F32Group = avx512_table<kMaxFrames, Element::kFloat32>(std::make_integer_sequence<int, kGroupRegisters>());
const auto kAvx512F16Group = avx512_table<kMaxFrames, Element::kFloat16>(std::make_integer_sequence<int, kGroupRegisters>());
const auto kBf16 = bf16_table<1>(std::make_integer_sequence<int, kChunkRegisters>());
const auto kBf16Group = bf16_table<kMaxFrames>(std::make_integer_sequence<int, kGroupRegisters>());
const auto kAvx2F32 = avx2_table<Element::kFloat32>(std::make_integer_sequence<int, kChunkRegisters>());
const auto kAvx2F16 = avx2_table<Element::kFloat16>(std::make_integer_sequence<int, kChunkRegisters>());

}  // namespace

void apply(const PackedLayer& l, int frames, const float* const* x, float* const* y, std::uint32_t* scratch) noexcept {
  const bool bf16 = l.element == Element::kBFloat16;
  const std::uint32_t* pairs[kMaxFrames] = {};
  if (bf16)
    for (int f = 0; f < frames; ++f) {
      std::uint32_t* p = scratch + static_cast<std::size_t>(f) * (l.cols / 2);
      to_bfloat16(x[f], l.cols, p);
      pairs[f] = p;
    }
  const void* weights =
      l.element == Element::kFloat32 ? static_cast<const void*>(l.weights32.data()) : static_cast<const void*>(l.weights16.data());
  const std::size_t element_size = l.element == Element::kFloat32 ? sizeof(float) : sizeof(std::uint16_t);
  const int per_register = bf16 ? 2 * l.lanes : l.lanes;  // weights per register per column (pair)
  const int chunk_rows = kChunkRegisters * l.lanes;
  float* yc[kMaxFrames] = {};
  for (int c0 = 0; c0 < l.rows; c0 += chunk_rows) {
    const int rows = std::min(chunk_rows, l.rows - c0);
    const int registers = rows / l.lanes;
    const int step = bf16 ? 2 * rows : rows;
    const int columns = bf16 ? l.cols / 2 : l.cols;
    const char* chunk = static_cast<const char*>(weights) + static_cast<std::size_t>(c0) * l.cols * element_size;
    const float* bias = l.bias.data() + c0;
    // All frames at once in groups of up to kGroupRegisters registers, when the kernels have it;
    // otherwise one frame at a time over the whole chunk. Either way each output's sum runs over
    // the columns in order, so the results are the same.
    if (frames == kMaxFrames && l.isa == Isa::kAvx512) {
      for (int u0 = 0; u0 < registers; u0 += kGroupRegisters) {
        const int u = std::min(kGroupRegisters, registers - u0);
        const void* w = chunk + static_cast<std::size_t>(u0) * per_register * element_size;
        for (int f = 0; f < frames; ++f) yc[f] = y[f] + c0 + u0 * l.lanes;
        const float* b = bias + u0 * l.lanes;
        if (bf16)
          kBf16Group[u - 1](w, step, columns, pairs, yc, b);
        else
          (l.element == Element::kFloat16 ? kAvx512F16Group : kAvx512F32Group)[u - 1](w, step, columns, x, yc, b);
      }
      continue;
    }
    for (int f = 0; f < frames; ++f) {
      yc[0] = y[f] + c0;
      if (bf16)
        kBf16[registers - 1](chunk, step, columns, &pairs[f], yc, bias);
      else if (l.isa == Isa::kAvx512)
        (l.element == Element::kFloat16 ? kAvx512F16 : kAvx512F32)[registers - 1](chunk, step, columns, &x[f], yc, bias);
      else
        (l.element == Element::kFloat16 ? kAvx2F16 : kAvx2F32)[registers - 1](chunk, step, columns, &x[f], yc, bias);
    }
  }
}

#else

void apply(const PackedLayer&, int, const float* const*, float* const*, std::uint32_t*) noexcept {}  // never called: nothing is supported

#endif

}  // namespace decouple::kernels
