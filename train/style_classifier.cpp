#include "style_classifier.h"

#include "core/file_io.h"
#include "core/text.h"
#include "core/tsv.h"
#include "motion/asf_amc.h"

#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <sstream>

namespace decouple::train {
namespace {

constexpr std::size_t kMaxRows = 100000;

// One window of one clip, as the classifier sees it.
struct Window {
  std::vector<float> features;
  int style = 0;
  std::string content, layer;
};

// Correct predictions on `test` of a classifier trained on `train` (indices into `windows`).
long train_and_count(const std::vector<Window>& windows, const std::vector<std::size_t>& train, const std::vector<std::size_t>& test,
                     int styles, const StyleOptions& o) {
  const std::int64_t dim = static_cast<std::int64_t>(windows.front().features.size());
  auto stack = [&](const std::vector<std::size_t>& rows) {
    torch::Tensor x = torch::empty({static_cast<std::int64_t>(rows.size()), dim});
    torch::Tensor y = torch::empty({static_cast<std::int64_t>(rows.size())}, torch::kInt64);
    for (std::size_t i = 0; i < rows.size(); ++i) {
      x[static_cast<std::int64_t>(i)] = torch::from_blob(const_cast<float*>(windows[rows[i]].features.data()), {dim}, torch::kFloat32);
      y[static_cast<std::int64_t>(i)] = windows[rows[i]].style;
    }
    return std::pair{x, y};
  };
  auto [x_train, y_train] = stack(train);
  auto [x_test, y_test] = stack(test);
  // Standardised with the training windows' statistics only.
  const torch::Tensor mean = x_train.mean(0), scale = x_train.std(0, /*unbiased=*/false).clamp_min(1e-6);
  x_train = (x_train - mean) / scale;
  x_test = (x_test - mean) / scale;
  torch::manual_seed(o.seed);
  torch::nn::Sequential net(torch::nn::Linear(dim, o.hidden), torch::nn::Tanh(), torch::nn::Linear(o.hidden, styles));
  torch::optim::Adam adam(net->parameters(), torch::optim::AdamOptions(o.learning_rate).weight_decay(o.weight_decay));
  for (int epoch = 0; epoch < o.epochs; ++epoch) {
    adam.zero_grad();
    const torch::Tensor loss = torch::nn::functional::cross_entropy(net->forward(x_train), y_train);
    loss.backward();
    adam.step();
  }
  torch::NoGradGuard no_grad;
  return net->forward(x_test).argmax(1).eq(y_test).sum().item<long>();
}

}  // namespace

Result<std::vector<StyleSample>> read_style_table(const std::string& path) {
  Result<std::string> text = read_file(path, std::size_t{64} << 20);
  if (!text) return text.status().error();
  Result<TsvTable> t = parse_tsv(text.value(), path);  // CRLF files and blank lines too
  if (!t) return t.status().error();
  if (t.value().columns != std::vector<std::string>{"file", "content", "style", "layer"})
    return error_at(path + ":1", "the header must be the four tab-separated columns file, content, style, layer");
  if (t.value().rows.size() > kMaxRows) return error_at(path, "more than " + std::to_string(kMaxRows) + " rows");
  std::vector<StyleSample> out;
  bool original = false;
  for (std::size_t r = 0; r < t.value().rows.size(); ++r) {
    const std::vector<std::string>& f = t.value().rows[r];
    const std::string at = path + ":" + std::to_string(t.value().lines[r]);
    if (t.value().given[r] != 4)
      return error_at(at, "expected 4 tab-separated fields (file, content, style, layer), found " + std::to_string(t.value().given[r]));
    for (const std::string& field : f)
      if (field.empty()) return error_at(at, "an empty field");
    out.push_back({f[0], f[1], f[2], f[3]});
    original = original || f[3] == "O";
  }
  if (!original) return error_at(path, "no row with layer O: the original clips are the reference the other layers are scored against");
  return out;
}

std::vector<float> window_statistics(const Clip& clip, int first, int frames) {
  std::vector<float> out;
  out.reserve(static_cast<std::size_t>(std::max(0, clip.num_joints() - 1)) * 9);
  for (int j = 1; j < clip.num_joints(); ++j) {
    const Quat ref = clip.rotation(first, j);
    Eigen::Vector4d sum = Eigen::Vector4d::Zero(), sq = Eigen::Vector4d::Zero();
    double speed = 0.0;
    for (int f = 0; f < frames; ++f) {
      Quat q = clip.rotation(first + f, j);
      if (q.dot(ref) < 0) q.coeffs() = -q.coeffs();
      const Eigen::Vector4d c(q.w(), q.x(), q.y(), q.z());
      sum += c;
      sq += c.cwiseProduct(c);
      if (f > 0) speed += angle_between(clip.rotation(first + f - 1, j), clip.rotation(first + f, j)) / clip.frame_time;
    }
    const Eigen::Vector4d mean = sum / frames;
    const Eigen::Vector4d var = (sq / frames - mean.cwiseProduct(mean)).cwiseMax(0.0);
    for (int k = 0; k < 4; ++k) out.push_back(static_cast<float>(mean[k]));
    for (int k = 0; k < 4; ++k) out.push_back(static_cast<float>(std::sqrt(var[k])));
    out.push_back(static_cast<float>(frames > 1 ? speed / (frames - 1) : 0.0));
  }
  return out;
}

Result<std::vector<StyleAccuracy>> style_accuracy(const std::vector<StyleSample>& samples, const std::string& folder, const StyleOptions& o,
                                                  const std::function<void(const std::string&)>& log) {
  if (!(o.window_s > 0 && o.hop_s > 0 && o.hidden > 0 && o.epochs > 0))
    return error_at("style", "window, hop, hidden units and epochs must be positive");
  std::vector<std::string> styles, layers = {"O"};
  for (const StyleSample& s : samples) {
    if (std::find(styles.begin(), styles.end(), s.style) == styles.end()) styles.push_back(s.style);
    if (std::find(layers.begin(), layers.end(), s.layer) == layers.end()) layers.push_back(s.layer);
  }
  std::sort(styles.begin(), styles.end());
  // Leave-one-content-out needs a content to train on besides the one tested, and recognition
  // needs a choice: with one content every score is NaN, with one style 100 % at 100 % chance.
  std::vector<std::string> all_contents;
  for (const StyleSample& s : samples)
    if (std::find(all_contents.begin(), all_contents.end(), s.content) == all_contents.end()) all_contents.push_back(s.content);
  if (all_contents.size() < 2 || styles.size() < 2)
    return error_at("style", "the table has " + std::to_string(all_contents.size()) + " content(s) and " + std::to_string(styles.size()) +
                                 " style(s); style recognition needs at least 2 of each (it is trained on the other contents and "
                                 "tested on each in turn)");
  std::vector<Window> windows;
  std::vector<std::string> names;  // the first clip's joint names: every clip must have them
  std::string first_file;
  for (const StyleSample& s : samples) {
    const std::filesystem::path p(s.file);
    const std::string path = p.is_absolute() ? s.file : (std::filesystem::path(folder) / p).string();
    Result<Clip> clip = read_clip(path);
    if (!clip) return clip.status().error();
    const Clip& c = clip.value();
    std::vector<std::string> own;
    for (const Joint& j : c.skeleton.joints) own.push_back(j.name);
    if (names.empty()) {
      names = own;
      first_file = path;
    } else if (own != names) {
      return error_at(path, "not on the skeleton of " + first_file + " (the classifier compares joints by position in the skeleton)");
    }
    if (c.num_frames < 2) return error_at(path, "a clip of fewer than 2 frames has no motion to classify");
    const int length = std::max(2, static_cast<int>(std::lround(o.window_s / c.frame_time)));
    const int hop = std::max(1, static_cast<int>(std::lround(o.hop_s / c.frame_time)));
    const int style = static_cast<int>(std::find(styles.begin(), styles.end(), s.style) - styles.begin());
    if (c.num_frames <= length) {
      windows.push_back({window_statistics(c, 0, c.num_frames), style, s.content, s.layer});
    } else {
      for (int start = 0; start + length <= c.num_frames; start += hop)
        windows.push_back({window_statistics(c, start, length), style, s.content, s.layer});
    }
  }
  std::vector<std::string> contents;
  for (const Window& w : windows)
    if (std::find(contents.begin(), contents.end(), w.content) == contents.end()) contents.push_back(w.content);
  auto pick = [&](const std::string& layer, const std::string& content, bool same_content) {
    std::vector<std::size_t> out;
    for (std::size_t i = 0; i < windows.size(); ++i)
      if (windows[i].layer == layer && (windows[i].content == content) == same_content) out.push_back(i);
    return out;
  };
  // Leave-one-content-out: trained on `train_layer` without the content, tested on `layer`'s
  // windows of it. NaN when no fold had both.
  auto score = [&](const std::string& layer, const std::string& train_layer, std::vector<std::pair<std::string, double>>* by_content) {
    long correct = 0, total = 0;
    for (const std::string& content : contents) {
      const std::vector<std::size_t> test = pick(layer, content, true), train = pick(train_layer, content, false);
      if (test.empty() || train.empty()) continue;
      const long c = train_and_count(windows, train, test, static_cast<int>(styles.size()), o);
      correct += c;
      total += static_cast<long>(test.size());
      if (by_content) by_content->emplace_back(content, static_cast<double>(c) / test.size());
    }
    return total > 0 ? static_cast<double>(correct) / total : std::nan("");
  };
  std::vector<StyleAccuracy> out;
  for (const std::string& layer : layers) {
    StyleAccuracy a;
    a.layer = layer;
    for (const Window& w : windows) a.windows += w.layer == layer;
    a.styles = static_cast<int>(styles.size());
    a.chance = 1.0 / a.styles;
    a.within = score(layer, layer, &a.within_by_content);
    a.from_original = layer == "O" ? a.within : score(layer, "O", nullptr);
    if (log)
      log("style: " + layer + ": " + std::to_string(a.windows) + " windows, accuracy " + fixed_text(a.within, 3) + " trained on " + layer +
          ", " + fixed_text(a.from_original, 3) + " trained on O (chance " + fixed_text(a.chance, 3) + ")");
    out.push_back(std::move(a));
  }
  return out;
}

std::string style_markdown(const std::vector<StyleAccuracy>& rows) {
  auto pct = [](double v) { return std::isfinite(v) ? fixed_text(100.0 * v, 1) + "%" : std::string("-"); };
  std::string md = "| layer | windows | accuracy, trained on the layer | accuracy, trained on O | chance |\n|---|---|---|---|---|\n";
  for (const StyleAccuracy& r : rows)
    md += "| " + r.layer + " | " + std::to_string(r.windows) + " | " + pct(r.within) + " | " + pct(r.from_original) + " | " +
          pct(r.chance) + " |\n";
  return md;
}

std::string style_json(const std::vector<StyleAccuracy>& rows, const StyleOptions& o) {
  auto number = [](double v) { return std::isfinite(v) ? nlohmann::ordered_json(v) : nlohmann::ordered_json(nullptr); };
  nlohmann::ordered_json j;
  j["window_s"] = o.window_s;
  j["hop_s"] = o.hop_s;
  j["hidden"] = o.hidden;
  j["epochs"] = o.epochs;
  j["seed"] = o.seed;
  j["layers"] = nlohmann::ordered_json::array();
  for (const StyleAccuracy& r : rows) {
    nlohmann::ordered_json by = nlohmann::ordered_json::object();
    for (const auto& [content, acc] : r.within_by_content) by[content] = acc;
    j["layers"].push_back({{"layer", r.layer},
                           {"windows", r.windows},
                           {"accuracy_within", number(r.within)},
                           {"accuracy_from_original", number(r.from_original)},
                           {"styles", r.styles},
                           {"chance", r.chance},
                           {"within_by_content", by}});
  }
  return j.dump(2) + "\n";
}

}  // namespace decouple::train
