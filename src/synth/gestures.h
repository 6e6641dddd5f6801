#pragma once
// Procedural gestures: the expressive layer E of the synthetic corpus, local rotations on upper-body
// joints layered over any body mechanics B so that O = E * B joint by joint (the project's
// convention: E = O * B^-1, design.md step 8).

#include "motion/clip.h"
#include "synth/rng.h"

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace decouple::synth {

enum class Gesture : std::uint8_t { Wave, Point, Nod, Shake, LookAround, Shrug, HandsOnHips, ArmsCrossed, Clap, Conduct, Jab };

const std::vector<Gesture>& all_gestures();
/// "wave", "point", "nod", "shake", "lookaround", "shrug", "handsonhips", "armscrossed", "clap",
/// "conduct", "jab".
std::string_view gesture_name(Gesture g);

/// One gesture in a clip. Times in seconds from the clip's start.
struct GestureEvent {
  Gesture kind = Gesture::Wave;
  double start = 0.0;      ///< s
  double duration = 2.0;   ///< s, including the ease in and out
  double ease = 0.4;       ///< s of smoothstep onset and release
  double amplitude = 1.0;  ///< scales the gesture's angles (about 0.7 .. 1.3)
  double rate_hz = 2.0;    ///< oscillation rate of repeated gestures (wave, nod, clap, ...)
  int side = 1;            ///< +1 left, -1 right (one-armed gestures)

  /// "wave@1.20+2.50s(side=L,amp=1.05,rate=2.40)".
  std::string describe() const;
};

/// Names of the joints `g` moves; every other joint keeps E = identity.
std::vector<std::string> gesture_joints(const GestureEvent& g);

/// 1 to 3 gestures of random kinds, sides, timings and amplitudes, one after another within a clip
/// of `seconds`, each eased in and out.
std::vector<GestureEvent> random_gestures(double seconds, Rng& rng);

/// E for every frame and joint ([frames * joints], frame-major like Clip::rotations), identity
/// where no gesture acts. Gestures that hold a pose (hands on hips, arms crossed, ...) set their
/// joints towards a target pose, so their E depends on B; oscillating ones add a rotation.
std::vector<Quat> expressive_layer(const Clip& mechanics, const std::vector<GestureEvent>& events);

}  // namespace decouple::synth
