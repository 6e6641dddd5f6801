// `decouple stream MODEL`: a live BVH stream decoupled frame by frame (a header, then one MOTION
// line per frame on stdin; the chosen layer's frames on stdout as they come).

#include "cli/commands.h"

#include "core/file_io.h"
#include "core/text.h"
#include "motion/bvh.h"
#include "runtime/actor.h"
#include "runtime/decoupler.h"
#include "runtime/foot_fix.h"
#include "runtime/live_session.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <functional>
#include <iostream>
#include <memory>
#include <optional>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>
namespace decouple::cli {
namespace {

struct StreamOptions : ModelOptions {
  std::string layer = "mechanics";
  bool no_foot_fix = false;
  double floor = std::nan("");
  double latency = 0.0;  // seconds each frame is held before it is written
  std::string input = "-";
};

// Lines and the header are capped, so endless input without a Frame Time line cannot exhaust memory.
constexpr std::size_t kMaxLine = std::size_t{1} << 20, kMaxHeader = std::size_t{4} << 20;

// Why reading stdin stopped, if it failed: a line too long or a read error (at `line_number`).
Status input_status(bool too_long, int line_number, const std::string& source) {
  if (too_long) return error_at(source + ":" + std::to_string(line_number + 1), "line longer than " + std::to_string(kMaxLine) + " bytes");
  if (std::ferror(stdin) || std::cin.bad())
    return error_at(source + ":" + std::to_string(line_number + 1), std::string("cannot read (") + std::strerror(errno) + ")");
  return Status::success();
}

// A failed write stops the stream at once instead of decoupling frames nobody receives.
Status output_status() {
  if (std::cout.good()) return Status::success();
  return error_at("stdout", std::string("cannot write (") + std::strerror(errno) + ")");
}

// The header: everything up to the Frame Time line, parsed by the ordinary reader.
Result<BvhHeader> read_header(std::string& line, int& line_number, const std::string& source) {
  std::string header;
  bool too_long = false;
  while (read_bounded_line(std::cin, line, kMaxLine, too_long)) {
    ++line_number;
    header += line + "\n";
    if (line.find("Frame Time") != std::string::npos) return parse_bvh_header(header, source);
    if (header.size() > kMaxHeader)
      return error_at(source + ":" + std::to_string(line_number),
                      "header longer than " + std::to_string(kMaxHeader >> 20) + " MiB without a 'Frame Time:' line");
  }
  DECOUPLE_RETURN_IF_ERROR(input_status(too_long, line_number, source));
  return error_at(source, "the stream ended before its header did (no 'Frame Time:' line)");
}

// A stream on another rig is mapped onto the model's skeleton with a mapping fixed from its first
// second: the up axis, and the twists when the rig's zero pose does not stand, come from motion.
constexpr double kMappingSeconds = 1.0;
constexpr int kMappingFrames = 480;
// Below this largest turn of any joint (radians) a first second holds too little motion to read
// twists from.
constexpr double kStillTurn = 10.0 * kRadiansPerDegree;

// What the stream's mapping decided, on stderr (stdout carries the frames): a user comparing a
// stream with `split` sees where they part, and a first second too still to decide from is named.
void report_mapping(const RigMapping& m, const Clip& first, bool saved) {
  std::string at_rest;
  for (int j = 0; j < m.skeleton().size(); ++j)
    if (m.rig_joint(j) < 0) at_rest += (at_rest.empty() ? "" : ", ") + m.skeleton().joints[j].name;
  std::cerr << "stream: mapping "
            << (saved ? "from the joint map's saved mapping" : "decided from the first " + std::to_string(first.num_frames) + " frames")
            << "; rest: " << (m.twist_from_motion() ? "twists from the motion" : "the rig's zero pose")
            << "; units: " << shortest_text(m.units()) << "; model joints at rest: " << (at_rest.empty() ? "none" : at_rest) << '\n';
  if (saved || !m.twist_from_motion()) return;
  // Twists read from the motion need motion: the largest turn of any joint over the first second.
  double moved = 0;
  for (int f = 1; f < first.num_frames; ++f)
    for (int j = 0; j < first.num_joints(); ++j) moved = std::max(moved, angle_between(first.rotation(f, j), first.rotation(0, j)));
  if (moved < kStillTurn)
    std::cerr << "stream: warning: the first second barely moves (largest turn " << fixed_text(moved * kDegreesPerRadian, 1)
              << " degrees), too little to read the rig's twists from; map a take offline (decouple map MODEL take.bvh --save-map "
                 "map.yaml) and stream with --joint-map map.yaml\n";
}

// Where the header's frame count sits in stdout, when stdout is a regular file (-1 otherwise).
struct FramesField {
  long offset = -1;
};
constexpr int kFramesWidth = 12;  // digits and padding: room for any count a stream can reach

// Writes `header` (BvhFrameWriter::header) to stdout, its "Frames: N" padded to kFramesWidth when
// stdout is a regular file, and says where that count is.
FramesField write_stream_header(std::string header) {
  FramesField field;
  std::cout.flush();
  struct stat st {};
  const auto at = header.find("Frames: ");
  // A file opened to append (>>) cannot be written in place: pwrite appends there.
  const bool in_place = ::fstat(STDOUT_FILENO, &st) == 0 && S_ISREG(st.st_mode) && (::fcntl(STDOUT_FILENO, F_GETFL) & O_APPEND) == 0;
  const off_t start = in_place ? ::lseek(STDOUT_FILENO, 0, SEEK_CUR) : -1;
  if (start >= 0 && at != std::string::npos) {
    const auto end = header.find('\n', at);
    const std::size_t digits = end - (at + 8);
    if (digits < static_cast<std::size_t>(kFramesWidth)) header.insert(end, kFramesWidth - digits, ' ');
    field.offset = static_cast<long>(start) + static_cast<long>(at) + 8;
  }
  std::cout << header << std::flush;
  return field;
}

// The header's frame count made `frames` (the frames written), in a file; into a pipe the header
// went out long ago, so the count stays the input header's and a note says so.
Status correct_frame_count(const FramesField& field, long frames) {
  if (field.offset < 0) {
    std::cerr << "stream: note: " << frames << " frames written, the header says otherwise (stdout is not a file to correct)\n";
    return Status::success();
  }
  std::string count = std::to_string(frames);
  count.resize(kFramesWidth, ' ');
  if (::pwrite(STDOUT_FILENO, count.data(), count.size(), static_cast<off_t>(field.offset)) != static_cast<ssize_t>(count.size()))
    return error_at("stdout", std::string("cannot correct the header's frame count (") + std::strerror(errno) + ")");
  return Status::success();
}

// The first second of a stream (at most kMappingFrames) into `first`, for the mapping to decide
// from; `rotations`/`translations` are where `next_frame` puts each frame. A read error after some
// frames goes to `early_error`, so the good frames before it still come out.
Status read_first_second(const std::function<Status(bool&)>& next_frame, const std::vector<Quat>& rotations,
                         const std::vector<Eigen::Vector3d>& translations, Clip& first, Status& early_error, const std::string& source) {
  // At most kMappingFrames, so a stream at 100 kHz does not buffer 100000 frames first.
  const int wanted = std::clamp(static_cast<int>(std::ceil(kMappingSeconds / first.frame_time)), 1, kMappingFrames);
  for (bool got = true; got && first.num_frames < wanted;) {
    if (Status read = next_frame(got); !read.ok()) {
      if (first.num_frames == 0) return read;
      early_error = read;
      break;
    }
    if (!got) break;
    first.rotations.insert(first.rotations.end(), rotations.begin(), rotations.end());
    first.translations.insert(first.translations.end(), translations.begin(), translations.begin() + first.num_translated);
    ++first.num_frames;
  }
  if (first.num_frames == 0) return error_at(source, "the stream ended before its first frame");
  return Status::success();
}

// The stream's input: stdin, or a file read through std::cin's buffer (the same reading), put
// back when this ends.
class StreamInput {
 public:
  StreamInput() = default;
  StreamInput(const StreamInput&) = delete;
  StreamInput& operator=(const StreamInput&) = delete;
  ~StreamInput() {
    if (saved_) std::cin.rdbuf(saved_);
  }
  /// "-" keeps stdin.
  Status open(const std::string& path) {
    if (path == "-") return Status::success();
    file_.open(path, std::ios::binary);
    if (!file_) return error_at(path, std::string("cannot open (") + std::strerror(errno) + ")");
    saved_ = std::cin.rdbuf(file_.rdbuf());
    return Status::success();
  }

