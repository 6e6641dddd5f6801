#pragma once
// A heat map of the activity index A (decoupling/layers.h) of a split clip: joints as rows,
// grouped by body part, time in seconds left to right, A from 0 to 1 in a perceptual colour map
// with its colour bar. `decouple split --render` writes it as activity.png.

#include "core/result.h"

#include <string>
#include <vector>

namespace decouple {

struct ActivityMapRow {
  std::string group;  ///< body part the row belongs to; rows of one group are drawn together under its name
  std::string joint;  ///< the row's label
  int column = 0;     ///< the row's joint: its index in each frame of `values`
};

/// Writes the heat map as PNG to `path` (atomically). `values` [frames * stride] holds A per frame
/// and joint (frame-major, as ClipLayers::activity), `rows` which of them to draw, top to bottom
/// (consecutive rows of one group form a band). Each pixel column shows the mean A of the frames
/// it covers. Errors name `path`: no rows or frames, a column outside the stride, a PNG that
/// cannot be written. Layout: the cells start kActivityMapLeft pixels from the left and
/// kActivityMapTop from the top, rows kActivityMapRowHeight pixels high, a pixel column per frame
/// for 480 to 1200 frames (longer clips are averaged, shorter stretched).
inline constexpr int kActivityMapLeft = 190, kActivityMapTop = 44, kActivityMapRowHeight = 12;
Status write_activity_map(const std::vector<ActivityMapRow>& rows, const std::vector<float>& values, int frames, int stride,
                          double frame_time, const std::string& title, const std::string& path);

/// The colour map (viridis-like, dark blue at 0 to yellow at 1) as red, green, blue in [0, 1].
void activity_colour(double a, double rgb[3]);

}  // namespace decouple
