// The `decouple` Python module: a thin layer over the runtime's pipeline (runtime/clip_split.h,
// runtime/edits.h, runtime/live_session.h, files/user_files.h), so a script gets what the command
// line gets, bit for bit. Clips cross as numpy arrays: rotations [frames, joints, 4] unit
// quaternions (w, x, y, z: core/quaternion.h), translations [frames, translated joints, 3] in the
// clip's units. Errors raise ValueError (bad input) or OSError (a file that cannot be read or
// written) with the command line's one-line message; long work releases the GIL.

#include "core/file_io.h"
#include "core/text.h"
#include "decoupling/body_parts.h"
#include "files/user_files.h"
#include "motion/asf_amc.h"
#include "motion/bvh.h"
#include "motion/resample.h"
#include "runtime/actor.h"
#include "runtime/adapt.h"
#include "runtime/clip_split.h"
#include "runtime/edits.h"
#include "runtime/live_session.h"

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <deque>
#include <limits>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

namespace py = pybind11;

namespace decouple::python {
namespace {

// A failed Result as a Python exception: OSError for files that cannot be opened or written,
// ValueError for everything else.
struct FileError : std::runtime_error {
  using std::runtime_error::runtime_error;
};
[[noreturn]] void raise(const std::string& message) {
  for (const char* io : {"cannot open", "cannot write", "cannot read", "cannot create", "cannot rename", "cannot move"})
    if (message.find(io) != std::string::npos) throw FileError(message);
  throw std::invalid_argument(message);  // pybind11 raises ValueError
}
template <class T>
T take(Result<T> r) {
  if (!r) raise(r.message());
  return std::move(r).value();
}
void check(const Status& s) {
  if (!s.ok()) raise(s.message());
}

using Array = py::array_t<double, py::array::c_style | py::array::forcecast>;

// Rotations and translations of a clip as numpy arrays (copies: a Clip owns its memory).
py::array_t<double> rotations_of(const Clip& c) {
  py::array_t<double> out({static_cast<py::ssize_t>(c.num_frames), static_cast<py::ssize_t>(c.num_joints()), py::ssize_t{4}});
  double* p = out.mutable_data();
  for (const Quat& q : c.rotations) {
    *p++ = q.w();
    *p++ = q.x();
    *p++ = q.y();
    *p++ = q.z();
  }
  return out;
}
py::array_t<double> translations_of(const Clip& c) {
  py::array_t<double> out({static_cast<py::ssize_t>(c.num_frames), static_cast<py::ssize_t>(c.num_translated), py::ssize_t{3}});
  double* p = out.mutable_data();
  for (const Eigen::Vector3d& t : c.translations)
    for (int k = 0; k < 3; ++k) *p++ = t[k];
  return out;
}
// `values` [n, 4] (w, x, y, z) into `out` (n quaternions), each normalised; ValueError on a
// quaternion far from unit length or not finite.
void read_quaternions(const double* values, std::size_t n, Quat* out, const char* what) {
  for (std::size_t i = 0; i < n; ++i) {
    const Quat q(values[4 * i], values[4 * i + 1], values[4 * i + 2], values[4 * i + 3]);
    const double norm = q.norm();
    if (!std::isfinite(norm) || std::abs(norm - 1.0) > 1e-3)
      raise(std::string(what) + ": quaternion " + std::to_string(i) + " is not a unit quaternion (w, x, y, z)");
    out[i] = std::abs(norm - 1.0) < 1e-12 ? q : q.normalized();  // a unit quaternion keeps every bit
  }
}

// A clip made from arrays: joints (names, parents, offsets [J, 3]), rotations [F, J, 4],
// root_positions [F, 3] (the root's position channels; every other joint rotates only), fps, and
// optionally end_sites [J, 3]: the "End Site" offset of each joint that ends a chain, a row of NaN
// for the others (the head's end site is where the features read the top of the head), and
// joint_positions [F, J, 3]: every joint's local position frame by frame, replacing its offset (rigs
// such as Bandai's give every joint position channels; row 0, the root, is root_positions').
Clip clip_from_arrays(const std::vector<std::string>& names, const std::vector<int>& parents, const Array& offsets, const Array& rotations,
                      const Array& root_positions, double fps, const std::optional<Array>& end_sites,
                      const std::optional<Array>& joint_positions) {
  const std::size_t joints = names.size();
  if (joints == 0 || parents.size() != joints) raise("from_arrays: give one name and one parent per joint");
  if (offsets.ndim() != 2 || offsets.shape(0) != static_cast<py::ssize_t>(joints) || offsets.shape(1) != 3)
    raise("from_arrays: offsets must be [joints, 3]");
  if (rotations.ndim() != 3 || rotations.shape(1) != static_cast<py::ssize_t>(joints) || rotations.shape(2) != 4)
    raise("from_arrays: rotations must be [frames, joints, 4] (w, x, y, z)");
  const py::ssize_t frames = rotations.shape(0);
  if (root_positions.ndim() != 2 || root_positions.shape(0) != frames || root_positions.shape(1) != 3)
    raise("from_arrays: root_positions must be [frames, 3]");
  if (!(fps >= 1.0 && fps <= 1000.0)) raise("from_arrays: fps must be from 1 to 1000");
  if (end_sites && (end_sites->ndim() != 2 || end_sites->shape(0) != static_cast<py::ssize_t>(joints) || end_sites->shape(1) != 3))
    raise("from_arrays: end_sites must be [joints, 3] (a row of NaN for a joint without one)");
  if (joint_positions && (joint_positions->ndim() != 3 || joint_positions->shape(0) != rotations.shape(0) ||
                          joint_positions->shape(1) != static_cast<py::ssize_t>(joints) || joint_positions->shape(2) != 3))
    raise("from_arrays: joint_positions must be [frames, joints, 3]");
  Skeleton s;
  for (std::size_t j = 0; j < joints; ++j) {
    Joint joint;
    joint.name = names[j];
    joint.parent = parents[j];
    joint.offset = Eigen::Vector3d(offsets.at(j, 0), offsets.at(j, 1), offsets.at(j, 2));
    joint.channels = {Channel::Zrotation, Channel::Yrotation, Channel::Xrotation};
    if (j == 0 || joint_positions)
      joint.channels.insert(joint.channels.begin(), {Channel::Xposition, Channel::Yposition, Channel::Zposition});
    if (end_sites) {
      const Eigen::Vector3d e(end_sites->at(j, 0), end_sites->at(j, 1), end_sites->at(j, 2));
      if (e.allFinite())
        joint.end_site = e;
      else if (!e.array().isNaN().all())
        raise("from_arrays: end site of joint " + std::to_string(j) + " must be three numbers or three NaN");
    }
    s.joints.push_back(std::move(joint));
  }
  check(s.validate());
  Clip c = Clip::make(std::move(s), static_cast<int>(frames), 1.0 / fps);
  read_quaternions(rotations.data(), c.rotations.size(), c.rotations.data(), "from_arrays");
  for (py::ssize_t f = 0; f < frames; ++f) {
    const Eigen::Vector3d p(root_positions.at(f, 0), root_positions.at(f, 1), root_positions.at(f, 2));
    if (!p.allFinite()) raise("from_arrays: root position of frame " + std::to_string(f) + " is not finite");
    c.set_local_translation(static_cast<int>(f), 0, p);
    for (py::ssize_t j = 1; joint_positions && j < static_cast<py::ssize_t>(joints); ++j) {
      const Eigen::Vector3d t(joint_positions->at(f, j, 0), joint_positions->at(f, j, 1), joint_positions->at(f, j, 2));
      if (!t.allFinite())
        raise("from_arrays: position of joint " + std::to_string(j) + " in frame " + std::to_string(f) + " is not finite");
      c.set_local_translation(static_cast<int>(f), static_cast<int>(j), t);
    }
  }
  return c;
}

// A clip and the name its errors carry (its file, or "clip" when made from arrays).
struct PyClip {
  Clip clip;
  std::string source = "clip";
};

// A loaded model with what the command line's options give per call.
struct Model {
  Decoupler decoupler;
  std::string path;
};

Model load_model(const std::string& path, const std::string& precision) {
  const Precision p = take(parse_precision(precision, "precision"));
  NetworkOptions options;
  options.precision = p;
  py::gil_scoped_release unlocked;
  return Model{take(Decoupler::load(path, options)), path};
}

// The whole-clip split of `clip` as `decouple split` makes it (mapped as `request` says, the
// performer's `actor` file).
// `finger_posture` is `--finger-posture`: "take" or "model" (SplitSettings::finger_posture_from_take).
bool finger_posture_from_take(const std::string& finger_posture) {
  if (finger_posture != "model" && finger_posture != "take")
    raise(error_at("finger_posture", "must be 'model' or 'take', got '" + finger_posture + "'").message);
  return finger_posture == "take";
}

ClipSplit split_of(const Model& m, const Clip& clip, const std::string& actor, bool foot_fix, const MapRequest& request,
                   const ActivityFilter& filter, const std::string& source, const std::string& finger_posture) {
  SplitSettings settings{filter, foot_fix, {}};
  settings.finger_posture_from_take = finger_posture_from_take(finger_posture);
  // A clip unlike every calibration take is a Python UserWarning; the split runs without the
  // interpreter's lock, which the warning needs.
  auto warn = [](const std::string& line) {
    py::gil_scoped_acquire held;
    if (PyErr_WarnEx(PyExc_UserWarning, line.c_str(), 1) < 0) throw py::error_already_set();
  };
  return take(split_with_actor(m.decoupler, clip, request, actor, settings, source, warn));
}

// A live session for Python: frames pushed one at a time, each frame's layers returned as soon as
// the session lets them out (at once without latency).
class Live {
 public:
  Live(const Model& m, const Clip& rig, double latency, std::optional<double> floor, const std::string& actor, bool foot_fix,
       const std::string& joint_map, const ActivityFilter& filter, const std::string& finger_posture)
      : joints_(rig.num_joints()), translated_(rig.num_translated), model_joints_(m.decoupler.model().skeleton.size()) {
    const MapRequest request = take(read_joint_map(joint_map));
    std::optional<RigMapping> mapping;
    // On another rig the mapping needs motion to read twists from: the rig clip's frames (a saved
    // mapping in `joint_map` needs none).
    if (live_needs_mapping(m.decoupler, rig.skeleton, request)) mapping = take(live_mapping(m.decoupler, rig, request, "rig"));
    LiveSessionOptions options;
    options.filter = filter;
    options.foot_fix = foot_fix;
    options.floor = floor ? floor : request.floor;
    options.latency_frames = static_cast<int>(std::lround(latency / rig.frame_time));
    options.layers = {true, true, false};
    options.actor = take(load_actor(actor, m.decoupler, rig.skeleton, "rig"));
    options.finger_posture_from_take = finger_posture_from_take(finger_posture);
    actor_ = options.actor;
    adaptation_speeds_ = m.decoupler.adaptation_speeds();
    motion_.emplace(m.decoupler.model().features);
    session_.emplace(take(LiveSession::create(
        m.decoupler, rig.skeleton, rig.frame_time, std::move(mapping), options, [this](const LiveFrame& f) { collect(f); }, "rig")));
    rotations_.resize(joints_);
    translations_.resize(std::max(1, translated_));
  }

