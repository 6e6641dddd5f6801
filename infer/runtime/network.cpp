#include "runtime/network.h"

#include <algorithm>

namespace decouple {

std::shared_ptr<const Network> Network::from(const ModelData& m) {
  auto n = std::make_shared<Network>();
  for (std::size_t l = 0; l < m.layers.size(); ++l) {
    const NamedTensor& w = *m.find(m.layers[l] + ".weight");
    const NamedTensor& b = *m.find(m.layers[l] + ".bias");
    Layer layer;
    layer.weight = Eigen::Map<const RowMatrix>(w.data.data(), w.shape[0], w.shape[1]);
    layer.weight_t = layer.weight.transpose();
    layer.bias = Eigen::Map<const Eigen::VectorXf>(b.data.data(), b.shape[0]);
    layer.tanh = m.activations[l] == "tanh";
    n->layers_.push_back(std::move(layer));
  }
  const NamedTensor& mean = *m.find("features.mean");
  const NamedTensor& stddev = *m.find("features.std");
  n->mean_ = Eigen::Map<const Eigen::VectorXf>(mean.data.data(), mean.data.size());
  n->inv_std_ = Eigen::Map<const Eigen::VectorXf>(stddev.data.data(), stddev.data.size()).cwiseInverse();
  return n;
}

Network::Workspace Network::make_workspace() const {
  Workspace w;
  w.input.resize(input_dim());
  for (const Layer& l : layers_) w.outputs.emplace_back(l.bias.size());
  return w;
}

void Network::run(const float* features, float* out, Workspace& ws) const noexcept {
  ws.input = (Eigen::Map<const Eigen::VectorXf>(features, input_dim()) - mean_).cwiseProduct(inv_std_);
  const Eigen::VectorXf* in = &ws.input;
  for (std::size_t l = 0; l < layers_.size(); ++l) {
    Eigen::VectorXf& o = ws.outputs[l];
    o.noalias() = layers_[l].weight * *in;
    o += layers_[l].bias;
    if (layers_[l].tanh) o = o.array().tanh().matrix();
    in = &o;
  }
  Eigen::Map<Eigen::VectorXf>(out, output_dim()) = *in;
}

Network::RowMatrix Network::run_batch(const RowMatrix& features) const {
  // Blocks of rows run through every layer while their activations are still in cache (a block of
  // 256 frames of 300 units is 300 KB), instead of streaming the whole batch through memory per layer.
  constexpr Eigen::Index kBlock = 256;
  RowMatrix out(features.rows(), output_dim());
  RowMatrix x, y;
  for (Eigen::Index at = 0; at < features.rows(); at += kBlock) {
    const Eigen::Index rows = std::min(kBlock, features.rows() - at);
    x = (features.middleRows(at, rows).rowwise() - mean_.transpose()).array().rowwise() * inv_std_.transpose().array();
    for (const Layer& l : layers_) {
      y.resize(rows, l.bias.size());
      y.noalias() = x * l.weight_t;
      y.rowwise() += l.bias.transpose();
      if (l.tanh) y = y.array().tanh().matrix();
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

}  // namespace decouple
