#include "runtime/take_split.h"

#include "core/file_io.h"
#include "core/text.h"
#include "features/clip_features.h"
#include "features/feature_extractor.h"
#include "motion/kinematics.h"
#include "runtime/actor.h"
#include "runtime/live_session.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <condition_variable>
#include <deque>
#include <filesystem>
#include <memory>
#include <mutex>
#include <optional>
#include <thread>

namespace decouple {

Status take_split_applies(const Decoupler& model, const BvhHeader& take, const std::string& source) {
  DECOUPLE_RETURN_IF_ERROR(model.check_skeleton(take.skeleton, source));
  DECOUPLE_RETURN_IF_ERROR(model.check_body(take.skeleton, source));
  Result<ActorScale> scale = rest_actor_scale(take.skeleton, model.model().features);
  if (!scale) return located(source, scale.status().error());
  return Status::success();
}

namespace {

// One output file of the split, or none.
struct Output {
  std::optional<FileWriter> file;
  std::optional<BvhFrameWriter> bvh;
};

Status open_output(Output& out, const std::string& path, const TakeSplitFiles& files, const Skeleton& skeleton) {
  if (path.empty()) return Status::success();
  const std::string shown = files.shown_folder.empty() ? path : files.shown_folder + "/" + std::filesystem::path(path).filename().string();
  Result<FileWriter> f = FileWriter::create(path, shown);
  if (!f) return f.status();
  out.file.emplace(std::move(f).value());
  out.bvh.emplace(skeleton);
  return Status::success();
}

// Finished frames, a block at a time, for the writer thread: formatting the layers as text (Euler
// angles and decimals) is about half the work, so it runs on the second core.
struct Block {
  static constexpr int kFrames = 256;
  int frames = 0, first = 0;                                   // count, index of the first frame in the take
  std::vector<Quat> original, mechanics, expression, network;  // [kFrames * joints]
  std::vector<Eigen::Vector3d> translations;                   // [kFrames * translated]
  std::vector<float> activity;                                 // [kFrames * joints]
};

// Blocks from the split to the writer and back (spent blocks are reused, so at most kInFlight
// blocks exist whatever the take's length).
class BlockQueue {
 public:
  static constexpr std::size_t kInFlight = 4;
  BlockQueue(int joints, int translated) {
    for (std::size_t n = 0; n < kInFlight; ++n) {
      auto b = std::make_unique<Block>();
      const std::size_t frames = Block::kFrames;
      b->original.resize(frames * joints);
      b->mechanics.resize(frames * joints);
      b->expression.resize(frames * joints);
      b->network.resize(frames * joints);
      b->translations.resize(frames * translated);
      b->activity.resize(frames * joints);
      free_.push_back(std::move(b));
    }
  }
  // An empty block to fill (waits for the writer to hand one back).
  std::unique_ptr<Block> take_free() { return pop(free_); }
  void give_full(std::unique_ptr<Block> b) { push(full_, std::move(b)); }
  // The next full block, or null once finish() was called and none is left.
  std::unique_ptr<Block> take_full() { return pop(full_); }
  void give_free(std::unique_ptr<Block> b) { push(free_, std::move(b)); }
  void finish() {
    std::lock_guard<std::mutex> lock(mutex_);
    finished_ = true;
    changed_.notify_all();
  }