 private:
  std::ifstream file_;
  std::streambuf* saved_ = nullptr;
};

Status run_stream(const StreamOptions& o) {
  const std::string source = o.input == "-" ? "stdin" : o.input;
  if (!o.read.amc.asf.empty()) return error_at("--asf", "stream reads BVH (a header, then a frame per line); --asf is for .amc clips");
  StreamInput input;
  DECOUPLE_RETURN_IF_ERROR(input.open(o.input));
  Result<Decoupler> d = load_decoupler(o.model, o.precision);
  if (!d) return d.status();
  Result<MapRequest> request = read_joint_map(o.joint_map);
  if (!request) return request.status();
  std::string line;
  int line_number = 0;
  Result<BvhHeader> header = read_header(line, line_number, source);
  if (!header) return header.status();
  const Skeleton& skeleton = header.value().skeleton;
  const double frame_time = header.value().frame_time;
  const int joints = skeleton.size();
  std::vector<Quat> rotations(joints);
  std::vector<Eigen::Vector3d> translations(std::max(1, skeleton.translated_joint_count()));
  const bool mechanics = o.layer == "mechanics";
  BvhFrameWriter writer(skeleton);  // the header, and each frame the session gives out
  BvhLineReader reader(skeleton);
  bool too_long = false;
  auto next_frame = [&](bool& got) -> Status {
    got = false;
    while (read_bounded_line(std::cin, line, kMaxLine, too_long)) {
      ++line_number;
      if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
      DECOUPLE_RETURN_IF_ERROR(reader.parse(line, rotations.data(), translations.data(), source, line_number));
      got = true;
      return Status::success();
    }
    return input_status(too_long, line_number, source);
  };

  // On another rig: a saved mapping, or the first second of frames fixes it (they come out a
  // second late).
  Clip first = Clip::make(skeleton, 0, frame_time);
  Status early_error = Status::success();  // a read error after some frames of the first second
  std::optional<RigMapping> mapping;
  if (live_needs_mapping(d.value(), skeleton, request.value())) {
    if (!request.value().frozen)
      DECOUPLE_RETURN_IF_ERROR(read_first_second(next_frame, rotations, translations, first, early_error, source));
    Result<RigMapping> mapped = live_mapping(d.value(), first, request.value(), source);
    if (!mapped) return mapped.status();
    mapping = std::move(mapped).value();
    report_mapping(*mapping, first, request.value().frozen.has_value());
  }
  // The floor: --floor, else the saved mapping's (the offline split's), else the first frame's.
  LiveSessionOptions options;
  options.floor = !std::isnan(o.floor) ? std::optional<double>(o.floor) : request.value().floor;
  options.filter = o.filter();
  // Body mechanics keeps the input's planted feet (runtime/foot_fix.h): causally, or looking
  // --latency seconds ahead as the offline split does.
  options.foot_fix = !o.no_foot_fix;
  options.latency_frames = static_cast<int>(std::lround(o.latency / frame_time));
  options.layers = {mechanics, !mechanics, false};
  Result<ActorConstants> actor = load_actor(o.actor, d.value(), skeleton, source);
  if (!actor) return actor.status();
  options.actor = std::move(actor).value();
  options.finger_posture_from_take = o.finger_posture_from_take();
  // Each frame is flushed as it is made: a live consumer waits for it.
  MotionMean motion(d.value().model().features);
  auto write_frame = [&](const LiveFrame& f) {
    std::cout << writer.line(mechanics ? f.mechanics : f.expression, f.translations) << std::flush;
    motion.add(f.features);
  };
  Result<LiveSession> session = LiveSession::create(d.value(), skeleton, frame_time, std::move(mapping), options, write_frame, source);
  if (!session) return session.status();
  LiveSession& live = session.value();
  if (o.latency > 0)
    std::cerr << "stream: latency " << options.latency_frames << " frames; the foot fix looks " << live.look_ahead() << " ahead\n";
  bool floor_told = false;
  auto process = [&]() -> Status {
    live.push(rotations.data(), translations.data());
    if (!floor_told) {  // the floor in use, once known (after the first frame when the stream finds it)
      floor_told = true;
      std::cerr << "stream: floor at " << fixed_text(live.floor_height(), 3) << " (model units, "
                << (!std::isnan(o.floor) ? "--floor"
                    : options.floor      ? "the joint map's, the offline split's"
                                         : "the first frame's lower toe")
                << ")\n";
    }
    return output_status();
  };
  // Into a file, the header's frame count is padded, so that the count of frames really written
  // replaces it at the end (a live header's count is a guess, and a stream may end early).
  const FramesField frames_field = write_stream_header(writer.header(header.value().frames, frame_time));
  DECOUPLE_RETURN_IF_ERROR(output_status());
  auto all_frames = [&]() -> Status {
    for (int f = 0; f < first.num_frames; ++f) {
      const std::size_t i = static_cast<std::size_t>(f);
      std::copy_n(&first.rotations[i * joints], joints, rotations.begin());
      std::copy_n(first.translations.data() + i * first.num_translated, first.num_translated, translations.begin());
      DECOUPLE_RETURN_IF_ERROR(process());
    }
    if (!early_error.ok()) return early_error;
    for (bool got = true;;) {
      DECOUPLE_RETURN_IF_ERROR(next_frame(got));
      if (!got) return Status::success();
      DECOUPLE_RETURN_IF_ERROR(process());
    }
  };
  // However the input ends, the frames held back come out and the header's count is made right,
  // so what was written reads back.
  const Status read = all_frames();
  const long written_frames = live.frames_in();
  live.finish();
  for (const std::string& warning : motion_warnings(options.actor, d.value().adaptation_speeds(), motion.speed(), source))
    std::cerr << "stream: warning: " << warning << '\n';
  if (const Status written = output_status(); !written.ok()) return read.ok() ? written : read;
  if (written_frames != header.value().frames) DECOUPLE_RETURN_IF_ERROR(correct_frame_count(frames_field, written_frames));
  return read;
}

}  // namespace

void add_stream_command(CLI::App& app, Reporter& reporter) {
  auto o = std::make_shared<StreamOptions>();
  CLI::App* cmd = app.add_subcommand(
      "stream", "Decouple a live BVH stream: a header then one MOTION line per frame on stdin, decoupled frames on stdout");
  add_model_options(cmd, *o);
  cmd->add_option("input", o->input, "BVH stream to read: a file, or - for stdin (the default)")->capture_default_str();
  cmd->add_option("--layer", o->layer, "Which layer to write: mechanics (B') or expression (E*)")
      ->check(CLI::IsMember({"mechanics", "expression"}))
      ->capture_default_str();
  cmd->add_option("--floor", o->floor, "Floor height along the up axis (default: the lower toe in the first frame)")
      ->check(finite_number());
  cmd->add_option("--latency", o->latency,
                  "Seconds each frame waits before it is written, so the foot fix can look ahead as split's does (0.1 s, its ease, "
                  "is all it uses): with --floor at split's floor the stream then writes what split does")
      ->capture_default_str()
      ->check(number_in(0.0, 10.0));
  add_actor_option(cmd, o->actor);
  add_finger_posture_option(cmd, o->finger_posture);
  add_foot_fix_option(cmd, o->no_foot_fix);
  cmd->callback(reporter.callback([o] { return run_stream(*o); }));
}

}  // namespace decouple::cli
