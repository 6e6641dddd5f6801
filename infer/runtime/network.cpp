#include "runtime/network.h"

#include <algorithm>

namespace decouple {

template <>
const std::vector<const char*>& enum_names<Precision>() {
  static const std::vector<const char*> names = {"float32", "float16", "bfloat16"};
  return names;
}

template <>
const std::vector<const char*>& enum_names<VectorUnit>() {
  static const std::vector<const char*> names = {"portable (Eigen)", "avx2", "avx512"};
  return names;
}

Result<Precision> parse_precision(std::string_view text, const std::string& what) {
  if (const std::optional<Precision> p = enum_from_name<Precision>(text)) return *p;
  return Error{what + ": unknown precision '" + std::string(text) + "' (float32, float16 or bfloat16)"};
}

namespace {

kernels::Element element_of(Precision p) {
  switch (p) {
    case Precision::kFloat16:
      return kernels::Element::kFloat16;
    case Precision::kBFloat16:
      return kernels::Element::kBFloat16;
    case Precision::kFloat32:
      break;
  }
  return kernels::Element::kFloat32;
}

// The widest unit at most `max` that runs float32 here.
VectorUnit widest_unit(VectorUnit max) {
  if (max >= VectorUnit::kAvx512 && kernels::supported(kernels::Isa::kAvx512, kernels::Element::kFloat32)) return VectorUnit::kAvx512;
  if (max >= VectorUnit::kAvx2 && kernels::supported(kernels::Isa::kAvx2, kernels::Element::kFloat32)) return VectorUnit::kAvx2;
  return VectorUnit::kPortable;
}

// Same call for every frame, whichever path computed it, so results do not depend on the path.
void activate(float* y, int n) {
  Eigen::Map<Eigen::ArrayXf> v(y, n);
  v = v.tanh();
}

}  // namespace

std::shared_ptr<const Network> Network::from(const ModelData& m, const NetworkOptions& options) {
  auto n = std::make_shared<Network>();
  n->unit_ = widest_unit(options.max_unit);
  const kernels::Isa isa = n->unit_ == VectorUnit::kAvx512 ? kernels::Isa::kAvx512 : kernels::Isa::kAvx2;
  n->precision_ =
      n->unit_ != VectorUnit::kPortable && kernels::supported(isa, element_of(options.precision)) ? options.precision : Precision::kFloat32;
  const NamedTensor& mean = *m.find("features.mean");
  const NamedTensor& stddev = *m.find("features.std");
  n->mean_ = Eigen::Map<const Eigen::VectorXf>(mean.data.data(), mean.data.size());
  n->inv_std_ = Eigen::Map<const Eigen::VectorXf>(stddev.data.data(), stddev.data.size()).cwiseInverse();
  n->widest_ = n->input_dim() + 1;  // room for the bfloat16 pair padding
  for (std::size_t l = 0; l < m.layers.size(); ++l) {
    const NamedTensor& w = *m.find(m.layers[l] + ".weight");
    const NamedTensor& b = *m.find(m.layers[l] + ".bias");
    const int out = static_cast<int>(w.shape[0]), in = static_cast<int>(w.shape[1]);
    n->tanh_.push_back(m.activations[l] == "tanh");
    n->output_dim_ = out;
    if (n->unit_ == VectorUnit::kPortable) {
      Layer layer;
      layer.weight = Eigen::Map<const RowMatrix>(w.data.data(), out, in);
      layer.weight_t = layer.weight.transpose();
      layer.bias = Eigen::Map<const Eigen::VectorXf>(b.data.data(), out);
      n->layers_.push_back(std::move(layer));
      n->widest_ = std::max(n->widest_, out);
    } else {
      n->packed_.push_back(kernels::pack(w.data.data(), b.data.data(), out, in, isa, element_of(n->precision_)));
      n->widest_ = std::max({n->widest_, n->packed_.back().rows, n->packed_.back().cols});
    }
  }
  return n;
}

Network::Workspace Network::make_workspace() const {
  Workspace w;
  const int frames = packed_.empty() ? 1 : kernels::kMaxFrames;
  w.a.assign(frames, Eigen::VectorXf::Zero(widest_));
  w.b.assign(frames, Eigen::VectorXf::Zero(widest_));
  w.scratch.assign(static_cast<std::size_t>(frames) * (widest_ / 2 + 1), 0);
  return w;
}

void Network::run_packed(int frames, const float* const* features, float* const* out, Workspace& ws) const noexcept {
  float* x[kernels::kMaxFrames];
  float* y[kernels::kMaxFrames];
  const int cols = packed_.front().cols;
  for (int f = 0; f < frames; ++f) {
    Eigen::VectorXf& in = ws.a[f];
    in.head(input_dim()) = (Eigen::Map<const Eigen::VectorXf>(features[f], input_dim()) - mean_).cwiseProduct(inv_std_);
    in.segment(input_dim(), cols - input_dim()).setZero();  // the pair padding multiplies zero weights
    x[f] = in.data();
    y[f] = ws.b[f].data();
  }
  for (std::size_t l = 0; l < packed_.size(); ++l) {
    kernels::apply(packed_[l], frames, x, y, ws.scratch.data());
    for (int f = 0; f < frames; ++f) {
      if (tanh_[l]) activate(y[f], packed_[l].out);
      std::swap(x[f], y[f]);  // x is the layer's output: its padding rows are zero
    }
  }
  for (int f = 0; f < frames; ++f) std::copy_n(x[f], output_dim(), out[f]);
}

void Network::run(const float* features, float* out, Workspace& ws) const noexcept {
  if (!packed_.empty()) {
    run_packed(1, &features, &out, ws);
    return;
  }
  Eigen::VectorXf* in = &ws.a[0];
  Eigen::VectorXf* o = &ws.b[0];
  in->head(input_dim()) = (Eigen::Map<const Eigen::VectorXf>(features, input_dim()) - mean_).cwiseProduct(inv_std_);
  int width = input_dim();
  for (std::size_t l = 0; l < layers_.size(); ++l) {
    const int rows = static_cast<int>(layers_[l].bias.size());
    o->head(rows).noalias() = layers_[l].weight * in->head(width);
    o->head(rows) += layers_[l].bias;
    if (tanh_[l]) activate(o->data(), rows);
    std::swap(in, o);
    width = rows;
  }
  std::copy_n(in->data(), output_dim(), out);
}

void Network::run_frames(int frames, const float* const* features, float* const* out, Workspace& ws) const noexcept {
  if (!packed_.empty()) {
    run_packed(frames, features, out, ws);
    return;
  }
  for (int f = 0; f < frames; ++f) run(features[f], out[f], ws);
}

Network::RowMatrix Network::run_batch(const RowMatrix& features) const {
  RowMatrix out(features.rows(), output_dim());
  if (!packed_.empty()) {
    // Groups of kMaxFrames frames share each weight load; the rest go one at a time.
    Workspace ws = make_workspace();
    const float* x[kernels::kMaxFrames];
    float* y[kernels::kMaxFrames];
    Eigen::Index at = 0;
    for (; at < features.rows(); at += kernels::kMaxFrames) {
      const int frames = static_cast<int>(std::min<Eigen::Index>(kernels::kMaxFrames, features.rows() - at));
      for (int f = 0; f < frames; ++f) {
        x[f] = features.row(at + f).data();
        y[f] = out.row(at + f).data();
      }
      if (frames == kernels::kMaxFrames) {
        run_packed(frames, x, y, ws);
      } else {
        for (int f = 0; f < frames; ++f) run_packed(1, &x[f], &y[f], ws);
      }
    }
    return out;
  }
  // Blocks of rows run through every layer while their activations are still in cache (a block of
  // 256 frames of 300 units is 300 KB), instead of streaming the whole batch through memory per layer.
  constexpr Eigen::Index kBlock = 256;
  RowMatrix x, y;
  for (Eigen::Index at = 0; at < features.rows(); at += kBlock) {
    const Eigen::Index rows = std::min(kBlock, features.rows() - at);
    x = (features.middleRows(at, rows).rowwise() - mean_.transpose()).array().rowwise() * inv_std_.transpose().array();
    for (std::size_t l = 0; l < layers_.size(); ++l) {
      y.resize(rows, layers_[l].bias.size());
      y.noalias() = x * layers_[l].weight_t;
      y.rowwise() += layers_[l].bias.transpose();
      if (tanh_[l]) y = y.array().tanh().matrix();
      x.swap(y);
    }
    out.middleRows(at, rows) = x;
  }
  return out;
}

double reference_error(const ModelData& model, const Network& network) {
  const NamedTensor& in = *model.find("reference.features");
  const NamedTensor& want = *model.find("reference.poses");
  Network::RowMatrix x = Eigen::Map<const Network::RowMatrix>(in.data.data(), in.shape[0], in.shape[1]);
  const Network::RowMatrix y = network.run_batch(x);
  const Network::RowMatrix expected = Eigen::Map<const Network::RowMatrix>(want.data.data(), want.shape[0], want.shape[1]);
  double worst = (y - expected).cwiseAbs().maxCoeff();
  // The streaming path must agree with the batched one.
  Network::Workspace ws = network.make_workspace();
  std::vector<float> out(network.output_dim());
  for (Eigen::Index r = 0; r < x.rows(); ++r) {
    network.run(x.row(r).data(), out.data(), ws);
    for (int c = 0; c < network.output_dim(); ++c) worst = std::max(worst, static_cast<double>(std::abs(out[c] - expected(r, c))));
  }
  return worst;
}

double reference_tolerance(WeightStorage storage, Precision precision) {
  if (precision == Precision::kBFloat16) return 3e-2;
  if (precision == Precision::kFloat16 || storage == WeightStorage::kFloat16) return 5e-3;
  return 1e-5;
}

}  // namespace decouple