  py::object push(const Array& rotations, const Array& translations) {
    if (rotations.ndim() != 2 || rotations.shape(0) != joints_ || rotations.shape(1) != 4)
      raise("push: rotations must be [" + std::to_string(joints_) + ", 4] (w, x, y, z)");
    if (translations.size() != 3 * static_cast<py::ssize_t>(translated_))
      raise("push: translations must be [" + std::to_string(translated_) + ", 3] (the joints with position channels)");
    read_quaternions(rotations.data(), joints_, rotations_.data(), "push");
    for (int t = 0; t < translated_; ++t) {
      translations_[t] = Eigen::Vector3d(translations.data()[3 * t], translations.data()[3 * t + 1], translations.data()[3 * t + 2]);
      if (!translations_[t].allFinite()) raise("push: translations are not finite");
    }
    // A push is a few microseconds: it keeps the GIL (releasing it would cost a tenth of that), so
    // the frames coming out become Python objects at once.
    session_->push(rotations_.data(), translations_.data());
    return pop();
  }
  /// The frames held back; a UserWarning, as `decouple stream` warns, when the session moved
  /// unlike every take of its calibration.
  py::list finish() {
    session_->finish();
    py::list out;
    for (py::object f = pop(); !f.is_none(); f = pop()) out.append(f);
    for (const std::string& line : motion_warnings(actor_, adaptation_speeds_, motion_->speed(), "the live session"))
      if (PyErr_WarnEx(PyExc_UserWarning, line.c_str(), 1) < 0) throw py::error_already_set();
    return out;
  }
  long frames_in() const { return session_->frames_in(); }
  double floor() const { return session_->floor_height(); }

