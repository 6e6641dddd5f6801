#pragma once
// Pictures of clips: skeletons drawn side by side with cairo, one panel per clip (columns) and per
// frame (rows), the same orthographic camera and scale for all, a ground grid, bones, joints and
// labels. Units are the clips' (centimetres), Y up.

#include "core/result.h"
#include "motion/clip.h"
#include "motion/kinematics.h"

#include <Eigen/Core>

#include <string>
#include <vector>

namespace decouple {

struct RenderOptions {
  int panel_width = 320;            ///< pixels
  int panel_height = 420;           ///< pixels
  double azimuth_deg = 30.0;        ///< camera turned about the up axis from the clip's front (+Z)
  double elevation_deg = 12.0;      ///< camera raised above the horizon
  std::vector<std::string> labels;  ///< one per clip (default: none)
  bool show_labels = true;
};

/// Where the camera puts world points of one panel: orthographic, looking at the clip's hips
/// (horizontally) with the floor near the panel's bottom.
class PanelProjection {
 public:
  PanelProjection(const RenderOptions& options, double pixels_per_unit, const Eigen::Vector3d& look_at, double floor, int column, int row);
  /// Pixel coordinates (x right, y down) in the whole picture.
  Eigen::Vector2d project(const Eigen::Vector3d& world) const;

 private:
  Eigen::Matrix3d view_;
  Eigen::Vector3d look_at_;
  double scale_, floor_, origin_x_, origin_y_;
  int width_, height_;
};

/// A figure of `clips` (all drawn at the same scale) at `frames` (frame indices, clamped to each
/// clip's length). The layout and camera are shared so that joint positions can be compared.
class Figure {
 public:
  static Result<Figure> make(const std::vector<const Clip*>& clips, const std::vector<int>& frames, const RenderOptions& options);
  /// The same from poses already computed (`poses[i]` = forward_kinematics(*clips[i])), for videos.
  static Result<Figure> make_from_poses(const std::vector<const Clip*>& clips, const std::vector<GlobalPoses>& poses,
                                        const std::vector<int>& frames, const RenderOptions& options);
  int width() const;
  int height() const;
  /// The pixel of `joint` of clip `column` at the `row`-th frame.
  Eigen::Vector2d joint_pixel(int column, int row, int joint) const;
  /// Draws the figure and writes it as PNG to `path` (through a temporary file renamed into place).
  Status write_png(const std::string& path) const;
  /// Draws onto a cairo context (cairo_t*) of at least width() x height().
  void draw(void* cairo_context) const;
  /// The same clips, scale and floors at other frames (`poses` as given to make_from_poses): the
  /// frames of a video, without rescanning every pose for each.
  Figure reframed(const std::vector<GlobalPoses>& poses, const std::vector<int>& frames) const;

 private:
  static Figure assemble(const std::vector<const Clip*>& clips, const std::vector<GlobalPoses>& poses, const std::vector<int>& frames,
                         const RenderOptions& options, const std::vector<double>& floors, double pixels_per_unit);

  std::vector<const Clip*> clips_;
  std::vector<int> frames_;
  RenderOptions options_;
  double pixels_per_unit_ = 1.0;
  std::vector<double> floors_;                                     // [column] lowest point of each clip
  std::vector<std::vector<PanelProjection>> projections_;          // [column][row]
  std::vector<std::vector<std::vector<Eigen::Vector3d>>> joints_;  // [column][row][joint] world positions
  std::vector<std::vector<std::vector<Eigen::Vector3d>>> ends_;    // [column][row][end site]
};

/// Encodes a cairo image surface (cairo_surface_t*) as PNG and writes it to `path` atomically; the
/// error names `path`. Shared by every picture of this library.
Status write_cairo_png(void* cairo_surface, const std::string& path);

/// A video of the clips side by side (one row), every frame at the first clip's frame rate, through
/// ffmpeg (a packaged encoder): H.264 MP4, or an animated GIF when `path` ends in .gif. Written to a
/// temporary file renamed into place; a clear error when ffmpeg is missing.
Status write_video(const std::vector<const Clip*>& clips, const RenderOptions& options, const std::string& path);

}  // namespace decouple
