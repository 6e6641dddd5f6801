#include "run_record.h"

#include "core/text.h"

#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <sstream>

namespace decouple::train {

std::string json_number(double v) { return std::isfinite(v) ? number_text(v, 9) : "null"; }

std::string eta_text(double seconds) {
  char buf[32];
  const int s = static_cast<int>(seconds + 0.5);
  std::snprintf(buf, sizeof buf, "%d:%02d", s / 60, s % 60);
  return buf;
}

namespace {

// A metric as JSON: 9 significant digits (what the measurements carry; the files stay readable),
// null for NaN and infinities.
nlohmann::ordered_json metric(double v) {
  if (!std::isfinite(v)) return nullptr;
  return std::strtod(number_text(v, 9).c_str(), nullptr);
}

nlohmann::ordered_json result_json(const StageResult& r) {
  return {{"stage", enum_name(r.stage)},
          {"optimizer", enum_name(r.optimizer)},
          {"epochs", r.epochs},
          {"train_mse", metric(r.train_mse)},
          {"validation_mse", metric(r.validation_mse)},
          {"test_mse", metric(r.test_mse)},
          {"test_angle_error_deg", metric(r.test_angle_deg)},
          {"seconds", metric(r.seconds)},
          {"samples_per_second", metric(r.samples_per_second)}};
}

// Paths and names come from the user: invalid UTF-8 is written as U+FFFD rather than failing.
std::string dump(const nlohmann::ordered_json& j, int indent = -1) {
  return j.dump(indent, ' ', false, nlohmann::ordered_json::error_handler_t::replace);
}

}  // namespace

std::string metrics_line(const EpochMetrics& m) {
  return dump({{"stage", enum_name(m.stage)},
               {"epoch", m.epoch},
               {"train_mse", metric(m.train_mse)},
               {"validation_mse", metric(m.validation_mse)},
               {"test_mse", metric(m.test_mse)},
               {"learning_rate", metric(m.learning_rate)},
               {"seconds", metric(m.seconds)}});
}

std::string result_text(const StageResult& r) { return dump(result_json(r)); }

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
  nlohmann::ordered_json stages = nlohmann::ordered_json::array();
  for (const std::string& r : results) stages.push_back(nlohmann::ordered_json::parse(r, nullptr, false));
  const nlohmann::ordered_json summary = {{"config", f.config},
                                          {"seed", f.seed},
                                          {"threads", f.threads},
                                          {"ranks", f.ranks},
                                          {"runtime", nlohmann::ordered_json::parse(f.runtime_json, nullptr, false)},
                                          {"data",
                                           {{"neutral_frames", f.neutral_frames},
                                            {"neutral_test_frames", f.neutral_test_frames},
                                            {"unlabeled_frames", f.unlabeled_frames},
                                            {"unlabeled_test_frames", f.unlabeled_test_frames},
                                            {"neutral_test_clips", f.neutral_test_clips},
                                            {"unlabeled_test_clips", f.unlabeled_test_clips},
                                            {"pose_dim", f.pose_dim},
                                            {"feature_dim", f.feature_dim}}},
                                          {"stages", stages}};
  return dump(summary, 2) + "\n";
}

}  // namespace decouple::train
