#include "motion/bvh.h"

#include "core/file_io.h"
#include "core/lane_math.h"
#include "core/text.h"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <unordered_map>

namespace decouple {
namespace {

// Sanity caps, checked before anything is allocated from a count in the file.
constexpr int kMaxJoints = 10000;
constexpr long long kMaxFrames = 100'000'000;
// Joints nest by recursion; this bounds the stack a hostile file can demand. Real rigs nest under
// 30 deep (Mixamo's fingertips: 12); 2048 overflowed an 8 MB stack under AddressSanitizer.
constexpr int kMaxDepth = 256;
// Real rigs name joints in under 40 characters ("mixamorig:LeftHandThumb1"); a longer name is a
// damaged file.
constexpr std::size_t kMaxNameLength = 256;

bool is_space(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\f' || c == '\v'; }
bool is_blank(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\f' || c == '\v'; }

// Exact powers of ten: every one up to 1e22 is representable in a double.
constexpr double kPow10[] = {1e0,  1e1,  1e2,  1e3,  1e4,  1e5,  1e6,  1e7,  1e8,  1e9,  1e10, 1e11,
                             1e12, 1e13, 1e14, 1e15, 1e16, 1e17, 1e18, 1e19, 1e20, 1e21, 1e22};

// Clinger's fast path for the plain decimals that fill motion lines ("-12.3456", "1.5e-3"): with
// at most 15 significant digits the digits form an exact integer m < 2^53, and m * 10^e or
// m / 10^-e for |e| <= 22 is one correctly rounded operation on exact operands, so the result is
// bit-identical to std::from_chars. Reads from b up to the first blank or e; returns where it
// stopped, or nullptr (caller falls back to from_chars) for anything it does not handle.
const char* parse_decimal_fast(const char* b, const char* e, double& out) {
  const char* p = b;
  const bool negative = p != e && *p == '-';
  if (negative) ++p;
  std::uint64_t mantissa = 0;
  int digits = 0, exponent = 0;
  bool any = false;
  for (; p != e && *p >= '0' && *p <= '9'; ++p, any = true) {
    if (mantissa == 0 && *p == '0') continue;  // leading zeros are not significant
    mantissa = mantissa * 10 + static_cast<unsigned>(*p - '0');
    ++digits;
  }
  if (p != e && *p == '.') {
    for (++p; p != e && *p >= '0' && *p <= '9'; ++p, any = true) {
      if (mantissa == 0 && *p == '0') {
        --exponent;
        continue;
      }
      mantissa = mantissa * 10 + static_cast<unsigned>(*p - '0');
      ++digits;
      --exponent;
    }
  }
  if (!any || digits > 15) return nullptr;
  if (p != e && (*p == 'e' || *p == 'E')) {
    ++p;
    const bool exp_negative = p != e && *p == '-';
    if (p != e && (*p == '-' || *p == '+')) ++p;
    if (p == e || *p < '0' || *p > '9') return nullptr;
    int x = 0;
    for (; p != e && *p >= '0' && *p <= '9'; ++p) {
      x = x * 10 + (*p - '0');
      if (x > 1000) return nullptr;
    }
    exponent += exp_negative ? -x : x;
  }
  if ((p != e && !is_blank(*p)) || exponent < -22 || exponent > 22) return nullptr;
  double v = static_cast<double>(mantissa);
  v = exponent < 0 ? v / kPow10[-exponent] : v * kPow10[exponent];
  out = negative ? -v : v;
  return p;
}

}  // namespace

bool parse_bvh_number(std::string_view s, double& out) {
  const char* b = s.data();
  const char* e = b + s.size();
  if (b != e && *b == '+') ++b;
  if (b == e) return false;
  if (parse_decimal_fast(b, e, out) == e) return true;
  auto [ptr, ec] = std::from_chars(b, e, out);
  return ec == std::errc() && ptr == e;
}

namespace {

bool parse_double(std::string_view s, double& out) { return parse_bvh_number(s, out); }

// The values of one motion line: false with `why` (no location) on a bad token or count.
// `found` is 0 for a blank line.
// With `prefix`, reads the first `channel_count` values and ignores the rest of the line.
bool parse_motion_values(std::string_view line, int channel_count, double* values, int& found, std::string& why, bool prefix = false) {
  const char* c = line.data();
  const char* end = c + line.size();
  int k = 0;
  while (true) {
    while (c < end && is_blank(*c)) ++c;
    if (c == end || *c == '\n') break;
    if (k == channel_count) {
      if (prefix) break;
      why = "too many values on a motion line: expected " + std::to_string(channel_count) + " (the channels the HIERARCHY declares)";
      return false;
    }
    double v;
    // One pass over the digits for plain decimals; everything else through parse_double.
    if (const char* stop = *c == '+' ? nullptr : parse_decimal_fast(c, end, v)) {
      values[k++] = v;
      c = stop;
      continue;
    }
    const char* token_end = c;
    while (token_end < end && !is_blank(*token_end)) ++token_end;
    const std::string_view token(c, token_end - c);
    if (!parse_double(token, v)) {
      why = "expected a number, found " + quoted(token) + " (value " + std::to_string(k + 1) + ")";
      return false;
    }
    if (!std::isfinite(v)) {
      why = "non-finite value " + quoted(token) + " (value " + std::to_string(k + 1) + ")";
      return false;
    }
    values[k++] = v;
    c = token_end;
  }
  found = k;
  if (k > 0 && k != channel_count) {
    why = "motion line has " + std::to_string(k) + " values, expected " + std::to_string(channel_count) +
          " (the channels the HIERARCHY declares)";
    return false;
  }
  return true;
}

}  // namespace

// Channel values of one frame -> local rotations [joints] and translations [slots]. Rotation
// channels compose in file order (R = R_first * R_second * R_third), degrees to radians. The
// half-angles' sines and cosines of a whole line are computed first, together
// (core/lane_math.h); then each channel turns its joint's rotation about one axis.
class FrameDecoder {
 public:
  explicit FrameDecoder(const Skeleton& s) : skeleton_(s), slots_(s.translation_slots()) {
    std::size_t rotation_channels = 0;
    for (const Joint& joint : s.joints)
      for (Channel c : joint.channels)
        if (c >= Channel::Xrotation) ++rotation_channels;
    const std::size_t lanes = (rotation_channels + kBlock - 1) / kBlock * kBlock;
    degrees_.assign(lanes, 0.0);
    sin_.resize(lanes);
    cos_.resize(lanes);
  }

  const Skeleton& skeleton() const { return skeleton_; }

  // Values `v` of the first `joints` joints (all of them for a whole line).
  void decode(const double* v, int joints, Quat* rotations, Eigen::Vector3d* translations) {
    const Skeleton& s = skeleton_;
    std::size_t n = 0;
    const double* w = v;
    for (int j = 0; j < joints; ++j)
      for (Channel c : s.joints[j].channels) {
        const double x = *w++;
        if (c >= Channel::Xrotation) degrees_[n++] = x;
      }
    for (std::size_t at = 0; at < n; at += kBlock) {
      Lanes<kBlock> sin_half, cos_half;
      sin_cos_half_degrees(Lanes<kBlock>(Eigen::Map<const Lanes<kBlock>>(&degrees_[at])), sin_half, cos_half);
      Eigen::Map<Lanes<kBlock>> sin_out(&sin_[at]), cos_out(&cos_[at]);
      sin_out = sin_half;
      cos_out = cos_half;
    }
    n = 0;
    for (int j = 0; j < joints; ++j) {
      const Joint& joint = s.joints[j];
      double qw = 1.0, qx = 0.0, qy = 0.0, qz = 0.0;
      Eigen::Vector3d t = joint.offset;
      for (Channel c : joint.channels) {
        const double x = *v++;
        const int axis = static_cast<int>(c) % 3;
        if (c < Channel::Xrotation) {
          t[axis] = x;
          continue;
        }
        // q * (cos + sin * axis): the Hamilton product with a unit axis, its zero terms left out.
        const double sn = sin_[n], cs = cos_[n];
        ++n;
        const double w0 = qw, x0 = qx, y0 = qy, z0 = qz;
        if (axis == 0) {
          qw = w0 * cs - x0 * sn, qx = x0 * cs + w0 * sn, qy = y0 * cs + z0 * sn, qz = z0 * cs - y0 * sn;
        } else if (axis == 1) {
          qw = w0 * cs - y0 * sn, qx = x0 * cs - z0 * sn, qy = y0 * cs + w0 * sn, qz = z0 * cs + x0 * sn;
        } else {
          qw = w0 * cs - z0 * sn, qx = x0 * cs + y0 * sn, qy = y0 * cs - x0 * sn, qz = z0 * cs + w0 * sn;
        }
      }
      rotations[j] = Quat(qw, qx, qy, qz);
      if (slots_[j] >= 0) translations[slots_[j]] = t;
    }
  }

 private:
  static constexpr int kBlock = 8;
  Skeleton skeleton_;
  std::vector<int> slots_;
  std::vector<double> degrees_, sin_, cos_;  // per rotation channel, padded to whole blocks
};

namespace {

struct Token {
  std::string_view text;  // empty at end of input
  int line = 0;
};

// Recursive-descent reader for the HIERARCHY/MOTION grammar. Braces are tokens of their own even
// when glued to a word; joint names run to the end of their line (some exporters put spaces in).
class Parser {
 public:
  Parser(std::string_view text, std::string_view name) : text_(text), name_(name) {}

  Result<Clip> parse() {
    Result<BvhHeader> header = parse_header();
    if (!header) return Error{header.message()};
    if (header.value().frames < 1) return error(count_line_, "Frames: must be at least 1, found 0");
    return parse_motion(header.value().frames, header.value().frame_time);
  }

  // HIERARCHY through "Frame Time:", leaving pos_ at the first motion line.
  Result<BvhHeader> parse_header() {
    Token t = next();
    if (t.text.empty()) return error(t.line, "empty file: expected HIERARCHY");
    if (t.text != "HIERARCHY") return error(t.line, "expected HIERARCHY, found " + quoted(t.text));
    t = next();
    // Some exporters declare the root as JOINT (one of alinen/bvh-python's samples; Blender reads
    // such files): the first joint is the root whatever its keyword.
    if (t.text != "ROOT" && t.text != "JOINT") return error(t.line, "expected ROOT, found " + describe(t));
    DECOUPLE_RETURN_IF_ERROR(parse_joint(-1, t.line, t.text == "ROOT" ? "ROOT" : "JOINT", 0));
    t = next();
    if (t.text == "ROOT") return error(t.line, "second ROOT " + quoted(rest_of_line()) + ": only one root per file is supported");
    if (t.text != "MOTION") return error(t.line, "expected MOTION after the hierarchy, found " + describe(t));

    // "Frames: N" (also "Frames : N").
    t = next();
    if (t.text == "Frames") {
      Token colon = next();
      if (colon.text != ":") return error(colon.line, "expected ':' after Frames, found " + describe(colon));
    } else if (t.text != "Frames:") {
      return error(t.line, "expected 'Frames:', found " + describe(t));
    }
    Token count = next();
    long long frames = 0;
    {
      const char* b = count.text.data();
      auto [ptr, ec] = std::from_chars(b, b + count.text.size(), frames);
      if (count.text.empty() || ec != std::errc() || ptr != b + count.text.size())
        return error(count.line, "expected a whole number of frames after 'Frames:', found " + describe(count));
    }
    // A live stream's header may announce 0 frames; a file must hold at least one (parse()).
    if (frames < 0) return error(count.line, "Frames: must be at least 1, found " + std::to_string(frames));
    count_line_ = count.line;
    if (frames > kMaxFrames)
      return error(count.line, "Frames: " + std::to_string(frames) + " exceeds the limit of " + std::to_string(kMaxFrames));

    // "Frame Time: T".
    t = next();
    Token time_word = next();
    if (t.text != "Frame" || (time_word.text != "Time:" && time_word.text != "Time"))
      return error(t.line, "expected 'Frame Time:', found " + describe(t));
    if (time_word.text == "Time") {
      Token colon = next();
      if (colon.text != ":") return error(colon.line, "expected ':' after Frame Time, found " + describe(colon));
    }
    Token time_tok = next();
    double frame_time = 0.0;
    if (!parse_double(time_tok.text, frame_time) || !std::isfinite(frame_time))
      return error(time_tok.line, "expected a number after 'Frame Time:', found " + describe(time_tok));
    if (!(frame_time > 0.0)) return error(time_tok.line, "Frame Time must be positive, found " + std::string(time_tok.text));
    if (frame_time < kMinFrameTime || frame_time > kMaxFrameTime)
      return error(time_tok.line, "Frame Time " + quoted(time_tok.text) + " s is outside 0.00001 to 60 s (100 kHz to a frame a minute)");
    if (!rest_of_line().empty()) return error(line_, "unexpected text after the frame time");
    skip_line_end();

    // The parser has checked each joint with its line; this catches anything whole-skeleton.
    if (Status s = skeleton_.validate(); !s.ok()) return error(0, s.message());
    return BvhHeader{skeleton_, static_cast<int>(frames), frame_time, pos_, line_};
  }

 private:
  Error error(int line, const std::string& message) const {
    if (line <= 0) return error_at(std::string(name_), message);
    return error_at(std::string(name_) + ":" + std::to_string(line), message);
  }
  static std::string describe(const Token& t) { return t.text.empty() ? "end of file" : quoted(t.text); }

  Token next() {
    while (pos_ < text_.size() && is_space(text_[pos_])) {
      if (text_[pos_] == '\n') ++line_;
      ++pos_;
    }
    Token t{{}, line_};
    if (pos_ >= text_.size()) return t;
    const std::size_t start = pos_;
    if (text_[pos_] == '{' || text_[pos_] == '}') {
      ++pos_;
    } else {
      while (pos_ < text_.size() && !is_space(text_[pos_]) && text_[pos_] != '{' && text_[pos_] != '}') ++pos_;
    }
    t.text = text_.substr(start, pos_ - start);
    return t;
  }

  // The rest of the current line, trimmed; leaves pos_ at the line end. A trailing '{' is left
  // unread so that "JOINT Name {" works.
  std::string_view rest_of_line() {
    std::size_t end = pos_;
    while (end < text_.size() && text_[end] != '\n') ++end;
    std::size_t b = pos_, e = end;
    while (b < e && is_blank(text_[b])) ++b;
    while (e > b && is_blank(text_[e - 1])) --e;
    if (e > b && text_[e - 1] == '{') {
      end = e - 1;
      --e;
      while (e > b && is_blank(text_[e - 1])) --e;
    }
    pos_ = end;
    return text_.substr(b, e - b);
  }

  void skip_line_end() {
    while (pos_ < text_.size() && text_[pos_] != '\n') ++pos_;
    if (pos_ < text_.size()) {
      ++pos_;
      ++line_;
    }
  }

  Status expect(std::string_view word, const std::string& context) {
    Token t = next();
    if (t.text != word) return error(t.line, "expected " + std::string(word) + context + ", found " + describe(t));
    return Status::success();
  }

  Status parse_vector(Eigen::Vector3d& v, const char* what) {
    for (int i = 0; i < 3; ++i) {
      Token t = next();
      if (!parse_double(t.text, v[i])) return error(t.line, std::string("expected a number in ") + what + ", found " + describe(t));
      if (!std::isfinite(v[i])) return error(t.line, std::string("non-finite value in ") + what + ": " + quoted(t.text));
    }
    return Status::success();
  }

  // After ROOT or JOINT: name, then { OFFSET, CHANNELS, children or End Site, }.
  Status parse_joint(int parent, int keyword_line, const char* keyword, int depth) {
    const std::string name(rest_of_line());
    if (name.empty()) return error(keyword_line, std::string(keyword) + " without a name");
    if (name.size() > kMaxNameLength)
      return error(keyword_line, std::string(keyword) + " name " + quoted(name) + " is longer than " + std::to_string(kMaxNameLength) +
                                     " characters (a file with CR-only line ends?)");
    // Names are written back verbatim ("JOINT name" then "{" on the next line), so a brace or a
    // control character in one would not read back as the same skeleton (found by fuzz_bvh:
    // "JOINT Arm\x0e{\t{" gave a joint named "Arm\x0e{"). Spaces are fine ("Bip01 L Thigh").
    for (const char c : name)
      if (c == '{' || c == '}' || (static_cast<unsigned char>(c) < 0x20 && c != '\t') || c == 0x7f)
        return error(keyword_line, std::string(keyword) + " name " + quoted(name) + " holds " +
                                       (c == '{' || c == '}' ? "a brace" : "a control character") +
                                       " (a missing line break, or a damaged file?)");
    if (depth >= kMaxDepth) return error(keyword_line, "joints nested more than " + std::to_string(kMaxDepth) + " deep");
    if (static_cast<int>(skeleton_.joints.size()) >= kMaxJoints)
      return error(keyword_line, "more than " + std::to_string(kMaxJoints) + " joints");
    auto [it, inserted] = first_line_.emplace(name, keyword_line);
    if (!inserted)
      return error(keyword_line, "duplicate joint name " + quoted(name) + " (first defined at line " + std::to_string(it->second) + ")");
    DECOUPLE_RETURN_IF_ERROR(expect("{", " after " + std::string(keyword) + " " + quoted(name)));
    const int index = static_cast<int>(skeleton_.joints.size());
    skeleton_.joints.push_back(Joint{});
    skeleton_.joints[index].name = name;
    skeleton_.joints[index].parent = parent;

    DECOUPLE_RETURN_IF_ERROR(expect("OFFSET", " in joint " + quoted(name)));
    Eigen::Vector3d offset;
    DECOUPLE_RETURN_IF_ERROR(parse_vector(offset, "OFFSET"));
    skeleton_.joints[index].offset = offset;

    Token t = next();
    if (t.text != "CHANNELS") return error(t.line, "expected CHANNELS, found " + describe(t));
    Token n_tok = next();
    int n = 0;
    {
      const char* b = n_tok.text.data();
      auto [ptr, ec] = std::from_chars(b, b + n_tok.text.size(), n);
      if (n_tok.text.empty() || ec != std::errc() || ptr != b + n_tok.text.size() || n < 0 || n > 6)
        return error(n_tok.line, "expected a channel count from 0 to 6 after CHANNELS, found " + describe(n_tok));
    }
    std::vector<Channel> channels;
    for (int i = 0; i < n; ++i) {
      Token c = next();
      std::optional<Channel> ch = parse_channel(c.text);
      if (!ch) return error(c.line, "unknown channel " + describe(c) + " (CHANNELS " + std::to_string(n) + " declared)");
      channels.push_back(*ch);
    }
    skeleton_.joints[index].channels = channels;
    Skeleton one;
    one.joints.push_back(skeleton_.joints[index]);
    one.joints[0].parent = -1;
    if (Status s = one.validate(); !s.ok()) return error(n_tok.line, s.message());

    while (true) {
      t = next();
      if (t.text == "}") return Status::success();
      if (t.text == "JOINT") {
        DECOUPLE_RETURN_IF_ERROR(parse_joint(index, t.line, "JOINT", depth + 1));
      } else if (t.text == "End") {
        DECOUPLE_RETURN_IF_ERROR(expect("Site", " after End"));
        if (skeleton_.joints[index].end_site) return error(t.line, "second End Site in joint " + quoted(name));
        DECOUPLE_RETURN_IF_ERROR(expect("{", " after End Site"));
        DECOUPLE_RETURN_IF_ERROR(expect("OFFSET", " in End Site"));
        Eigen::Vector3d end;
        DECOUPLE_RETURN_IF_ERROR(parse_vector(end, "End Site OFFSET"));
        DECOUPLE_RETURN_IF_ERROR(expect("}", " to close End Site"));
        skeleton_.joints[index].end_site = end;
      } else if (t.text.empty()) {
        return error(t.line,
                     "unexpected end of file: missing '}' for joint " + quoted(name) + " opened at line " + std::to_string(keyword_line));
      } else {
        return error(t.line, "expected JOINT, End Site or '}' in joint " + quoted(name) + ", found " + describe(t));
      }
    }
  }

  // One value line per frame; blank lines are skipped. Line counts are checked before the clip is
  // allocated, so a wrong Frames: count is reported as such and never over-allocates.
  Result<Clip> parse_motion(int frames, double frame_time) {
    const std::size_t data_start = pos_;
    const int data_line = line_;
    {
      int found = 0, line = data_line;
      std::size_t p = data_start;
      while (p < text_.size()) {
        std::size_t e = text_.find('\n', p);
        if (e == std::string_view::npos) e = text_.size();
        bool blank = true;
        for (std::size_t i = p; i < e && blank; ++i) blank = is_blank(text_[i]);
        if (!blank) {
          if (found == frames) return error(line, "more motion lines than the " + std::to_string(frames) + " that 'Frames:' declares");
          ++found;
        }
        p = e + 1;
        ++line;
      }
      if (found < frames)
        return error(line - 1, "file ends after " + std::to_string(found) + " of the " + std::to_string(frames) +
                                   " frames that 'Frames:' declares (truncated file?)");
    }

    Clip clip = Clip::make(skeleton_, frames, frame_time);
    const int channel_count = skeleton_.channel_count();
    std::vector<double> values(static_cast<std::size_t>(channel_count));
    FrameDecoder decoder(clip.skeleton);
    std::size_t p = data_start;
    int line = data_line;
    for (int f = 0; f < frames;) {
      std::size_t e = text_.find('\n', p);
      if (e == std::string_view::npos) e = text_.size();
      int k = 0;
      std::string why;
      if (!parse_motion_values(text_.substr(p, e - p), channel_count, values.data(), k, why)) return error(line, why);
      if (k > 0) {
        decoder.decode(values.data(), clip.skeleton.size(), &clip.rotations[static_cast<std::size_t>(f) * clip.num_joints()],
                       clip.translations.data() + static_cast<std::size_t>(f) * clip.num_translated);
        ++f;
      }
      p = e + 1;
      ++line;
    }
    return clip;
  }

  std::string_view text_;
  std::string_view name_;
  std::size_t pos_ = 0;
  int line_ = 1;
  int count_line_ = 0;  // line of the Frames: count
  Skeleton skeleton_;
  std::unordered_map<std::string, int> first_line_;
};

// Appends `v` with at most `decimals` decimals, trailing zeros dropped ("-0" written as "0").
// Shortest text that reads back as exactly `v` (offsets, frame time).
void append_exact(std::string& out, double v) {
  char buf[64];
  auto [ptr, ec] = std::to_chars(buf, buf + sizeof buf, v == 0.0 ? 0.0 : v);
  out.append(buf, ptr - buf);
}

void append_vector(std::string& out, const Eigen::Vector3d& v) {
  for (int i = 0; i < 3; ++i) {
    out += ' ';
    append_exact(out, v[i]);
  }
}

void append_joint(std::string& out, const Skeleton& s, int j, int depth, std::vector<int>& order) {
  order.push_back(j);
  const Joint& joint = s.joints[j];
  const std::string indent(depth, '\t');
  out += indent + (joint.parent < 0 ? "ROOT " : "JOINT ") + joint.name + "\n" + indent + "{\n";
  out += indent + "\tOFFSET";
  append_vector(out, joint.offset);
  out += "\n" + indent + "\tCHANNELS " + std::to_string(joint.channels.size());
  for (Channel c : joint.channels) (out += ' ').append(channel_name(c));
  out += '\n';
  for (int c : s.children(j)) append_joint(out, s, c, depth + 1, order);
  if (joint.end_site) {
    out += indent + "\tEnd Site\n" + indent + "\t{\n" + indent + "\t\tOFFSET";
    append_vector(out, *joint.end_site);
    out += "\n" + indent + "\t}\n";
  }
  out += indent + "}\n";
}

}  // namespace

Result<Clip> parse_bvh(std::string_view text, std::string_view source_name) { return Parser(text, source_name).parse(); }

Result<BvhHeader> parse_bvh_header(std::string_view text, std::string_view source_name) { return Parser(text, source_name).parse_header(); }

Result<Clip> read_bvh(const std::string& path) {
  Result<std::string> text = read_file(path);
  if (!text) return Error{text.message()};
  return parse_bvh(text.value(), path);
}

// One frame's MOTION line, worked out once per skeleton: the joints with channels in depth-first
// order (the order of values on a line), each with its channels, and every Euler joint's order.
// A line computes all its Euler angles at once (euler_from_quats), continuous with the line
// before, then writes its decimals into a buffer of the longest possible line, so that a line
// allocates nothing and reaches `out` in one append.
class BvhLineWriter {
 public:
  BvhLineWriter(const Skeleton& s, const std::vector<int>& order) : slots_(s.translation_slots()) {
    std::size_t values = 0;
    for (int j : order) {
      const Joint& joint = s.joints[j];
      if (joint.channels.empty()) continue;
      LineJoint l;
      l.joint = j;
      l.offset = joint.offset;
      l.channels = joint.channels;
      if (joint.rotation_channel_count() == 3) {
        l.euler = static_cast<int>(orders_.size());
        orders_.push_back(joint.rotation_order());
      }
      values += joint.channels.size();
      plan_.push_back(std::move(l));
    }
    gathered_.resize(orders_.size());
    angles_.assign(orders_.size(), Eigen::Vector3d::Zero());
    previous_ = angles_;
    text_.resize(values * (kFixedTextCapacity + 1) + 1);
  }

  // Appends the line of local `rotations` [joints] and `translations` [slots] to `out`.
  void append(std::string& out, const Quat* rotations, const Eigen::Vector3d* translations) {
    for (const LineJoint& l : plan_)
      if (l.euler >= 0) gathered_[l.euler] = rotations[l.joint];
    euler_from_quats(gathered_.data(), orders_.data(), static_cast<int>(orders_.size()), first_ ? nullptr : previous_.data(),
                     angles_.data());
    previous_.swap(angles_);  // this line's angles are the next one's reference
    first_ = false;
    char* at = text_.data();
    for (const LineJoint& l : plan_) {
      const Eigen::Vector3d& t = slots_[l.joint] < 0 ? l.offset : translations[slots_[l.joint]];
      const Eigen::Vector3d* euler = l.euler >= 0 ? &previous_[l.euler] : nullptr;
      int r = 0;
      for (Channel c : l.channels) {
        const int axis = static_cast<int>(c) % 3;
        at = write_fixed(at, c >= Channel::Xrotation ? (*euler)[r++] * kDegreesPerRadian : t[axis], 6, true);
        *at++ = ' ';
      }
    }
    if (at != text_.data()) --at;  // no blank after the last value
    *at++ = '\n';
    out.append(text_.data(), at);
  }

 private:
  struct LineJoint {
    int joint = 0;
    int euler = -1;  // its place in orders_ and the angle arrays; -1 without three rotation channels
    Eigen::Vector3d offset;
    std::vector<Channel> channels;
  };
  std::vector<int> slots_;
  std::vector<LineJoint> plan_;
  std::vector<EulerOrder> orders_;
  std::vector<Quat> gathered_;
  std::vector<Eigen::Vector3d> angles_, previous_;  // radians, per Euler joint
  std::vector<char> text_;
  bool first_ = true;
};

std::string format_bvh(const Clip& clip) {
  const Skeleton& s = clip.skeleton;
  std::string out = "HIERARCHY\n";
  std::vector<int> order;  // depth-first joint order = the order of values on a motion line
  append_joint(out, s, 0, 0, order);
  out += "MOTION\nFrames: " + std::to_string(clip.num_frames) + "\nFrame Time: ";
  append_exact(out, clip.frame_time);
  out += '\n';
  // Motion values average about 10 characters with their blank; a little more saves a regrowth.
  out.reserve(out.size() + static_cast<std::size_t>(clip.num_frames) * s.channel_count() * 11);
  BvhLineWriter writer(s, order);
  for (int f = 0; f < clip.num_frames; ++f)
    writer.append(out, &clip.rotations[static_cast<std::size_t>(f) * s.size()],
                  clip.translations.data() + static_cast<std::size_t>(f) * clip.num_translated);
  return out;
}

BvhLineReader::BvhLineReader(const Skeleton& skeleton)
    : decoder_(std::make_unique<FrameDecoder>(skeleton)),
      values_(skeleton.channel_count()),
      values_read_(skeleton.channel_count()),
      joints_read_(skeleton.size()) {}

BvhLineReader::~BvhLineReader() = default;
BvhLineReader::BvhLineReader(BvhLineReader&&) noexcept = default;
BvhLineReader& BvhLineReader::operator=(BvhLineReader&&) noexcept = default;

void BvhLineReader::only_joints(const std::vector<int>& joints) {
  values_read_ = static_cast<int>(values_.size());
  const Skeleton& skeleton = decoder_->skeleton();
  joints_read_ = skeleton.size();
  if (joints.empty()) return;
  const int last = *std::max_element(joints.begin(), joints.end());
  values_read_ = 0;
  for (int j = 0; j <= last; ++j) values_read_ += static_cast<int>(skeleton.joints[j].channels.size());
  joints_read_ = last + 1;
}

Status BvhLineReader::parse(std::string_view line, Quat* rotations, Eigen::Vector3d* translations, const std::string& source,
                            int line_number) {
  int found = 0;
  std::string why;
  const int all = static_cast<int>(values_.size());
  bool read = parse_motion_values(line, values_read_, values_.data(), found, why, values_read_ < all);
  // A fault in a prefix is told as a whole line's (its count is the whole line's).
  if (!read && values_read_ < all) read = parse_motion_values(line, all, values_.data(), found, why);
  if (!read || found == 0) return error_at(source + ":" + std::to_string(line_number), (why.empty() ? "empty motion line" : why));
  decoder_->decode(values_.data(), joints_read_, rotations, translations);
  return Status::success();
}

namespace {
constexpr std::size_t kReadChunk = 1 << 20, kMaxHeader = 64u << 20, kMaxMotionLine = 16u << 20;

Error read_error(const std::string& path) {
  return error_at(path, std::string("cannot read (") + std::strerror(errno ? errno : EIO) + ")");
}
}  // namespace

BvhFileReader::BvhFileReader(std::string path, BvhHeader header)
    : path_(std::move(path)), header_(std::move(header)), line_reader_(header_.skeleton) {}

Result<BvhFileReader> BvhFileReader::open(const std::string& path) {
  std::shared_ptr<std::FILE> file(std::fopen(path.c_str(), "rb"), [](std::FILE* f) {
    if (f) std::fclose(f);
  });
  if (!file) return error_at(path, std::string("cannot open (") + std::strerror(errno) + ")");
  // The header, read until it parses with its frame time line complete (a number cut at the end of
  // a chunk would parse as another number) or the file or the cap ends.
  std::string text;
  bool eof = false;
  Result<BvhHeader> header = Error{""};
  while (true) {
    const std::size_t had = text.size();
    text.resize(had + kReadChunk);
    const std::size_t got = std::fread(&text[had], 1, kReadChunk, file.get());
    text.resize(had + got);
    if (std::ferror(file.get())) return read_error(path);
    eof = got < kReadChunk;
    header = parse_bvh_header(text, path);
    if (header && (eof || text[header.value().motion_offset - 1] == '\n')) break;
    if (eof) return header.status().error();  // a header that parsed with the file ended broke out above
    if (text.size() >= kMaxHeader) return error_at(path, "the header (HIERARCHY to Frame Time) is longer than 64 MiB");
  }
  if (header.value().frames < 1) return parse_bvh(text, path).status().error();  // read_bvh's message, with the line
  BvhFileReader r(path, std::move(header).value());
  r.file_ = std::move(file);
  r.buffer_.assign(text.begin() + static_cast<std::ptrdiff_t>(r.header_.motion_offset), text.end());
  r.begin_ = 0;
  r.end_ = r.buffer_.size();
  r.eof_ = eof;
  r.line_ = r.header_.motion_line - 1;
  return r;
}

Status BvhFileReader::rewind() {
  if (std::fseek(file_.get(), static_cast<long>(header_.motion_offset), SEEK_SET) != 0) return read_error(path_);
  begin_ = end_ = 0;
  eof_ = false;
  line_ = header_.motion_line - 1;
  frames_read_ = 0;
  return Status::success();
}

Status BvhFileReader::next_line(std::string_view& line, bool& got) {
  got = false;
  while (true) {
    const char* start = buffer_.data() + begin_;
    const void* newline = std::memchr(start, '\n', end_ - begin_);
    if (newline || (eof_ && begin_ < end_)) {
      const char* stop = newline ? static_cast<const char*>(newline) : buffer_.data() + end_;
      line = std::string_view(start, static_cast<std::size_t>(stop - start));
      begin_ = newline ? static_cast<std::size_t>(stop - buffer_.data()) + 1 : end_;
      ++line_;
      got = true;
      return Status::success();
    }
    if (eof_) return Status::success();
    // Keep the partial line, then read the next chunk behind it.
    std::memmove(buffer_.data(), start, end_ - begin_);
    end_ -= begin_;
    begin_ = 0;
    if (end_ >= kMaxMotionLine) return error_at(path_ + ":" + std::to_string(line_ + 1), "motion line longer than 16 MiB");
    if (buffer_.size() < end_ + kReadChunk) buffer_.resize(end_ + kReadChunk);
    const std::size_t n = std::fread(buffer_.data() + end_, 1, kReadChunk, file_.get());
    if (std::ferror(file_.get())) return read_error(path_);
    end_ += n;
    eof_ = n < kReadChunk;
  }
}

Status BvhFileReader::next(Quat* rotations, Eigen::Vector3d* translations, bool& got) {
  got = false;
  std::string_view line;
  for (bool more = true;;) {
    DECOUPLE_RETURN_IF_ERROR(next_line(line, more));
    if (!more) break;
    if (std::all_of(line.begin(), line.end(), is_blank)) continue;
    if (frames_read_ == header_.frames)
      return error_at(path_ + ":" + std::to_string(line_),
                      "more motion lines than the " + std::to_string(header_.frames) + " that 'Frames:' declares");
    DECOUPLE_RETURN_IF_ERROR(line_reader_.parse(line, rotations, translations, path_, line_));
    ++frames_read_;
    got = true;
    return Status::success();
  }
  if (frames_read_ < header_.frames)
    return error_at(path_ + ":" + std::to_string(line_), "file ends after " + std::to_string(frames_read_) + " of the " +
                                                             std::to_string(header_.frames) +
                                                             " frames that 'Frames:' declares (truncated file?)");
  return Status::success();
}

BvhFrameWriter::BvhFrameWriter(const Skeleton& skeleton) : skeleton_(skeleton) {
  std::string ignored;
  std::vector<int> order;  // depth-first: the order of values on a motion line
  append_joint(ignored, skeleton_, 0, 0, order);
  writer_ = std::make_unique<BvhLineWriter>(skeleton_, order);
}

BvhFrameWriter::~BvhFrameWriter() = default;
BvhFrameWriter::BvhFrameWriter(BvhFrameWriter&&) noexcept = default;
BvhFrameWriter& BvhFrameWriter::operator=(BvhFrameWriter&&) noexcept = default;

std::string BvhFrameWriter::header(int frames, double frame_time) const {
  std::string out = "HIERARCHY\n";
  std::vector<int> order;
  append_joint(out, skeleton_, 0, 0, order);
  out += "MOTION\nFrames: " + std::to_string(frames) + "\nFrame Time: ";
  append_exact(out, frame_time);
  return out + "\n";
}

std::string BvhFrameWriter::line(const Quat* rotations, const Eigen::Vector3d* translations) {
  std::string out;
  append_line(out, rotations, translations);
  return out;
}

void BvhFrameWriter::append_line(std::string& out, const Quat* rotations, const Eigen::Vector3d* translations) {
  writer_->append(out, rotations, translations);
}

namespace {

// Extensions of formats a reader would take the file for: writing BVH text under them gives a
// file that no tool reads (a .glb that is text), so they are refused.
Status check_bvh_name(const std::string& path) {
  const std::string ext = lowercase_extension(path);
  static const char* const kOther[] = {".glb",  ".gltf", ".fbx",  ".amc",   ".asf", ".c3d", ".dae", ".obj", ".usd",
                                       ".usda", ".usdc", ".usdz", ".blend", ".trc", ".htr", ".npz", ".npy", ".json",
                                       ".csv",  ".yaml", ".yml",  ".png",   ".mp4", ".gif", ".dcm"};
  for (const char* other : kOther)
    if (ext == other)
      return error_at(path, "clips are written as BVH (.bvh) or glTF (.glb, .gltf), and " + quoted(ext) + " names another format");
  return Status::success();
}

}  // namespace

Status write_bvh(const Clip& clip, const std::string& path) {
  DECOUPLE_RETURN_IF_ERROR(check_bvh_name(path));
  return write_file_atomically(path, format_bvh(clip));
}

}  // namespace decouple
