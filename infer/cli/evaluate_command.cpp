// `decouple evaluate MODEL CORPUS`: the recovered expressiveness against a synthetic corpus's true
// E, per joint group.

#include "cli/commands.h"

#include "core/file_io.h"
#include "core/quaternion.h"
#include "decoupling/evaluation.h"
#include "motion/bvh.h"
#include "runtime/decoupler.h"
#include "synth/corpus.h"

#include <cstdio>
#include <memory>

namespace decouple::cli {
namespace {

struct EvaluateOptions : ModelOptions {
  std::string corpus, csv;
};

Status run_evaluate(const EvaluateOptions& o) {
  Result<Decoupler> d = load_decoupler(o.model, o.precision);
  if (!d) return d.status();
  Result<std::vector<synth::CorpusEntry>> manifest = synth::read_corpus_manifest(o.corpus);
  if (!manifest) return manifest.status();
  ExpressionErrors errors;
  int clips = 0;
  for (const synth::CorpusEntry& entry : manifest.value()) {
    if (!entry.expressive || entry.expression.empty()) continue;
    Result<Clip> clip = read_bvh(o.corpus + "/" + entry.file);
    if (!clip) return clip.status();
    Result<Clip> truth = read_bvh(o.corpus + "/" + entry.expression);
    if (!truth) return truth.status();
    Result<ClipLayers> l = d.value().split(clip.value(), entry.file, o.filter());
    if (!l) return l.status();
    errors.add(clip.value(), l.value(), truth.value());
    ++clips;
  }
  if (clips == 0) return error_at(o.corpus + "/MANIFEST.tsv", "no expressive clips with ground truth");
  const ActivityFilter filter = o.filter();
  std::printf("%d expressive clips of %s; activity filter g = %g, b = %g; mean angles in degrees over frames and joints\n\n", clips,
              o.corpus.c_str(), filter.gain, filter.exponent);
  std::printf("| joint group | true E | error of raw E = O B^-1 | error of filtered E* |\n|---|---|---|---|\n");
  std::string csv = "group,joint_frames,true_deg,raw_error_deg,filtered_error_deg\n";
  for (const auto& [name, s] : errors.rows()) {
    const double n = static_cast<double>(s.joint_frames);
    std::printf("| %s | %.2f | %.2f | %.2f |\n", name.c_str(), kDegreesPerRadian * s.truth / n, kDegreesPerRadian * s.raw / n,
                kDegreesPerRadian * s.filtered / n);
    char buffer[256];
    std::snprintf(buffer, sizeof buffer, "%s,%ld,%.4f,%.4f,%.4f\n", name.c_str(), s.joint_frames, kDegreesPerRadian * s.truth / n,
                  kDegreesPerRadian * s.raw / n, kDegreesPerRadian * s.filtered / n);
    csv += buffer;
  }
  if (!o.csv.empty()) {
    DECOUPLE_RETURN_IF_ERROR(write_file_atomically(o.csv, csv));
    std::printf("\nwrote %s\n", o.csv.c_str());
  }
  return Status::success();
}

}  // namespace

void add_evaluate_command(CLI::App& app, Reporter& reporter) {
  auto o = std::make_shared<EvaluateOptions>();
  CLI::App* cmd = app.add_subcommand("evaluate", "Score the recovered expressiveness against a synthetic corpus's true E, per joint group");
  cmd->footer(
      "Columns: the true E's mean angle, the error of the raw residual E = O B^-1 of the network's B (no filter), and the error of "
      "the filtered E*. B' errs exactly as E* does, since E* B' = O = E_true B_true.");
  add_model_options(cmd, *o);
  cmd->add_option("corpus", o->corpus, "Corpus folder with MANIFEST.tsv and truth/")->required();
  cmd->add_option("--csv", o->csv, "Also write the table as CSV (group,joint_frames,true_deg,raw_error_deg,filtered_error_deg)");
  cmd->callback(reporter.callback([o] { return run_evaluate(*o); }));
}

}  // namespace decouple::cli
