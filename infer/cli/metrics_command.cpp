// `decouple metrics CLIP [--against OTHER]`: how planted a clip's feet are (foot-skate ratio,
// contacts), whether another clip steps when it does (contact F1), on any humanoid rig, and how far
// apart their poses are (pose distance: the CC and SC++ of metrics/pose_metrics.h).

#include "cli/commands.h"

#include "core/file_io.h"
#include "core/text.h"
#include "features/clip_features.h"
#include "metrics/foot_metrics.h"
#include "metrics/pose_metrics.h"
#include "motion/resample.h"

#include <nlohmann/json.hpp>

#include <iostream>
#include <memory>
#include <optional>

namespace decouple::cli {
namespace {

struct MetricsOptions {
  std::string clip, against, frames;  // frames: per-pair CSV path, or empty
  ClipFileOptions read;
  SkateSettings skate;
  bool json = false;
};

// Share of frames each foot is down, by the features' detector (joints read by role).
Result<std::array<double, 2>> contact_shares(const Clip& clip, const std::string& source) {
  FeatureSettings fs;
  fs.joints = joints_by_role(clip.skeleton);
  Result<ClipFeatures> f = extract_clip_features(clip, fs);
  if (!f) return located(source, f.status()).error();
  std::array<double, 2> share{0, 0};
  for (int i = 0; i < clip.num_frames; ++i)
    for (int side = 0; side < 2; ++side) share[side] += f.value().contact[2 * static_cast<std::size_t>(i) + side];
  for (double& s : share) s /= std::max(1, clip.num_frames);
  return share;
}

// One row per frame pair: for each foot its height above the floor, raw and averaged speed, and
// whether it skates, so a user can find where an edit slides.
std::string skate_frames_csv(const FootSkate& s, double frame_time) {
  std::string csv =
      "pair,time_s,left_height_m,left_speed_m_s,left_mean_speed_m_s,left_skates,"
      "right_height_m,right_speed_m_s,right_mean_speed_m_s,right_skates\n";
  for (std::size_t p = 0; p < s.samples[0].size(); ++p) {
    csv += std::to_string(p) + ',' + fixed_text(static_cast<double>(p) * frame_time, 4);
    for (int side = 0; side < 2; ++side) {
      const FootSample& f = s.samples[side][p];
      csv += ',' + fixed_text(f.height_m, 4) + ',' + fixed_text(f.speed_m_s, 4) + ',' + fixed_text(f.mean_speed_m_s, 4) + ',' +
             (f.skates ? '1' : '0');
    }
    csv += '\n';
  }
  return csv;
}

Status run_metrics(const MetricsOptions& o) {
  Result<Clip> clip = read_clip_file(o.clip, o.read);
  if (!clip) return clip.status();
  Result<FootSkate> skate = foot_skate(clip.value(), FeatureSettings{}, o.skate, o.clip);
  if (!skate) return skate.status();
  Result<std::array<double, 2>> shares = contact_shares(clip.value(), o.clip);
  if (!shares) return shares.status();
  std::optional<ContactF1> f1;
  std::optional<PoseDistance> pose;
  if (!o.against.empty()) {
    Result<Clip> other = read_clip_file(o.against, o.read);
    if (!other) return other.status();
    // Frame by frame at the first clip's rate, over the shorter.
    Result<std::pair<Clip, Clip>> timed = match_timing(clip.value(), other.value(), false, o.against);
    if (!timed) return timed.status();
    Result<ContactF1> c = contact_f1(timed.value().first, timed.value().second, FeatureSettings{}, o.against);
    if (!c) return c.status();
    f1 = c.value();
    // The other clip stretched to this one's length (the style-transfer papers' CC and SC++).
    Result<PoseDistance> d = pose_distance(clip.value(), other.value(), FeatureSettings{}, {}, o.against);
    if (!d) return d.status();
    pose = d.value();
  }
  const FootSkate& s = skate.value();
  const Skeleton& sk = clip.value().skeleton;
  if (!o.frames.empty()) DECOUPLE_RETURN_IF_ERROR(write_file_atomically(o.frames, skate_frames_csv(s, clip.value().frame_time)));
  if (o.json) {
    nlohmann::ordered_json j;
    j["clip"] = o.clip;
    j["frames"] = clip.value().num_frames;
    j["frame_rate"] = clip.value().frame_rate();
    j["units_per_metre"] = s.units_per_metre;
    j["floor_height"] = s.floor_height;
    j["foot_skate"] = {{"ratio", s.ratio},
                       {"left", s.foot[0]},
                       {"right", s.foot[1]},
                       {"frame_pairs", s.frame_pairs},
                       {"contact_height_m", o.skate.contact_height_m},
                       {"speed_m_s", o.skate.speed_m_s},
                       {"joints", {sk.joints[s.contact_joint[0]].name, sk.joints[s.contact_joint[1]].name}}};
    j["contact_share"] = {{"left", shares.value()[0]}, {"right", shares.value()[1]}};
    if (f1)
      j["against"] = {{"clip", o.against},
                      {"frames", f1->frames},
                      {"contact_f1", f1->f1},
                      {"precision", f1->precision},
                      {"recall", f1->recall},
                      {"pose_distance_m", pose->sum_m},
                      {"pose_distance_per_joint_m", pose->per_joint_m},
                      {"pose_distance_joints", pose->joints}};
    std::cout << j.dump(2) << '\n';
    return Status::success();
  }
  std::cout << o.clip << ": " << clip.value().num_frames << " frames at " << fixed_text(clip.value().frame_rate(), 3) << " Hz, "
            << shortest_text(s.units_per_metre) << " units per metre, floor at " << fixed_text(s.floor_height, 2) << '\n'
            << "foot skate    " << fixed_text(s.ratio, 4) << " of " << s.frame_pairs << " frame pairs (left " << fixed_text(s.foot[0], 4)
            << ", right " << fixed_text(s.foot[1], 4) << "; " << sk.joints[s.contact_joint[0]].name << " and "
            << sk.joints[s.contact_joint[1]].name << " within " << shortest_text(o.skate.contact_height_m) << " m of the floor above "
            << shortest_text(o.skate.speed_m_s) << " m/s)\n"
            << "contacts      left foot down " << fixed_text(100 * shares.value()[0], 1) << "% of frames, right "
            << fixed_text(100 * shares.value()[1], 1) << "%\n";
  if (f1)
    std::cout << "against       " << o.against << ": contact F1 " << fixed_text(f1->f1, 4) << " (precision " << fixed_text(f1->precision, 4)
              << ", recall " << fixed_text(f1->recall, 4) << ") over " << f1->frames << " frames\n"
              << "              pose distance " << fixed_text(pose->sum_m, 4) << " m summed over " << pose->joints << " joints ("
              << fixed_text(pose->per_joint_m, 4)
              << " m per joint; hips-relative, facing-normalised, the other clip stretched to this one's length: CC or SC++)\n";
  return Status::success();
}

}  // namespace

void add_metrics_command(CLI::App& app, Reporter& reporter) {
  auto o = std::make_shared<MetricsOptions>();
  CLI::App* cmd = app.add_subcommand(
      "metrics", "Foot-skate ratio and contacts of a clip; with --against, contact F1 and pose distance (CC/SC++) to another");
  cmd->add_option("clip", o->clip, "Clip on any humanoid rig (BVH, or AMC with its ASF)")->required();
  cmd->add_option("--against", o->against,
                  "Another clip: contact F1 of its footsteps against the first's (resampled to its rate) and the pose distance (CC/SC++)");
  add_clip_read_options(cmd, o->read);
  cmd->add_option("--contact-height", o->skate.contact_height_m, "Metres above the floor within which a foot may skate")
      ->capture_default_str()
      ->check(number_in(1e-4, 1.0));
  cmd->add_option("--skate-speed", o->skate.speed_m_s, "Horizontal speed in m/s above which a foot near the floor skates")
      ->capture_default_str()
      ->check(number_in(1e-3, 100.0));
  cmd->add_option("--floor", o->skate.floor_height,
                  "The floor's coordinate along the up axis in file units (default: the clip's own; give an edit its source's)")
      ->check(number_in(-1e9, 1e9));
  cmd->add_option("--units-per-metre", o->skate.units_per_metre, "The clip's length units per metre (default: from the actor's height)")
      ->check(number_in(1e-3, 1e6));
  cmd->add_option(
      "--frames", o->frames,
      "Write a CSV row per frame pair: each foot's height above the floor (m), speed and averaged speed (m/s), and whether it skates");
  cmd->add_flag("--json", o->json, "Print JSON instead of text");
  cmd->callback(reporter.callback([o] { return run_metrics(*o); }));
}

}  // namespace decouple::cli
