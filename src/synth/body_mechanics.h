#pragma once
// Procedural body mechanics: locomotion and balance motion on a CMU-layout actor, built so that
// every pose is a function of the dynamics (speed, turning, footsteps, air time, crouch, tiptoe).
// This is B_true of the synthetic corpus. Programs and their parameters are documented in
// src/synth/README.md.

#include "motion/clip.h"
#include "synth/rng.h"

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace decouple::synth {

enum class MechanicsProgram : std::uint8_t { Idle, Walk, Run, Turn, Backward, SideStep, StartStop, Jump, Squat, Tiptoe };

/// All programs, in a fixed order.
const std::vector<MechanicsProgram>& all_mechanics_programs();
/// "idle", "walk", "run", "turn", "backward", "sidestep", "startstop", "jump", "squat", "tiptoe".
std::string_view program_name(MechanicsProgram p);

/// Named numeric parameters of a program (SI units unless the name says otherwise), in a fixed
/// order so the manifest lists them the same way every time.
struct Params {
  std::vector<std::pair<std::string, double>> values;

  double get(std::string_view name, double fallback) const;
  void set(const std::string& name, double value);
  /// "speed=1.2;turn_rate_deg=30" (values with 4 significant decimals).
  std::string describe() const;
};

/// Parameters of `program` drawn from its documented ranges.
Params random_params(MechanicsProgram program, Rng& rng);

/// Generated body mechanics and its plan.
struct MechanicsClip {
  Clip clip;  ///< B_true on the actor's skeleton, `frames` frames at `fps`
  /// [frames * 2] planned ground contact of the left (0) and right (1) foot: 1 while the foot
  /// is planted (its ball stays fixed on the floor), 0 in swing or flight.
  std::vector<std::uint8_t> contact;
};

/// Generates `seconds` of `program` with `params` at `fps` frames per second on `actor` (a
/// skeleton from make_cmu_skeleton). Units: centimetres, Y up, floor at y = 0. `rng` draws only
/// the small things the parameters leave open (timelines of start/stop, jump and tiptoe).
MechanicsClip generate_mechanics(const Skeleton& actor, MechanicsProgram program, const Params& params, double seconds, double fps,
                                 Rng& rng);

}  // namespace decouple::synth
