#pragma once
// The runtime network: the stacked network of the model file evaluated one frame at a time
// (streaming, allocation-free) or many frames at once. On x86-64 CPUs with AVX2 or AVX-512 the layer
// products run in runtime/kernels (chosen at run time, in float32, float16 or bfloat16); elsewhere
// in Eigen, in float32. Immutable once built, so one Network serves any number of streams.

#include "core/enum_names.h"
#include "core/result.h"
#include "runtime/kernels.h"
#include "runtime/model_file.h"

#include <Eigen/Core>

#include <memory>
#include <string>
#include <string_view>
#include <vector>

namespace decouple {

/// The arithmetic of the layer products. float16: weights rounded to IEEE half and widened to
/// float32 for the products (F16C), float32 sums. bfloat16: weights and each layer's inputs rounded
/// to bfloat16, products summed in float32 (AVX-512 BF16). Without the CPU support a request falls
/// back to float32 (Network::precision says what runs).
enum class Precision { kFloat32, kFloat16, kBFloat16 };
/// "float32", "float16", "bfloat16".
template <>
const std::vector<const char*>& enum_names<Precision>();
inline std::string precision_name(Precision precision) { return enum_name(precision); }
/// Parses a precision_name; the error names `what` (an option or key) and lists the names.
Result<Precision> parse_precision(std::string_view text, const std::string& what);

/// The vector unit the layer products use, widest last.
enum class VectorUnit { kPortable, kAvx2, kAvx512 };
/// "portable (Eigen)", "avx2", "avx512".
template <>
const std::vector<const char*>& enum_names<VectorUnit>();
inline std::string vector_unit_name(VectorUnit unit) { return enum_name(unit); }

struct NetworkOptions {
  Precision precision = Precision::kFloat32;
  /// The widest unit to use (the CPU's widest that is at most this); tests pin narrower ones.
  VectorUnit max_unit = VectorUnit::kAvx512;
};

class Network {
 public:
  using RowMatrix = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

  /// Builds from a decoded model file (shapes were checked by decode_model).
  static std::shared_ptr<const Network> from(const ModelData& model, const NetworkOptions& options = {});

  int input_dim() const { return static_cast<int>(mean_.size()); }
  int output_dim() const { return output_dim_; }
  /// What runs: the requested precision, or float32 when this CPU lacks its instructions.
  Precision precision() const { return precision_; }
  VectorUnit unit() const { return unit_; }

  /// Per-stream scratch buffers for up to kernels::kMaxFrames frames, sized once; a stream owns one.
  struct Workspace {
    std::vector<Eigen::VectorXf> a, b;   // [frames] ping-pong activations, the widest layer (padded)
    std::vector<std::uint32_t> scratch;  // bfloat16 inputs
  };
  Workspace make_workspace() const;

  /// One frame: `features` [input_dim] raw (this normalises them with the training statistics),
  /// `out` [output_dim] the raw network output (unnormalised quaternion components). Does not
  /// allocate.
  void run(const float* features, float* out, Workspace& workspace) const noexcept;

  /// Many frames: `features` [frames, input_dim] raw, returns [frames, output_dim]. Each row equals
  /// what run gives for it.
  RowMatrix run_batch(const RowMatrix& features) const;

  /// The most frames run_frames takes at once (the kernels' frames per weight load).
  static constexpr int kMaxFrames = kernels::kMaxFrames;
  /// `frames` (1 to kMaxFrames) frames of a stream at once, each `features[f]` and `out[f]` as in
  /// run, each output equal to what run gives: the weights are read once for them all, so an
  /// offline pass over a take runs faster than frame by frame. Does not allocate.
  void run_frames(int frames, const float* const* features, float* const* out, Workspace& workspace) const noexcept;

 private:
  // `frames` (1 to kernels::kMaxFrames) frames through the packed layers.
  void run_packed(int frames, const float* const* features, float* const* out, Workspace& workspace) const noexcept;

  struct Layer {             // the Eigen path
    Eigen::MatrixXf weight;  // [out, in]
    RowMatrix weight_t;      // [in, out], for batches: Y = X * W^T with both row-major
    Eigen::VectorXf bias;    // [out]
  };
  std::vector<Layer> layers_;                 // VectorUnit::kPortable
  std::vector<kernels::PackedLayer> packed_;  // otherwise
  std::vector<char> tanh_;                    // per layer
  Eigen::VectorXf mean_, inv_std_;
  int output_dim_ = 0, widest_ = 0;
  Precision precision_ = Precision::kFloat32;
  VectorUnit unit_ = VectorUnit::kPortable;
};

/// Reruns the model's reference inputs and returns the largest absolute difference from the
/// LibTorch outputs stored beside them (the batch and the one-frame paths both).
double reference_error(const ModelData& model, const Network& network);

/// The largest reference_error accepted for a model stored in `storage` run in `precision`:
/// 1e-5 for float32 weights in float32, 5e-3 when weights are float16, 3e-2 in bfloat16.
double reference_tolerance(WeightStorage storage, Precision precision);

}  // namespace decouple