 private:
  // A quaternion array [n, 4] (w, x, y, z) from `q`.
  static py::array_t<double> quaternions(const Quat* q, int n) {
    py::array_t<double> a({static_cast<py::ssize_t>(n), py::ssize_t{4}});
    double* p = a.mutable_data();
    for (int j = 0; j < n; ++j, p += 4) {
      p[0] = q[j].w();
      p[1] = q[j].x();
      p[2] = q[j].y();
      p[3] = q[j].z();
    }
    return a;
  }
  void collect(const LiveFrame& f) {
    py::dict d;
    d["index"] = f.index;
    d["mechanics"] = quaternions(f.mechanics, joints_);
    d["expression"] = quaternions(f.expression, joints_);
    d["activity"] = py::array_t<float>(static_cast<py::ssize_t>(model_joints_), f.activity);
    ready_.push_back(std::move(d));
    motion_->add(f.features);
  }
  py::object pop() {
    if (ready_.empty()) return py::none();
    py::object d = std::move(ready_.front());
    ready_.pop_front();
    return d;
  }

  int joints_, translated_, model_joints_;
  std::optional<LiveSession> session_;
  ActorConstants actor_;
  std::optional<MotionMean> motion_;       // of the frames out so far, for finish()'s warning
  std::vector<double> adaptation_speeds_;  // a person's model's takes (Decoupler::adaptation_speeds), for that warning
  std::vector<Quat> rotations_;
  std::vector<Eigen::Vector3d> translations_;
  std::deque<py::object> ready_;
};

// A split's layers on the input's rig, as `decouple split` writes them: the clips (made without
// the GIL: no Python object in them) and the arrays (made with it).
struct LayerClips {
  PyClip mechanics, expression, network, additive, mapped;
};
// Per body part (body_part_names() order), the rig joints that play the model's joints of the part.
using BodyParts = std::vector<std::vector<std::string>>;
BodyParts rig_body_parts(const ModelClip& mapped, const std::vector<int>& global_joints, const Skeleton& rig) {
  BodyParts parts;
  for (const std::vector<int>& joints : body_part_joints(mapped.clip.skeleton, global_joints)) {
    parts.emplace_back();
    for (const int j : joints)
      if (const int r = mapped.rig_joint(j); r >= 0) parts.back().push_back(rig.joints[r].name);
  }
  return parts;
}
py::dict parts_dict(const BodyParts& parts) {
  py::dict out;
  for (std::size_t p = 0; p < parts.size(); ++p) out[py::str(body_part_names()[p])] = parts[p];
  return out;
}

struct Layers : LayerClips {
  py::array_t<float> activity;  // [frames, model joints]
  std::vector<std::string> activity_joints;
  double floor = 0.0;
  py::dict body_parts;  // Model.body_parts of the clip, from the split's own mapping
};

LayerClips layer_clips(const ClipSplit& s, const std::string& source) {
  LayerClips l;
  l.mechanics = {s.mechanics_on_rig(), source};
  l.expression = {s.expression_on_rig(), source};
  l.network = {s.network_on_rig(), source};
  l.additive = {additive_layer(l.mechanics.clip, s.input), source};
  l.mapped = {s.mapped.clip, source};
  return l;
}

// `clips` of split `s` with its arrays (needs the GIL).
Layers layers_of(LayerClips clips, const ClipSplit& s) {
  Layers l;
  static_cast<LayerClips&>(l) = std::move(clips);
  const int frames = s.layers.mechanics.num_frames, joints = s.layers.mechanics.num_joints();
  l.activity = py::array_t<float>({static_cast<py::ssize_t>(frames), static_cast<py::ssize_t>(joints)}, s.layers.activity.data());
  for (const Joint& j : s.layers.mechanics.skeleton.joints) l.activity_joints.push_back(j.name);
  l.floor = s.floor_height();
  l.body_parts = parts_dict(rig_body_parts(s.mapped, s.layers.global_joints, s.input.skeleton));
  return l;
}

PyClip read_clip_file(const std::string& path, const std::optional<std::string>& asf, const std::optional<double>& fps) {
  ClipReadOptions options;
  if (asf || fps) {
    if (!is_amc_path(path)) raise(error_at(path, "asf and fps are for .amc clips; a BVH file carries its own skeleton and rate").message);
    if (asf) options.asf = *asf;
    if (fps) {
      if (!(*fps >= 1.0 && *fps <= 1000.0)) raise(error_at(path, "fps must be from 1 to 1000").message);
      options.amc_frame_rate = *fps;
    }
  }
  py::gil_scoped_release unlocked;
  return PyClip{take(read_clip(path, options)), path};
}

void bind_clip(py::module_& m) {
  py::class_<PyClip>(m, "Clip", "A motion clip: a skeleton and its frames (local rotations, the root's position channels).")
      .def_property_readonly(
          "joint_names",
          [](const PyClip& c) -> std::vector<std::string> {
            std::vector<std::string> n;
            for (const Joint& j : c.clip.skeleton.joints) n.push_back(j.name);
            return n;
          },
          "Joint names in skeleton order (parents before children).")
      .def_property_readonly(
          "parents",
          [](const PyClip& c) -> std::vector<int> {
            std::vector<int> p;
            for (const Joint& j : c.clip.skeleton.joints) p.push_back(j.parent);
            return p;
          },
          "Parent index of each joint (-1 for the root).")
      .def_property_readonly(
          "offsets",
          [](const PyClip& c) {
            py::array_t<double> out({static_cast<py::ssize_t>(c.clip.num_joints()), py::ssize_t{3}});
            for (int j = 0; j < c.clip.num_joints(); ++j)
              for (int k = 0; k < 3; ++k) out.mutable_at(j, k) = c.clip.skeleton.joints[j].offset[k];
            return out;
          },
          "[joints, 3] rest offsets from each joint's parent, in the clip's units.")
      .def_property_readonly(
          "end_sites",
          [](const PyClip& c) {
            py::array_t<double> out({static_cast<py::ssize_t>(c.clip.num_joints()), py::ssize_t{3}});
            for (int j = 0; j < c.clip.num_joints(); ++j)
              for (int k = 0; k < 3; ++k) {
                const std::optional<Eigen::Vector3d>& e = c.clip.skeleton.joints[j].end_site;
                out.mutable_at(j, k) = e ? (*e)[k] : std::numeric_limits<double>::quiet_NaN();
              }
            return out;
          },
          "[joints, 3] the End Site offset of each joint that ends a chain, NaN rows for the others.")
      .def_property_readonly(
          "fps", [](const PyClip& c) { return c.clip.frame_rate(); }, "Frames per second.")
      .def_property_readonly(
          "frame_time", [](const PyClip& c) { return c.clip.frame_time; }, "Seconds between frames.")
      .def_property_readonly(
          "frames", [](const PyClip& c) { return c.clip.num_frames; }, "Number of frames.")
      .def_property_readonly(
          "rotations", [](const PyClip& c) { return rotations_of(c.clip); },
          "[frames, joints, 4] local rotations, unit quaternions (w, x, y, z).")
      .def_property_readonly(
          "translations", [](const PyClip& c) { return translations_of(c.clip); },
          "[frames, translated joints, 3] the position channels (the root's, on most rigs), clip units.")
      .def_property_readonly(
          "joint_positions",
          [](const PyClip& c) {
            py::array_t<double> out(
                {static_cast<py::ssize_t>(c.clip.num_frames), static_cast<py::ssize_t>(c.clip.num_joints()), py::ssize_t{3}});
            for (int f = 0; f < c.clip.num_frames; ++f)
              for (int j = 0; j < c.clip.num_joints(); ++j)
                for (int k = 0; k < 3; ++k) out.mutable_at(f, j, k) = c.clip.local_translation(f, j)[k];
            return out;
          },
          "[frames, joints, 3] every joint's local position in each frame (its position channels, or its offset), clip units.")
      .def_property_readonly(
          "root_positions",
          [](const PyClip& c) {
            py::array_t<double> out({static_cast<py::ssize_t>(c.clip.num_frames), py::ssize_t{3}});
            for (int f = 0; f < c.clip.num_frames; ++f)
              for (int k = 0; k < 3; ++k) out.mutable_at(f, k) = c.clip.root_position(f)[k];
            return out;
          },
          "[frames, 3] the root joint's position in each frame, clip units.")
      .def_static(
          "from_arrays",
          [](const std::vector<std::string>& names, const std::vector<int>& parents, const Array& offsets, const Array& rotations,
             const Array& root_positions, double fps, const std::optional<Array>& end_sites, const std::optional<Array>& joint_positions,
             const std::string& name) {
            return PyClip{clip_from_arrays(names, parents, offsets, rotations, root_positions, fps, end_sites, joint_positions), name};
          },
          py::arg("joint_names"), py::arg("parents"), py::arg("offsets"), py::arg("rotations"), py::arg("root_positions"), py::arg("fps"),
          py::arg("end_sites") = py::none(), py::arg("joint_positions") = py::none(), py::arg("name") = "clip",
          "A clip from arrays: joint names, parents (-1 for the root, parents first), offsets [joints, 3], rotations "
          "[frames, joints, 4] (w, x, y, z), root positions [frames, 3], frames per second, and end_sites [joints, 3] (NaN rows "
          "for joints that do not end a chain; None: no end sites), and joint_positions [frames, joints, 3] (every joint's local "
          "position frame by frame, as rigs with position channels on every joint give them; None: the offsets); name is what "
          "errors about the clip call it. The root has position channels.")
      .def("__repr__", [](const PyClip& c) {
        return "<decouple.Clip " + c.source + ": " + std::to_string(c.clip.num_frames) + " frames, " + std::to_string(c.clip.num_joints()) +
               " joints, " + std::to_string(c.clip.frame_rate()) + " fps>";
      });
  m.def("read_clip", &read_clip_file, py::arg("path"), py::arg("asf") = py::none(), py::arg("fps") = py::none(),
        "Reads a clip: BVH, or CMU's AMC with its ASF (`asf`, default SS.asf beside SS_TT.amc; `fps`, default 120).");
  m.def(
      "write_bvh",
      [](const PyClip& c, const std::string& path) {
        py::gil_scoped_release unlocked;
        check(write_bvh(c.clip, path));
      },
      py::arg("clip"), py::arg("path"), "Writes a clip as BVH, atomically (a temporary file renamed into place).");
}

}  // namespace
}  // namespace decouple::python

