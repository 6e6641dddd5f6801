#include "checkpoint.h"

#include "core/file_io.h"
#include "train_error.h"

#include <filesystem>
#include <sstream>

namespace decouple::train {

void write_or_throw(const std::string& path, const std::string& content) {
  const Status st = write_file_atomically(path, content);
  throw_if_error(st);
}

void save_archive_atomically(torch::serialize::OutputArchive& archive, const std::string& path) {
  std::ostringstream bytes;
  archive.save_to(bytes);
  write_or_throw(path, bytes.str());
}

void load_archive(torch::serialize::InputArchive& archive, const std::string& path, const std::string& recovery) {
  try {
    archive.load_from(path);
  } catch (const c10::Error& e) {
    std::string reason = e.what_without_backtrace();
    reason = reason.substr(0, reason.find('\n'));
    throw TrainError(error_at(path, "cannot read it as a LibTorch archive (" + reason.substr(0, 160) + "); " + recovery).message);
  }
}

void save_checkpoint(const std::string& path, torch::nn::Module& module, const EpochRunner& runner, const LoopState& s) {
  torch::serialize::OutputArchive a;
  module.save(a);
  torch::serialize::OutputArchive optimizer;
  runner.save(optimizer);
  a.write("optimizer", optimizer);
  a.write("rng", at::detail::getDefaultCPUGenerator().get_state());
  a.write("loop",
          torch::tensor({static_cast<double>(s.epoch), s.best_validation, static_cast<double>(s.bad_checks), s.seconds}, torch::kFloat64));
  a.write("best_weights", s.best_weights.defined() ? s.best_weights : torch::empty({0}));
  std::string lines;
  for (const std::string& l : s.metric_lines) lines += l + "\n";
  a.write("metric_lines", torch::from_blob(lines.data(), {static_cast<std::int64_t>(lines.size())}, torch::kUInt8).clone());
  save_archive_atomically(a, path);
}

bool load_checkpoint(const std::string& path, torch::nn::Module& module, EpochRunner& runner, LoopState& s) {
  if (!std::filesystem::exists(path)) return false;
  torch::serialize::InputArchive a;
  load_archive(a, path, "delete it to restart this stage from its first epoch");
  module.load(a);
  torch::serialize::InputArchive optimizer;
  a.read("optimizer", optimizer);
  runner.load(optimizer);
  torch::Tensor rng, loop, lines;
  a.read("rng", rng);
  at::Generator generator = at::detail::getDefaultCPUGenerator();
  generator.set_state(rng);
  a.read("loop", loop);
  auto l = loop.accessor<double, 1>();
  s.epoch = static_cast<int>(l[0]);
  s.best_validation = l[1];
  s.bad_checks = static_cast<int>(l[2]);
  s.seconds = l[3];
  a.read("best_weights", s.best_weights);
  if (s.best_weights.numel() == 0) s.best_weights = torch::Tensor();
  a.read("metric_lines", lines);
  const std::string text(reinterpret_cast<const char*>(lines.data_ptr<std::uint8_t>()), lines.numel());
  std::istringstream in(text);
  s.metric_lines.clear();
  for (std::string line; std::getline(in, line);)
    if (!line.empty()) s.metric_lines.push_back(line);
  return true;
}

}  // namespace decouple::train