 private:
  std::unique_ptr<Block> pop(std::deque<std::unique_ptr<Block>>& from) {
    std::unique_lock<std::mutex> lock(mutex_);
    changed_.wait(lock, [&] { return !from.empty() || (&from == &full_ && finished_); });
    if (from.empty()) return nullptr;
    std::unique_ptr<Block> b = std::move(from.front());
    from.pop_front();
    return b;
  }
  void push(std::deque<std::unique_ptr<Block>>& to, std::unique_ptr<Block> b) {
    std::lock_guard<std::mutex> lock(mutex_);
    to.push_back(std::move(b));
    changed_.notify_all();
  }
  std::mutex mutex_;
  std::condition_variable changed_;
  std::deque<std::unique_ptr<Block>> free_, full_;
  bool finished_ = false;
};

// Pass 1 of a split: the frame count and the floor, from every frame's contact height (grown as
// read: the header's frame count is only checked once the lines run out). Only the legs are
// decoded (the toes and the joints above them, at the start of a line on most rigs); pass 2 reads
// and checks every value. `rotations`/`translations` are scratch, [joints] and [translated].
Status floor_pass(BvhFileReader& take, const FeatureSettings& settings, std::vector<Quat>& rotations,
                  std::vector<Eigen::Vector3d>& translations, TakeSplit& result) {
  const Skeleton& skeleton = take.header().skeleton;
  const std::vector<int> slots = skeleton.translation_slots();
  std::vector<double> lows;
  const FloorContact contact(skeleton, settings);
  std::vector<Eigen::Vector3d> positions(skeleton.size());
  std::vector<Quat> globals(skeleton.size());
  take.only_joints(contact.joints(skeleton));
  for (bool got = true;;) {
    DECOUPLE_RETURN_IF_ERROR(take.next(rotations.data(), translations.data(), got));
    if (!got) break;
    forward_kinematics_local(skeleton, slots, rotations.data(), translations.data(), positions.data(), globals.data());
    lows.push_back(contact.height(positions.data()));
  }
  result.frames = static_cast<int>(lows.size());
  result.floor_height = floor_from_contact_heights(lows);
  return Status::success();
}

// The split's output files, their headers written, and the activity table's columns (model
// joint, name): every joint but the root and hips.
struct TakeOutputs {
  Output mechanics, expression, network, additive, activity;
  std::vector<std::pair<int, std::string>> columns;

