// Settings declared once: the tables drive reading, range checks, YAML and the key reference in
// configs/README.md; unknown keys come first; the message builder never doubles a prefix.

#include "core/settings.h"
#include "config/config_reader.h"
#include "core/result.h"
#include "core/text.h"
#include "core/tsv.h"
#include "data/experiment.h"
#include "test_support.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <random>
#include <set>
#include <sstream>

namespace decouple {
namespace {

std::string read_text(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(Settings, RangesPrintAsIntervals) {
  EXPECT_EQ(Range::open(0, 0.5).text(), "(0, 0.5)");
  EXPECT_EQ(Range::closed(1, 2147483647).text(), "[1, 2147483647]");
  EXPECT_EQ(Range::above(0, 10).text(), "(0, 10]");
  EXPECT_TRUE(Range::above(0, 10).contains(10));
  EXPECT_FALSE(Range::above(0, 10).contains(0));
  EXPECT_FALSE(Range::closed(0, 1).contains(std::nan("")));
  EXPECT_EQ(shortest_text(0.3), "0.3");
  EXPECT_EQ(shortest_text(10), "10");
  EXPECT_EQ(std::stod(shortest_text(1.0 / 3.0)), 1.0 / 3.0);
}

// append_fixed prints what printf's %.*f prints, on its fast path and off it: random values of
// every size, exact ties (0.0078125 has 7 binary-exact decimals), signs and zeros.
TEST(Text, AppendFixedIsPrintfExactly) {
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  std::vector<double> values = {0.0, -0.0, 0.5, 1.5, 2.5, -0.5, 0.0078125, -0.0078125, 1e-7, -1e-7, 123456.0000005, 1e15, 1e300, 5e-324};
  for (int i = 0; i < 20000; ++i) values.push_back(unit(rng) * std::pow(10.0, static_cast<double>(rng() % 24) - 8.0));
  for (int i = 0; i < 2000; ++i) values.push_back(static_cast<double>(static_cast<std::int64_t>(rng() % 4000000) - 2000000) / 128.0);
  char expected[512];
  for (double v : values)
    for (int decimals : {0, 3, 5, 6, 9}) {
      std::snprintf(expected, sizeof expected, "%.*f", decimals, v);
      std::string got;
      append_fixed(got, v, decimals, false);
      ASSERT_EQ(got, expected) << v << " to " << decimals << " decimals";
      // Trimmed: printf's text less its trailing zeros and bare point, "-0" as "0".
      std::string want = expected;
      if (want.find('.') != std::string::npos) {
        while (want.back() == '0') want.pop_back();
        if (want.back() == '.') want.pop_back();
      }
      if (want == "-0") want = "0";
      std::string trimmed;
      append_fixed(trimmed, v, decimals, true);
      ASSERT_EQ(trimmed, want) << v << " to " << decimals << " decimals, trimmed";
    }
  std::string trimmed;
  for (double v : {-0.0000001, 2.5, 0.0078125, 100.0, -3.25}) {
    append_fixed(trimmed, v, 6, true);
    trimmed += ' ';
  }
  EXPECT_EQ(trimmed, "0 2.5 0.007812 100 -3.25 ");
}

TEST(Settings, ReaderAndValidateUseOneRange) {
  // The copies used to disagree: the reader took toe_height 0.5, validate() refused it.
  FeatureSettings f;
  f.toe_height = 0.5;
  EXPECT_EQ(f.validate().message(), "features: error: features.toe_height: must be in (0, 0.5) actor heights, found 0.5");
  Result<ConfigMap> m = ConfigMap::parse("features:\n  toe_height: 0.5\n", "exp.yaml");
  ASSERT_TRUE(m.ok());
  Result<ExperimentConfig> c = read_experiment(m.value());
  ASSERT_FALSE(c.ok());
  EXPECT_EQ(c.message(), "exp.yaml:2: error: features.toe_height: must be in (0, 0.5) actor heights, found 0.5");
}

TEST(Settings, ChoicesAreEnumsAndUnknownNamesAreListed) {
  Result<ConfigMap> m = ConfigMap::parse("data:\n  split: {by: clips}\n", "exp.yaml");
  ASSERT_TRUE(m.ok());
  Result<ExperimentConfig> c = read_experiment(m.value());
  ASSERT_FALSE(c.ok());
  EXPECT_EQ(c.message(), "exp.yaml:2: error: data.split.by: must be one of clip, frame, subject, found 'clips'");
  Result<ConfigMap> ok = ConfigMap::parse("stages:\n  correlation: {optimizer: scg}\ndata: {neutral: {trim_tpose: false}}\n", "exp.yaml");
  Result<ExperimentConfig> read = read_experiment(ok.value());
  ASSERT_TRUE(read.ok()) << read.message();
  EXPECT_EQ(read.value().stage(Stage::kCorrelation).optimizer, Optimizer::kScg);
  EXPECT_EQ(read.value().stage(Stage::kAutoencoder).optimizer, Optimizer::kAdam);
  EXPECT_EQ(read.value().data.neutral.trim_tpose, TrimTpose::kNever);
}

TEST(Settings, UnknownKeysComeFirst) {
  // A misspelled section: before, its missing contents were the complaint ("the set has no clips").
  Result<ConfigMap> m = ConfigMap::parse("data_typo:\n  neutral: {clips: ['*.bvh']}\nnetwork: {hidden: 0}\n", "exp.yaml");
  Result<ExperimentConfig> c = read_experiment(m.value());
  ASSERT_FALSE(c.ok());
  EXPECT_EQ(c.message(), "exp.yaml:1: error: data_typo: unknown key (did you mean 'data'?)");
  // A placeholder section nothing reads is not accepted.
  Result<ConfigMap> p = ConfigMap::parse("export: {}\n", "exp.yaml");
  EXPECT_EQ(read_experiment(p.value()).message(), "exp.yaml:1: error: export: unknown key");
}

TEST(Settings, YamlReadsBackTheSame) {
  ExperimentConfig c;
  c.features.toe_height = 0.03;
  c.features.up = Axis::Z;
  c.features.forward = Axis::Y;
  c.data.neutral.synthetic = SyntheticSource{};
  c.data.neutral.synthetic->options.actors = 3;
  c.stage(Stage::kFinetune).optimizer = Optimizer::kLbfgs;
  c.run.name = "n\"a\\me";
  const std::string yaml = c.to_yaml();
  Result<ConfigMap> m = ConfigMap::parse(yaml, "config.yaml");
  ASSERT_TRUE(m.ok()) << m.message();
  Result<ExperimentConfig> back = read_experiment(m.value());
  ASSERT_FALSE(back.ok());  // the name holds a quote, a backslash... and is refused only for its '\\'
  EXPECT_NE(back.message().find("run.name: must be a plain folder name"), std::string::npos) << back.message();
  c.run.name = "plain";
  Result<ConfigMap> m2 = ConfigMap::parse(c.to_yaml(), "config.yaml");
  Result<ExperimentConfig> back2 = read_experiment(m2.value());
  ASSERT_TRUE(back2.ok()) << back2.message();
  EXPECT_EQ(back2.value().to_yaml(), c.to_yaml());
  EXPECT_EQ(back2.value().data.neutral.synthetic->options.actors, 3);
  EXPECT_FALSE(back2.value().data.unlabeled.synthetic.has_value());
  EXPECT_EQ(back2.value().features.fingerprint(), c.features.fingerprint());
}

TEST(Messages, OneBuilderNoDoubledPrefix) {
  EXPECT_EQ(error_at("walk.bvh:12", "expected CHANNELS").message, "walk.bvh:12: error: expected CHANNELS");
  EXPECT_EQ(located("walk.bvh", Error{"features: error: no joint 'Hips'"}).message, "walk.bvh: error: features: no joint 'Hips'");
  EXPECT_EQ(located("walk.bvh", Error{"walk.bvh:3: error: bad"}).message, "walk.bvh:3: error: bad");
  EXPECT_EQ(located("walk.bvh", Error{"features: error: features.toe_height: x"}).message, "walk.bvh: error: features.toe_height: x");
  EXPECT_EQ(located("walk.bvh", Error{"bare"}).message, "walk.bvh: error: bare");
  EXPECT_TRUE(located("walk.bvh", Status::success()).ok());
}

TEST(Messages, StayOneLineWhateverTheFileName) {
  // Any byte but '/' and NUL may be in a file name; the message must still be one line.
  EXPECT_EQ(error_at("take\n1.bvh", "cannot open").message, "take\\x0a1.bvh: error: cannot open");
  EXPECT_EQ(error_at("a\rb", "x\ty").message, "a\\x0db: error: x\\x09y");
  EXPECT_EQ(error_at("gänge.bvh", "bad").message, "gänge.bvh: error: bad");  // UTF-8 names stay readable
}

TEST(Tsv, HeaderRowsAndCrlf) {
  Result<TsvTable> t = parse_tsv("file\tset\r\na.bvh\tneutral\r\n\nb.bvh\n", "M.tsv");
  ASSERT_TRUE(t.ok()) << t.message();
  ASSERT_EQ(t.value().rows.size(), 2u);
  EXPECT_EQ(t.value().cell(0, "set"), "neutral");
  EXPECT_EQ(t.value().cell(1, "set"), "");
  EXPECT_EQ(t.value().cell(1, "nothing"), "");
  EXPECT_EQ(parse_tsv("a\tb\n1\t2\t3\n", "M.tsv").message(), "M.tsv:2: error: row has 3 cells, the header 2");
  EXPECT_EQ(parse_tsv("\n", "M.tsv").message(), "M.tsv: error: empty table (no header row)");
}

// ---- configs/README.md and the keys configs read ---------------------------------------------

std::set<std::string> documented_keys(const std::string& readme) {
  // Rows of the generated tables: | `a.{b,c}.d` | ... (no std::regex: GCC 12 reports false
  // "may be used uninitialized" errors inside it under the sanitizers' -O1).
  std::set<std::string> keys;
  std::istringstream in(readme);
  bool in_block = false;
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("<!-- keys: ", 0) == 0) in_block = true;
    if (line.rfind("<!-- /keys -->", 0) == 0) in_block = false;
    const std::size_t end = line.find("` |", 3);
    if (!in_block || line.rfind("| `", 0) != 0 || end == std::string::npos) continue;
    const std::string key = line.substr(3, end - 3);
    const auto open = key.find('{');
    if (open == std::string::npos) {
      keys.insert(key);
      continue;
    }
    const auto close = key.find('}');
    std::stringstream names(key.substr(open + 1, close - open - 1));
    for (std::string n; std::getline(names, n, ',');) keys.insert(key.substr(0, open) + n + key.substr(close + 1));
  }
  return keys;
}

TEST(ConfigKeys, TheReadmeTablesAreTheSettingsTables) {
  const std::string path = std::string(DECOUPLE_SOURCE_DIR) + "/configs/README.md";
  const std::string text = read_text(path);
  ASSERT_FALSE(text.empty()) << path;
  Result<std::string> updated = update_key_reference(text, path);
  ASSERT_TRUE(updated.ok()) << updated.message();
  EXPECT_TRUE(updated.value() == text) << path << " is out of date: run build/bin/decouple keys --update configs/README.md";
}

TEST(ConfigKeys, EveryDocumentedKeyIsReadAndEveryKeyReadIsDocumented) {
  const std::set<std::string> documented = documented_keys(read_text(std::string(DECOUPLE_SOURCE_DIR) + "/configs/README.md"));
  ASSERT_GT(documented.size(), 60u);
  for (const char* config : {"quickstart.yaml", "paper.yaml"}) {
    Result<ConfigMap> m = ConfigMap::load_file(std::string(DECOUPLE_SOURCE_DIR) + "/configs/" + config);
    ASSERT_TRUE(m.ok()) << m.message();
    ASSERT_TRUE(read_experiment(m.value()).ok()) << config;
    const std::vector<std::string> asked = m.value().keys_asked();
    const std::set<std::string> asked_set(asked.begin(), asked.end());
    // Keys read: those no other key read lies under (sections are read too, as maps).
    for (const std::string& key : asked) {
      const bool section = std::any_of(asked.begin(), asked.end(), [&](const std::string& k) { return k.rfind(key + ".", 0) == 0; });
      if (!section) {
        EXPECT_TRUE(documented.count(key)) << config << " reads " << key << ", which configs/README.md does not list";
      }
    }
    for (const std::string& key : documented)
      EXPECT_TRUE(asked_set.count(key)) << "configs/README.md lists " << key << ", which reading " << config << " never asks for";
  }
}

}  // namespace
}  // namespace decouple
