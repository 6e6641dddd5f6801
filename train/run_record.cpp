#include "run_record.h"

#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <sstream>

namespace decouple::train {

std::string json_number(double v) {
  if (!std::isfinite(v)) return "null";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.9g", v);
  return buf;
}

std::string eta_text(double seconds) {
  char buf[32];
  const int s = static_cast<int>(seconds + 0.5);
  std::snprintf(buf, sizeof buf, "%d:%02d", s / 60, s % 60);
  return buf;
}

std::string metrics_line(const EpochMetrics& m) {
  std::ostringstream line;
  line << "{\"stage\": \"" << enum_name(m.stage) << "\", \"epoch\": " << m.epoch << ", \"train_mse\": " << json_number(m.train_mse)
       << ", \"validation_mse\": " << json_number(m.validation_mse) << ", \"test_mse\": " << json_number(m.test_mse)
       << ", \"learning_rate\": " << json_number(m.learning_rate) << ", \"seconds\": " << json_number(m.seconds) << "}";
  return line.str();
}

std::string result_text(const StageResult& r) {
  std::ostringstream s;
  s << "{\"stage\": \"" << enum_name(r.stage) << "\", \"optimizer\": \"" << enum_name(r.optimizer) << "\", \"epochs\": " << r.epochs
    << ", \"train_mse\": " << json_number(r.train_mse) << ", \"validation_mse\": " << json_number(r.validation_mse)
    << ", \"test_mse\": " << json_number(r.test_mse) << ", \"test_angle_error_deg\": " << json_number(r.test_angle_deg)
    << ", \"seconds\": " << json_number(r.seconds) << ", \"samples_per_second\": " << json_number(r.samples_per_second) << "}";
  return s.str();
}

Result<StageResult> parse_result(const std::string& text, const std::string& source) {
  const nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
  auto bad = [&](const std::string& why) { return error_at(source, why + "; delete it to train the stage again"); };
  if (j.is_discarded() || !j.is_object()) return bad("not a stage result (JSON object)");
  StageResult r;
  auto name = [&](const char* key, auto& out) {
    using E = std::decay_t<decltype(out)>;
    if (!j.contains(key) || !j[key].is_string()) return false;
    const std::optional<E> v = enum_from_name<E>(j[key].get<std::string>());
    if (v) out = *v;
    return v.has_value();
  };
  auto number = [&](const char* key) {
    return j.contains(key) && j[key].is_number() ? j[key].get<double>() : std::nan("");  // null: NaN, as written
  };
  if (!name("stage", r.stage) || !name("optimizer", r.optimizer)) return bad("no stage or optimizer name");
  if (!j.contains("epochs") || !j["epochs"].is_number_integer()) return bad("no epoch count");
  r.epochs = j["epochs"].get<int>();
  r.train_mse = number("train_mse");
  r.validation_mse = number("validation_mse");
  r.test_mse = number("test_mse");
  r.test_angle_deg = number("test_angle_error_deg");
  r.seconds = number("seconds");
  r.samples_per_second = number("samples_per_second");
  return r;
}

std::string summary_text(const RunFacts& f, const std::vector<std::string>& results) {
  std::ostringstream s;
  s << "{\n  \"config\": \"" << f.config << "\",\n  \"seed\": " << f.seed << ",\n  \"threads\": " << f.threads
    << ",\n  \"runtime\": " << f.runtime_json << ",\n  \"data\": {\"neutral_frames\": " << f.neutral_frames
    << ", \"neutral_test_frames\": " << f.neutral_test_frames << ", \"unlabeled_frames\": " << f.unlabeled_frames
    << ", \"unlabeled_test_frames\": " << f.unlabeled_test_frames << ", \"pose_dim\": " << f.pose_dim
    << ", \"feature_dim\": " << f.feature_dim << "},\n  \"stages\": [";
  for (std::size_t i = 0; i < results.size(); ++i) s << (i == 0 ? "\n    " : ",\n    ") << results[i];
  s << "\n  ]\n}\n";
  return s.str();
}

}  // namespace decouple::train