  Status open(const TakeSplitFiles& files, const Skeleton& skeleton, int frames, double frame_time, const std::vector<int>& global_joints) {
    DECOUPLE_RETURN_IF_ERROR(open_output(mechanics, files.mechanics, files, skeleton));
    DECOUPLE_RETURN_IF_ERROR(open_output(expression, files.expression, files, skeleton));
    DECOUPLE_RETURN_IF_ERROR(open_output(network, files.network, files, skeleton));
    DECOUPLE_RETURN_IF_ERROR(open_output(additive, files.additive, files, skeleton));
    DECOUPLE_RETURN_IF_ERROR(open_output(activity, files.frame_activity, files, skeleton));
    for (Output* o : {&mechanics, &expression, &network, &additive})
      if (o->file) o->file->buffer() += o->bvh->header(frames, frame_time);
    for (int j = 0; j < skeleton.size(); ++j)
      if (std::find(global_joints.begin(), global_joints.end(), j) == global_joints.end()) columns.emplace_back(j, skeleton.joints[j].name);
    if (activity.file) activity.file->buffer() += frame_activity_header(columns);
    return Status::success();
  }
  Status close() {
    for (Output* o : {&mechanics, &expression, &network, &additive, &activity})
      if (o->file) DECOUPLE_RETURN_IF_ERROR(o->file->close());
    return Status::success();
  }
};

// The writer thread's work: every output line of every finished block, in order, until the queue
// finishes. `translated` translations per frame; `frame_time` seconds.
void write_blocks(BlockQueue& queue, TakeOutputs& out, int joints, std::size_t translated, double frame_time) {
  auto write_line = [](Output& o, const Quat* r, const Eigen::Vector3d* t) {
    if (!o.file) return;
    o.bvh->append_line(o.file->buffer(), r, t);
    o.file->flush_if_full();
  };
  const std::vector<Eigen::Vector3d> no_translation(translated, Eigen::Vector3d::Zero());
  std::vector<Quat> additive(joints);
  for (std::unique_ptr<Block> b; (b = queue.take_full());) {
    for (int i = 0; i < b->frames; ++i) {
      const std::size_t r = static_cast<std::size_t>(i) * joints;
      const Eigen::Vector3d* t = &b->translations[i * translated];
      write_line(out.mechanics, &b->mechanics[r], t);
      if (out.additive.file) {  // O relative to B'; its translations O - B' are zero (B' has O's)
        for (int j = 0; j < joints; ++j) additive[j] = additive_rotation(b->mechanics[r + j], b->original[r + j]);
        write_line(out.additive, additive.data(), no_translation.data());
      }
      write_line(out.expression, &b->expression[r], t);
      write_line(out.network, &b->network[r], t);
      if (out.activity.file) {
        append_frame_activity(out.activity.file->buffer(), (b->first + i) * frame_time, &b->activity[r], out.columns);
        out.activity.file->flush_if_full();
      }
    }
    queue.give_free(std::move(b));
  }
}

// However pass 2 ends, the writer is given the last block, told to finish and joined before the
// outputs close.
struct WriterJoin {
  BlockQueue& queue;
  std::thread& writer;
  std::unique_ptr<Block>& block;
  ~WriterJoin() {
    if (!writer.joinable()) return;
    if (block && block->frames > 0) queue.give_full(std::move(block));
    queue.finish();
    writer.join();
  }
};

}  // namespace

Result<TakeSplit> split_take(const Decoupler& model, BvhFileReader& take, const TakeSplitOptions& options, const TakeSplitFiles& files) {
  const BvhHeader& header = take.header();
  const Skeleton& skeleton = header.skeleton;
  const std::string& source = take.path();
  DECOUPLE_RETURN_IF_ERROR(take_split_applies(model, header, source));
  const FeatureSettings& settings = model.model().features;
  const int joints = skeleton.size();
  // Pass 1 decodes only some joints; the others keep these values.
  std::vector<Quat> rotations(joints, Quat::Identity());
  std::vector<Eigen::Vector3d> translations(std::max(1, skeleton.translated_joint_count()), Eigen::Vector3d::Zero());

  // Pass 1: the floor, from every frame's contact height.
  TakeSplit result;
  DECOUPLE_RETURN_IF_ERROR(floor_pass(take, settings, rotations, translations, result));
  DECOUPLE_RETURN_IF_ERROR(take.rewind());
  take.only_joints({});

  // Pass 2: the layers, as a live session makes them on that floor, the frames held an ease's
  // worth for the foot fix's look-ahead and the network run on a group of frames at once.
  result.global_joints = model.global_joints(skeleton);
  TakeOutputs outputs;
  DECOUPLE_RETURN_IF_ERROR(outputs.open(files, skeleton, result.frames, header.frame_time, result.global_joints));
  const std::size_t translated = translations.size();
  BlockQueue queue(joints, static_cast<int>(translated));
  std::thread writer([&] { write_blocks(queue, outputs, joints, translated, header.frame_time); });
  std::unique_ptr<Block> block = queue.take_free();
  block->frames = block->first = 0;
  WriterJoin join{queue, writer, block};
  ActivitySummary summary(skeleton, result.global_joints);
  MotionMean motion(settings);
  auto emit = [&](const LiveFrame& out) {
    motion.add(out.features);
    const std::size_t r = static_cast<std::size_t>(block->frames) * joints;
    std::copy_n(out.input, joints, block->original.begin() + r);
    std::copy_n(out.mechanics, joints, block->mechanics.begin() + r);
    std::copy_n(out.expression, joints, block->expression.begin() + r);
    std::copy_n(out.network, joints, block->network.begin() + r);
    std::copy_n(out.activity, joints, block->activity.begin() + r);
    std::copy_n(out.translations, translated, block->translations.begin() + block->frames * translated);
    summary.add(out.activity, out.expression_model);
    if (++block->frames == Block::kFrames) {
      const int next = block->first + block->frames;
      queue.give_full(std::move(block));
      block = queue.take_free();
      block->frames = 0;
      block->first = next;
    }
  };
  LiveSessionOptions session_options;
  session_options.filter = options.filter;
  session_options.foot_fix = options.foot_fix;
  session_options.floor = result.floor_height;
  session_options.latency_frames = options.foot_fix ? look_ahead_frames(FootFixOptions{}, header.frame_time) : 0;
  session_options.group = Network::kMaxFrames;
  session_options.layers = {true, true, true};
  session_options.actor = options.actor;
  session_options.finger_posture_from_take = options.finger_posture_from_take;
  Result<LiveSession> made = LiveSession::create(model, skeleton, header.frame_time, std::nullopt, session_options, emit, source);
  if (!made) return made.status().error();
  LiveSession& session = made.value();
  for (bool got = true;;) {
    DECOUPLE_RETURN_IF_ERROR(take.next(rotations.data(), translations.data(), got));
    if (!got) break;
    if (session.frames_in() >= result.frames) return error_at(source, "the file changed while it was being split");
    session.push(rotations.data(), translations.data());
  }
  if (session.frames_in() != result.frames) return error_at(source, "the file changed while it was being split");
  session.finish();
  if (block->frames > 0) queue.give_full(std::move(block));
  queue.finish();
  writer.join();
  DECOUPLE_RETURN_IF_ERROR(outputs.close());
  result.activity = summary.result();
  result.speed = motion.speed();
  if (!files.activity.empty()) DECOUPLE_RETURN_IF_ERROR(write_file_atomically(files.activity, activity_csv(result.activity)));
  return result;
}

}  // namespace decouple