namespace decouple::python {
namespace {

ActivityFilter filter_of(double gain, double exponent) {
  if (!(gain > 0 && std::isfinite(gain)) || !(exponent > 0 && std::isfinite(exponent)))
    raise("activity_gain and activity_exponent must be positive numbers");
  return ActivityFilter{gain, exponent};
}

// A gain as `modulate --gain` takes it: a number, or text such as "arms=1.5,head=0.5".
std::string gain_text(const py::object& gain) {
  if (py::isinstance<py::str>(gain)) return gain.cast<std::string>();
  return shortest_text(gain.cast<double>());
}

PyClip modulate_clip(const Model& m, const PyClip& c, const py::object& gain, const std::string& joints, const std::string& actor,
                     bool foot_fix, const std::string& joint_map, const std::string& finger_posture) {
  const std::string gains = gain_text(gain);
  py::gil_scoped_release unlocked;
  const ClipSplit s = split_of(m, c.clip, actor, false, take(read_joint_map(joint_map)), ActivityFilter{}, c.source, finger_posture);
  const JointControl control = take(edit_control(s, joints, gains));
  return PyClip{take(modulate_split(s, control, foot_fix, c.source)), c.source};
}

// One expression clip of a mix with its own performer: its weight, and the model, calibration and
// joint map that split it (empty or None: the mix's own). Python's decouple.Source.
struct MixSource {
  PyClip clip;
  double weight = 1.0;
  std::string actor;
  py::object model = py::none();  // a decouple.Model, kept alive by this object
  std::string joint_map;
};

// The sources of a mix: a clip (weight 1), or a Source or a list of (clip, weight) pairs and
// Sources with weights summing to 1 within a thousandth, taken in proportion (as `mix
// --expression a.bvh:0.7 ...`; a lone Source's weight is checked too, as a lone weighted
// --expression is).
std::vector<MixSource> mix_sources(const py::object& expression) {
  std::vector<MixSource> out;
  auto one = [](const py::handle item) {
    if (py::isinstance<MixSource>(item)) return item.cast<MixSource>();
    if (py::isinstance<PyClip>(item)) return MixSource{item.cast<PyClip>(), 1.0, "", py::none(), ""};
    const auto [clip, weight] = item.cast<std::pair<PyClip, double>>();
    return MixSource{clip, weight, "", py::none(), ""};
  };
  if (py::isinstance<PyClip>(expression)) return {one(expression)};
  const py::list items = py::isinstance<MixSource>(expression) ? py::list(py::make_tuple(expression)) : py::list(expression);
  std::vector<double> weights;
  std::vector<std::string> names;
  for (const py::handle item : items) {
    out.push_back(one(item));
    weights.push_back(out.back().weight);
    names.push_back("expression " + out.back().clip.source);
  }
  const std::vector<double> normalized = take(mix_weights(weights, names, "expression"));
  for (std::size_t i = 0; i < out.size(); ++i) out[i].weight = normalized[i];
  return out;
}

PyClip mix_clips(const Model& m, const PyClip& mechanics, const py::object& expression, const std::string& joints, const std::string& gain,
                 const std::string& actor, const std::string& expression_actor, bool foot_fix, const std::string& length,
                 const std::string& joint_map, const std::string& finger_posture) {
  if (length != "trim" && length != "loop") raise(error_at("mix", "length must be 'trim' or 'loop'").message);
  const std::vector<MixSource> sources = mix_sources(expression);
  std::vector<const Model*> models;  // cast while the interpreter's lock is held
  for (const MixSource& s : sources) models.push_back(s.model.is_none() ? &m : s.model.cast<const Model*>());
  py::gil_scoped_release unlocked;
  std::vector<const Clip*> others;
  std::vector<std::string> names;
  for (const MixSource& s : sources) {
    others.push_back(&s.clip.clip);
    names.push_back(s.clip.source);
  }
  const std::vector<Clip> timed = take(match_timing_all(mechanics.clip, others, length == "loop", names));
  const MapRequest request = take(read_joint_map(joint_map));  // read once for the clips that share it
  const ClipSplit a = split_of(m, timed[0], actor, false, request, ActivityFilter{}, mechanics.source, finger_posture);
  std::vector<ClipSplit> splits;
  for (std::size_t i = 0; i < sources.size(); ++i) {
    const MixSource& s = sources[i];
    const MapRequest own = s.joint_map.empty() ? request : take(read_joint_map(s.joint_map));
    splits.push_back(split_of(*models[i], timed[i + 1], s.actor.empty() ? expression_actor : s.actor, false, own, ActivityFilter{},
                              s.clip.source, finger_posture));
  }
  std::vector<std::pair<const ClipSplit*, double>> weighted;
  for (std::size_t i = 0; i < sources.size(); ++i) weighted.emplace_back(&splits[i], sources[i].weight);
  const JointControl control = take(edit_control(a, joints, gain));
  return PyClip{take(mix_splits(a, weighted, control, foot_fix, mechanics.source)), mechanics.source};
}

PyClip blend_clips(const Model& m, const PyClip& a, const PyClip& b, std::pair<double, double> mechanics_window,
                   std::optional<std::pair<double, double>> expression_window, bool naive, const std::string& actor,
                   const std::string& actor_b, bool foot_fix, const std::string& joint_map, const std::string& finger_posture,
                   const Model* model_b, const std::string& joint_map_b) {
  if (naive && expression_window)
    raise(error_at("blend", "naive blends whole poses over mechanics_window alone; leave out expression_window").message);
  if (!naive && !expression_window) raise(error_at("blend", "give expression_window (t2, t3) seconds, or naive=True").message);
  BlendWindows w;
  w.naive = naive;
  std::tie(w.mechanics_start, w.mechanics_end) = mechanics_window;
  if (expression_window) std::tie(w.expression_start, w.expression_end) = *expression_window;
  py::gil_scoped_release unlocked;
  const std::pair<Clip, Clip> timed = take(match_timing(a.clip, b.clip, false, b.source));
  check(check_blend_windows(w, (timed.first.num_frames - 1) * timed.first.frame_time, "mechanics_window", "expression_window"));
  const MapRequest request = take(read_joint_map(joint_map));
  const ClipSplit sa = split_of(m, timed.first, actor, false, request, ActivityFilter{}, a.source, finger_posture);
  const MapRequest request_b = joint_map_b.empty() ? request : take(read_joint_map(joint_map_b));
  const ClipSplit sb = split_of(model_b ? *model_b : m, timed.second, actor_b.empty() ? actor : actor_b, false, request_b, ActivityFilter{},
                                b.source, finger_posture);
  return PyClip{take(blend_splits(sa, sb, w, foot_fix, a.source)), a.source};
}

// A person's takes as calibrate and adapt take them: the clips, and their sources to name them.
std::pair<std::vector<Clip>, std::vector<std::string>> clips_and_names(const std::vector<PyClip>& clips) {
  std::pair<std::vector<Clip>, std::vector<std::string>> out;
  for (const PyClip& c : clips) {
    out.first.push_back(c.clip);
    out.second.push_back(c.source);
  }
  return out;
}

// The calibration of a person from `clips` (their neutral takes), written to `output` when given;
// returns its offsets and takes as a dict.
py::dict calibrate_clips(const Model& m, const std::vector<PyClip>& clips, const std::string& output, const std::string& joint_map) {
  ActorCalibration a;
  std::vector<int> unlike;
  {
    py::gil_scoped_release unlocked;
    const auto [takes, names] = clips_and_names(clips);
    a = take(calibrate_clips(m.decoupler, takes, names, take(read_joint_map(joint_map)), ActivityFilter{}));
    if (!output.empty()) check(write_file_atomically(output, actor_yaml(a)));
    for (const NotNeutralTake& n : not_neutral_takes(a)) unlike.push_back(n.take);
  }
  py::dict joints;
  for (std::size_t j = 0; j < a.joints.size(); ++j)
    if (a.judged[j])
      joints[py::str(a.joints[j])] =
          py::dict(py::arg("offset_deg") = quat_angle(a.offset[j]) * kDegreesPerRadian, py::arg("spread_deg") = a.spread_deg[j]);
  py::list takes, warnings;
  const bool follows = !a.motion_features.empty();
  for (const CalibrationTake& t : a.takes) {
    py::dict take_dict(py::arg("source") = t.path, py::arg("frames") = t.frames, py::arg("residual_deg") = t.residual_deg,
                       py::arg("activity") = t.activity, py::arg("left_out") = t.left_out);
    if (t.speed >= 0) take_dict["speed"] = t.speed;
    takes.append(take_dict);
  }
  for (const int t : unlike) warnings.append(a.takes[t].path);
  return py::dict(py::arg("joints") = joints, py::arg("takes") = takes, py::arg("not_neutral") = warnings, py::arg("rig") = a.rig,
                  py::arg("follows_motion") = follows);
}

// Model.adapt: the model adapted to a person's neutral takes (runtime/adapt.h), written to
// `output` when given, as a Model running in this one's precision; its warnings (a joint left
// out, a take that does not look neutral) are UserWarnings.
Model adapt_to(const Model& m, const std::vector<PyClip>& clips, const std::string& output, double strength, const std::string& joint_map) {
  std::vector<std::string> warnings;
  Model adapted;
  {
    py::gil_scoped_release unlocked;
    const auto [takes, names] = clips_and_names(clips);
    AdaptReport report;
    const ModelData data = take(adapt_clips(m.decoupler, takes, names, take(read_joint_map(joint_map)), AdaptSettings{strength},
                                            ActivityFilter{}, output.empty() ? "adapt" : output, &report));
    const std::string bytes = encode_model(data, m.decoupler.model().storage);
    if (!output.empty()) check(write_file_atomically(output, bytes));
    NetworkOptions options;
    options.precision = m.decoupler.network().precision();
    adapted = Model{take(Decoupler::from_bytes(bytes, output.empty() ? "adapted model" : output, options)), output};
    warnings = adapt_warnings(report, names);
  }
  for (const std::string& line : warnings)
    if (PyErr_WarnEx(PyExc_UserWarning, line.c_str(), 1) < 0) throw py::error_already_set();
  return adapted;
}

// The body parts `modulate` and `mix` gains name ("arms=1.5"), as the rig joints in each: the rig
// joint that plays each model joint of the part (joints the model lacks are in none).
py::dict body_parts_of(const Model& m, const PyClip& c, const std::string& joint_map) {
  BodyParts parts;
  {
    py::gil_scoped_release unlocked;
    const ModelClip mapped = take(m.decoupler.on_model(c.clip, take(read_joint_map(joint_map)), c.source));
    parts = rig_body_parts(mapped, m.decoupler.global_joints(mapped.clip.skeleton), c.clip.skeleton);
  }
  return parts_dict(parts);
}

// Model.features: [frames, features] float32, what the network reads (model_input).
py::array_t<float> features_of(const Model& d, const PyClip& c, const std::string& joint_map) {
  std::vector<float> values;
  {
    py::gil_scoped_release unlocked;
    values = take(model_input(d.decoupler, c.clip, take(read_joint_map(joint_map)), c.source)).features.values;
  }
  const auto dimension = static_cast<py::ssize_t>(d.decoupler.model().features.dimension());
  return py::array_t<float>({static_cast<py::ssize_t>(values.size()) / dimension, dimension}, values.data());
}

// Baselines for tests/bench/python_bench.py, timed in C++ in the same process: the median seconds
// of `repeats` whole-clip splits with the layers on the rig (what Model.split does, without the
// arrays), and the mean seconds of one LiveSession push over `pushes` pushes of the clip's frames.
double bench_split(const Model& m, const PyClip& c, int repeats) {
  py::gil_scoped_release unlocked;
  std::vector<double> times;
  for (int r = 0; r < std::max(1, repeats); ++r) {
    const auto start = std::chrono::steady_clock::now();
    const LayerClips clips = layer_clips(split_of(m, c.clip, "", true, MapRequest{}, ActivityFilter{}, c.source, "take"), c.source);
    times.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
  }
  std::nth_element(times.begin(), times.begin() + times.size() / 2, times.end());
  return times[times.size() / 2];
}
double bench_push(const Model& m, const PyClip& c, int pushes) {
  py::gil_scoped_release unlocked;
  LiveSessionOptions options;
  options.layers = {true, true, false};
  long out = 0;
  LiveSession s = take(LiveSession::create(
      m.decoupler, c.clip.skeleton, c.clip.frame_time, std::nullopt, options, [&](const LiveFrame&) { ++out; }, c.source));
  const int frames = std::max(1, c.clip.num_frames), joints = c.clip.num_joints();
  const auto start = std::chrono::steady_clock::now();
  for (int i = 0; i < pushes; ++i) {
    const int f = i % frames;
    s.push(&c.clip.rotations[static_cast<std::size_t>(f) * joints], c.clip.translations.data() + f * c.clip.num_translated);
  }
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() / std::max(1, pushes);
}

void bind_layers_and_live(py::module_& m) {
  m.def("_bench_split", &bench_split, py::arg("model"), py::arg("clip"), py::arg("repeats"),
        "Benchmark baseline: median seconds of the C++ split Model.split runs (tests/bench/python_bench.py).");
  m.def("_bench_push", &bench_push, py::arg("model"), py::arg("clip"), py::arg("pushes"),
        "Benchmark baseline: mean seconds of one C++ LiveSession push (tests/bench/python_bench.py).");
  py::class_<Layers>(m, "Layers", "A split's layers on the input's rig, as `decouple split` writes them.")
      .def_readonly("mechanics", &Layers::mechanics, "B', the body mechanics (feet fixed unless foot_fix=False): mechanics.bvh")
      .def_readonly("expression", &Layers::expression, "E*, the expressiveness: expression.bvh")
      .def_readonly("network", &Layers::network, "B, the network's body mechanics: network.bvh")
      .def_readonly("additive", &Layers::additive, "the additive layer D = B'^-1 O (B' D = O): expression.additive.bvh")
      .def_readonly("mapped", &Layers::mapped, "the input on the model's skeleton")
      .def_readonly("activity", &Layers::activity, "[frames, model joints] activity A (0 for the root and hips), float32")
      .def_readonly("activity_joints", &Layers::activity_joints, "the model's joint names, the columns of activity")
      .def_readonly("floor", &Layers::floor, "the floor the features and the foot fix used, model units along the model's up axis")
      .def_readonly("body_parts", &Layers::body_parts, "Model.body_parts of the clip, from this split's mapping (no second one)");
  py::class_<Live>(m, "Live", "A live session: push frames, get each frame's layers.")
      .def("push", &Live::push, py::arg("rotations"), py::arg("translations"),
           "One frame: rotations [joints, 4] (w, x, y, z), translations [translated joints, 3]. Returns the layers of the frame that comes "
           "out (a dict: index, mechanics and expression [joints, 4], activity [model joints]), or None while the latency fills.")
      .def("finish", &Live::finish, "The end of the take: the frames still held, as a list of dicts as push returns.")
      .def_property_readonly("frames_in", &Live::frames_in, "Frames pushed in this take.")
      .def_property_readonly("floor", &Live::floor, "The floor in use (model units), NaN before the first push without a given one.");
}

void bind_model(py::module_& m) {
  py::class_<Model>(m, "Model", "A Decouple model file, verified against its references.")
      .def_property_readonly("joint_names",
                             [](const Model& d) -> std::vector<std::string> {
                               std::vector<std::string> n;
                               for (const Joint& j : d.decoupler.model().skeleton.joints) n.push_back(j.name);
                               return n;
                             })
      .def_property_readonly("parents",
                             [](const Model& d) -> std::vector<int> {
                               std::vector<int> p;
                               for (const Joint& j : d.decoupler.model().skeleton.joints) p.push_back(j.parent);
                               return p;
                             })
      .def_property_readonly(
          "adaptation_speeds", [](const Model& d) { return d.decoupler.adaptation_speeds(); },
          "A person's model (Model.adapt): how fast each take it was adapted to moves, actor heights a second; [] for a trained model.")
      .def_property_readonly(
          "pose_joints", [](const Model& d) -> std::vector<std::string> { return d.decoupler.model().pose_joints; },
          "Joints the network predicts.")
      .def_property_readonly("feature_names",
                             [](const Model& d) -> std::vector<std::string> { return d.decoupler.model().features.names(); })
      .def_property_readonly(
          "sizes",
          [](const Model& d) -> std::vector<int> {
            return std::vector<int>{d.decoupler.network().input_dim(), d.decoupler.network().output_dim()};
          },
          "[features in, pose values out]")
      .def_property_readonly("precision", [](const Model& d) -> std::string { return precision_name(d.decoupler.network().precision()); })
      .def_property_readonly("checksum", [](const Model& d) -> std::string { return hex_text(d.decoupler.checksum()); })
      .def(
          "split",
          [](const Model& d, const PyClip& c, const std::string& actor, bool foot_fix, const std::string& joint_map, double gain,
             double exponent, const std::string& finger_posture) {
            const ActivityFilter filter = filter_of(gain, exponent);
            std::optional<ClipSplit> s;
            LayerClips clips;
            {
              py::gil_scoped_release unlocked;  // the whole work: the split and the layers on the rig
              s = split_of(d, c.clip, actor, foot_fix, take(read_joint_map(joint_map)), filter, c.source, finger_posture);
              clips = layer_clips(*s, c.source);
            }
            return layers_of(std::move(clips), *s);
          },
          py::arg("clip"), py::arg("actor") = "", py::arg("foot_fix") = true, py::arg("joint_map") = "", py::arg("activity_gain") = 2.0,
          py::arg("activity_exponent") = 4.0, py::arg("finger_posture") = "take",
          "The clip's layers (`decouple split --in-memory`); actor and joint_map are file paths; finger_posture 'take' (the "
          "default) leaves each clip's own finger posture in the mechanics, 'model' the model's (`--finger-posture`). A "
          "UserWarning when the clip moves unlike every take the actor was calibrated on (as split warns; modulate, mix "
          "and blend too).")
      .def("modulate", &modulate_clip, py::arg("clip"), py::arg("gain"), py::arg("joints") = "", py::arg("actor") = "",
           py::arg("foot_fix") = true, py::arg("joint_map") = "", py::arg("finger_posture") = "take",
           "Expressiveness scaled (`decouple modulate`): gain 1.5, or 'arms=1.5,head=0.5'.")
      .def("mix", &mix_clips, py::arg("mechanics"), py::arg("expression"), py::arg("joints") = "", py::arg("gain") = "",
           py::arg("actor") = "", py::arg("expression_actor") = "", py::arg("foot_fix") = true, py::arg("length") = "trim",
           py::arg("joint_map") = "", py::arg("finger_posture") = "take",
           "The expression of a clip, or of (clip, weight) pairs and Sources, on the body mechanics of another (`decouple mix`). "
           "expression_actor calibrates every expression clip; a Source's own actor, model or joint_map wins for its clip.")
      .def("blend", &blend_clips, py::arg("a"), py::arg("b"), py::arg("mechanics_window"), py::arg("expression_window") = py::none(),
           py::arg("naive") = false, py::arg("actor") = "", py::arg("actor_b") = "", py::arg("foot_fix") = true, py::arg("joint_map") = "",
           py::arg("finger_posture") = "take", py::arg("model_b") = nullptr, py::arg("joint_map_b") = "",
           "From a to b with separate windows (seconds) for the body mechanics and the expressiveness (`decouple blend`); "
           "b's performer may have their own actor_b, model_b (a Model) and joint_map_b.")
      .def(
          "map",
          [](const Model& d, const PyClip& c, const std::string& joint_map) {
            py::gil_scoped_release unlocked;
            return PyClip{take(d.decoupler.on_model(c.clip, take(read_joint_map(joint_map)), c.source)).clip, c.source};
          },
          py::arg("clip"), py::arg("joint_map") = "", "The clip on the model's skeleton (`decouple map -o`).")
      .def("features", &features_of, py::arg("clip"), py::arg("joint_map") = "",
           "[frames, len(feature_names)] float32: the dynamics features the model's network reads for the clip (`decouple "
           "features --model`), the clip on any rig mapped onto the model's skeleton first; velocities in actor heights a "
           "second in the heading frame, air times in seconds.")
      .def("body_parts", &body_parts_of, py::arg("clip"), py::arg("joint_map") = "",
           "The body parts gains name (legs, left_leg, ..., hands) as lists of the clip's joint names (the rig's joints that play "
           "the model's joints of each part; root and hips are in none).")
      .def("calibrate", &calibrate_clips, py::arg("clips"), py::arg("output") = "", py::arg("joint_map") = "",
           "An actor calibration from a person's neutral takes (`decouple calibrate`), written to output when given: "
           "joints (offset_deg, spread_deg), takes (source, frames, residual_deg, activity, left_out, speed: the hips' mean "
           "speed in actor heights a second), not_neutral, rig, and follows_motion (two or more takes: each frame of a "
           "split removes the constants of the takes it moves like).")
      .def("adapt", &adapt_to, py::arg("clips"), py::arg("output") = "", py::arg("strength") = AdaptSettings{}.strength,
           py::arg("joint_map") = "",
           "The model adapted to a person's neutral takes (`decouple adapt`: its output layer refitted to them, the weights "
           "held to the model's at `strength` per frame), written to output when given: a Model that splits that person's "
           "clips. UserWarnings name a joint a take holds flipped and a take that does not look neutral.")
      .def(
          "live",
          [](const Model& d, const PyClip& rig, double latency, std::optional<double> floor, const std::string& actor, bool foot_fix,
             const std::string& joint_map, double gain, double exponent, const std::string& finger_posture) {
            return std::make_unique<Live>(d, rig.clip, latency, floor, actor, foot_fix, joint_map, filter_of(gain, exponent),
                                          finger_posture);
          },
          py::arg("rig"), py::arg("latency") = 0.0, py::arg("floor") = py::none(), py::arg("actor") = "", py::arg("foot_fix") = true,
          py::arg("joint_map") = "", py::arg("activity_gain") = 2.0, py::arg("activity_exponent") = 4.0, py::arg("finger_posture") = "take",
          "A live session for poses on rig's skeleton at its frame rate (`decouple stream`); on another rig rig's frames decide the "
          "mapping "
          "unless joint_map holds a saved one. latency in seconds holds frames for the foot fix's look-ahead. finish() gives "
          "the frames held back, with a UserWarning when the session moved unlike every take the actor was calibrated on.");
  m.def("load_model", &load_model, py::arg("path"), py::arg("precision") = "float32",
        "Loads and verifies a model file (.dcm); precision float32, float16 or bfloat16.");
}

void bind_source(py::module_& m) {
  py::class_<MixSource>(m, "Source",
                        "An expression clip of Model.mix with its own performer: the model (a person's, from Model.adapt), "
                        "calibration file and joint map that split it; left empty, the mix's own.")
      .def(py::init([](const PyClip& clip, double weight, const std::string& actor, const py::object& model, const std::string& joint_map) {
             if (!model.is_none() && !py::isinstance<Model>(model))
               throw py::type_error("Source: model must be a decouple.Model or None, got " +
                                    py::str(py::type::of(model)).cast<std::string>());
             return MixSource{clip, weight, actor, model, joint_map};
           }),
           py::arg("clip"), py::arg("weight") = 1.0, py::arg("actor") = "", py::arg("model") = py::none(), py::arg("joint_map") = "")
      .def_readonly("clip", &MixSource::clip)
      .def_readonly("weight", &MixSource::weight, "its share of the expression; a mix's weights sum to 1")
      .def_readonly("actor", &MixSource::actor, "the performer's calibration file, '' for the mix's expression_actor")
      .def_readonly("model", &MixSource::model, "the model that splits it, None for the mix's own")
      .def_readonly("joint_map", &MixSource::joint_map, "its rig's joint map file, '' for the mix's joint_map");
}

}  // namespace
}  // namespace decouple::python

PYBIND11_MODULE(decouple, m) {
  m.doc() = "Decouple: split motion capture into body mechanics and expressiveness, and edit the layers.";
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const decouple::python::FileError& e) {
      PyErr_SetString(PyExc_OSError, e.what());
    }
  });
  decouple::python::bind_clip(m);
  decouple::python::bind_layers_and_live(m);
  decouple::python::bind_model(m);
  decouple::python::bind_source(m);
}
