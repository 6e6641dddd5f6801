#pragma once
// The runtime network's layer products, y = W x + b, on the widest vector unit this CPU has, chosen
// at run time: AVX-512 or AVX2 + FMA, in float32, float16 weights (F16C conversion, float32
// arithmetic) or bfloat16 dot products (AVX-512 BF16). The code for each instruction set is
// compiled with a function target attribute, so a portable build (DECOUPLE_NATIVE=OFF) carries every
// kernel and still runs on any x86-64 CPU; other CPUs use the Eigen path in network.cpp.
//
// Why columns: one frame's product is bound by reading the weights (every weight is used once), so
// the weights are stored in the order the kernel reads them: a layer is cut into chunks of up to 8
// vector registers of output rows; within a chunk, column j's rows are contiguous. The chunk's
// outputs stay in registers while the kernel walks the columns, broadcasting x[j] and adding
// W[:, j] x[j]: no horizontal sums, one pass over the weights, and each output's sum is taken in
// the same order whether one frame or several are computed at once (so a batch gives exactly the
// live path's numbers).

#include <cstdint>
#include <string>
#include <vector>

namespace decouple::kernels {

/// What the running CPU and OS support (CPUID, with XGETBV for the register state the OS saves).
struct CpuFeatures {
  bool avx2_fma = false;     ///< AVX2 and FMA
  bool f16c = false;         ///< float16 <-> float32 conversion
  bool avx512 = false;       ///< AVX-512 F, BW, VL and DQ with the OS saving the zmm state
  bool avx512_bf16 = false;  ///< AVX-512 BF16 (vdpbf16ps) on top of avx512
};
const CpuFeatures& cpu_features();

/// The vector unit a packed layer is laid out for.
enum class Isa { kAvx2, kAvx512 };
/// How weights are stored and multiplied.
enum class Element { kFloat32, kFloat16, kBFloat16 };

/// Whether this CPU can run `element` on `isa` (bfloat16 needs AVX-512 BF16; float16 needs F16C).
bool supported(Isa isa, Element element);

/// One layer in the kernels' order (see the top of this file).
struct PackedLayer {
  Isa isa = Isa::kAvx2;
  Element element = Element::kFloat32;
  int in = 0, out = 0;                   ///< the layer's widths
  int cols = 0;                          ///< `in` rounded up to even (bfloat16 multiplies pairs of columns)
  int rows = 0;                          ///< `out` rounded up to the vector width; rows past `out` are zero
  int lanes = 8;                         ///< floats per vector register: 8 (AVX2) or 16 (AVX-512)
  std::vector<float> weights32;          ///< float32 element
  std::vector<std::uint16_t> weights16;  ///< float16 or bfloat16 bits
  std::vector<float> bias;               ///< [rows], zero past `out`
};

/// Packs `weight` [out, in] row-major and `bias` [out] for `isa` and `element` (which must be
/// supported). float16 and bfloat16 round to nearest even.
PackedLayer pack(const float* weight, const float* bias, int out, int in, Isa isa, Element element);

/// Frames computed together by `apply` at most (they share each weight load).
constexpr int kMaxFrames = 4;

/// y[f] = W x[f] + b for `frames` frames (1 to kMaxFrames). Each x[f] holds `cols` floats (zero
/// past `in`) and each y[f] `rows` floats (written in full; zero past `out`). `scratch` holds
/// frames * cols / 2 words (the inputs rounded to bfloat16 pairs; unused otherwise). The layer must
/// be `supported`. Allocation-free.
void apply(const PackedLayer& layer, int frames, const float* const* x, float* const* y, std::uint32_t* scratch) noexcept;

/// "avx512", "avx2".
std::string isa_name(Isa isa);

}  // namespace decouple::kernels
