#include "render/renderer.h"

#include "core/file_io.h"
#include "motion/kinematics.h"
#include "motion/rest_pose.h"

#include <cairo.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>

namespace decouple {
namespace {

// One colour per clip column (bones); joints are drawn dark on top.
constexpr double kPalette[][3] = {{0.16, 0.44, 0.75}, {0.85, 0.37, 0.0}, {0.16, 0.63, 0.30}, {0.58, 0.40, 0.74}, {0.84, 0.15, 0.16}};

cairo_status_t append_bytes(void* closure, const unsigned char* data, unsigned int length) {
  static_cast<std::string*>(closure)->append(reinterpret_cast<const char*>(data), length);
  return CAIRO_STATUS_SUCCESS;
}

}  // namespace

PanelProjection::PanelProjection(const RenderOptions& o, double pixels_per_unit, const Eigen::Vector3d& look_at, double floor, int column,
                                 int row)
    : look_at_(look_at), scale_(pixels_per_unit), floor_(floor), width_(o.panel_width), height_(o.panel_height) {
  // World -> camera: turn by the azimuth about Y, then tilt by the elevation about X.
  const Eigen::Matrix3d yaw = Eigen::AngleAxisd(-o.azimuth_deg * kRadiansPerDegree, Eigen::Vector3d::UnitY()).toRotationMatrix();
  const Eigen::Matrix3d pitch = Eigen::AngleAxisd(o.elevation_deg * kRadiansPerDegree, Eigen::Vector3d::UnitX()).toRotationMatrix();
  view_ = pitch * yaw;
  origin_x_ = column * o.panel_width + 0.5 * o.panel_width;
  origin_y_ = row * o.panel_height + 0.88 * o.panel_height;  // the floor below the hips, near the bottom
}

Eigen::Vector2d PanelProjection::project(const Eigen::Vector3d& world) const {
  const Eigen::Vector3d rel(world.x() - look_at_.x(), world.y() - floor_, world.z() - look_at_.z());
  const Eigen::Vector3d v = view_ * rel;
  return {origin_x_ + scale_ * v.x(), origin_y_ - scale_ * v.y()};
}

Result<Figure> Figure::make(const std::vector<const Clip*>& clips, const std::vector<int>& frames, const RenderOptions& options) {
  std::vector<GlobalPoses> poses;
  for (const Clip* c : clips) poses.push_back(forward_kinematics(*c));
  return make_from_poses(clips, poses, frames, options);
}

Result<Figure> Figure::make_from_poses(const std::vector<const Clip*>& clips, const std::vector<GlobalPoses>& poses,
                                       const std::vector<int>& frames, const RenderOptions& options) {
  if (clips.empty()) return error_at("render", "no clips");
  if (frames.empty()) return error_at("render", "no frames");
  if (options.panel_width < 32 || options.panel_height < 32 || options.panel_width > 4096 || options.panel_height > 4096)
    return error_at("render", "panel size must be 32 to 4096 pixels");
  // One scale for all: the tallest clip fills 78% of a panel's height; each clip's floor is its
  // lowest point over the whole clip, so every frame of a video shares them.
  double tallest = 1.0;
  std::vector<double> floors;
  for (const GlobalPoses& g : poses) {
    double lo = 1e300, hi = -1e300;
    for (const Eigen::Vector3d& p : g.positions) {
      lo = std::min(lo, p.y());
      hi = std::max(hi, p.y());
    }
    for (const Eigen::Vector3d& p : g.end_sites) {
      lo = std::min(lo, p.y());
      hi = std::max(hi, p.y());
    }
    floors.push_back(lo);
    tallest = std::max(tallest, hi - lo);
  }
  return assemble(clips, poses, frames, options, floors, 0.78 * options.panel_height / tallest);
}

Figure Figure::reframed(const std::vector<GlobalPoses>& poses, const std::vector<int>& frames) const {
  return assemble(clips_, poses, frames, options_, floors_, pixels_per_unit_);
}

Figure Figure::assemble(const std::vector<const Clip*>& clips, const std::vector<GlobalPoses>& poses, const std::vector<int>& frames,
                        const RenderOptions& options, const std::vector<double>& floors, double pixels_per_unit) {
  Figure f;
  f.clips_ = clips;
  f.frames_ = frames;
  f.options_ = options;
  f.pixels_per_unit_ = pixels_per_unit;
  f.floors_ = floors;
  for (std::size_t ci = 0; ci < clips.size(); ++ci) {
    const Clip* c = clips[ci];
    const GlobalPoses& g = poses[ci];
    std::vector<std::vector<Eigen::Vector3d>> joint_rows, end_rows;
    for (int frame : frames) {
      const int fr = std::clamp(frame, 0, c->num_frames - 1);
      joint_rows.emplace_back(g.positions.begin() + static_cast<std::ptrdiff_t>(fr) * g.num_joints,
                              g.positions.begin() + static_cast<std::ptrdiff_t>(fr + 1) * g.num_joints);
      const std::size_t sites = g.end_site_joints.size();
      end_rows.emplace_back(g.end_sites.begin() + static_cast<std::ptrdiff_t>(fr * sites),
                            g.end_sites.begin() + static_cast<std::ptrdiff_t>((fr + 1) * sites));
    }
    f.joints_.push_back(std::move(joint_rows));
    f.ends_.push_back(std::move(end_rows));
  }
  for (std::size_t c = 0; c < clips.size(); ++c) {
    std::vector<PanelProjection> rows;
    for (std::size_t r = 0; r < frames.size(); ++r)
      // Panels follow the hips, not the root: some rigs (Bandai's) keep their root at the origin
      // while the body walks away under it.
      rows.emplace_back(options, f.pixels_per_unit_, f.joints_[c][r][find_hips_joint(clips[c]->skeleton)], floors[c], static_cast<int>(c),
                        static_cast<int>(r));
    f.projections_.push_back(std::move(rows));
  }
  return f;
}

int Figure::width() const { return options_.panel_width * static_cast<int>(clips_.size()); }
int Figure::height() const { return options_.panel_height * static_cast<int>(frames_.size()); }

Eigen::Vector2d Figure::joint_pixel(int column, int row, int joint) const {
  return projections_[column][row].project(joints_[column][row][joint]);
}

void Figure::draw(void* cairo_context) const {
  cairo_t* cr = static_cast<cairo_t*>(cairo_context);
  cairo_set_source_rgb(cr, 1, 1, 1);
  cairo_paint(cr);
  for (std::size_t c = 0; c < clips_.size(); ++c) {
    const Clip& clip = *clips_[c];
    const double* colour = kPalette[c % 5];
    for (std::size_t r = 0; r < frames_.size(); ++r) {
      const PanelProjection& p = projections_[c][r];
      const Eigen::Vector3d centre = joints_[c][r][find_hips_joint(clip.skeleton)];
      cairo_save(cr);  // nothing drawn for a panel spills into its neighbours
      cairo_rectangle(cr, c * options_.panel_width, r * options_.panel_height, options_.panel_width, options_.panel_height);
      cairo_clip(cr);
      // Ground grid: 50-unit squares around the hips, on the clip's floor.
      cairo_set_source_rgb(cr, 0.82, 0.82, 0.82);
      cairo_set_line_width(cr, 1.0);
      const double cx = std::round(centre.x() / 50.0) * 50.0, cz = std::round(centre.z() / 50.0) * 50.0;
      const double floor = floors_[c];
      for (int k = -3; k <= 3; ++k) {
        const Eigen::Vector2d a1 = p.project(Eigen::Vector3d(cx + 50.0 * k, floor, cz - 150.0));
        const Eigen::Vector2d b1 = p.project(Eigen::Vector3d(cx + 50.0 * k, floor, cz + 150.0));
        const Eigen::Vector2d a2 = p.project(Eigen::Vector3d(cx - 150.0, floor, cz + 50.0 * k));
        const Eigen::Vector2d b2 = p.project(Eigen::Vector3d(cx + 150.0, floor, cz + 50.0 * k));
        cairo_move_to(cr, a1.x(), a1.y());
        cairo_line_to(cr, b1.x(), b1.y());
        cairo_move_to(cr, a2.x(), a2.y());
        cairo_line_to(cr, b2.x(), b2.y());
      }
      cairo_stroke(cr);
      // Bones.
      cairo_set_source_rgb(cr, colour[0], colour[1], colour[2]);
      cairo_set_line_width(cr, 3.0);
      cairo_set_line_cap(cr, CAIRO_LINE_CAP_ROUND);
      std::size_t site = 0;
      for (int j = 0; j < clip.num_joints(); ++j) {
        const Eigen::Vector2d q = p.project(joints_[c][r][j]);
        const int parent = clip.skeleton.joints[j].parent;
        if (parent >= 0) {
          const Eigen::Vector2d pp = p.project(joints_[c][r][parent]);
          cairo_move_to(cr, pp.x(), pp.y());
          cairo_line_to(cr, q.x(), q.y());
        }
        if (clip.skeleton.joints[j].end_site) {
          const Eigen::Vector2d e = p.project(ends_[c][r][site++]);
          cairo_move_to(cr, q.x(), q.y());
          cairo_line_to(cr, e.x(), e.y());
        }
      }
      cairo_stroke(cr);
      // Joints.
      cairo_set_source_rgb(cr, 0.1, 0.1, 0.1);
      for (int j = 0; j < clip.num_joints(); ++j) {
        const Eigen::Vector2d q = p.project(joints_[c][r][j]);
        cairo_new_sub_path(cr);
        cairo_arc(cr, q.x(), q.y(), 3.2, 0, 2 * kPi);
      }
      cairo_fill(cr);
      if (options_.show_labels) {
        char text[256];
        const std::string label = c < options_.labels.size() ? options_.labels[c] : "";
        std::snprintf(text, sizeof text, "%s%sframe %d", label.c_str(), label.empty() ? "" : " - ",
                      std::clamp(frames_[r], 0, clip.num_frames - 1));
        cairo_select_font_face(cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
        cairo_set_font_size(cr, 13.0);
        cairo_move_to(cr, c * options_.panel_width + 8.0, r * options_.panel_height + 18.0);
        cairo_show_text(cr, text);
      }
      cairo_restore(cr);
    }
  }
}

Status write_cairo_png(void* cairo_surface, const std::string& path) {
  std::string png;
  const cairo_status_t status = cairo_surface_write_to_png_stream(static_cast<cairo_surface_t*>(cairo_surface), append_bytes, &png);
  if (status != CAIRO_STATUS_SUCCESS) return error_at(path, std::string("cannot encode PNG (") + cairo_status_to_string(status) + ")");
  return write_file_atomically(path, png);
}

Status Figure::write_png(const std::string& path) const {
  cairo_surface_t* surface = cairo_image_surface_create(CAIRO_FORMAT_RGB24, width(), height());
  cairo_t* cr = cairo_create(surface);
  draw(cr);
  const Status written = write_cairo_png(surface, path);
  cairo_destroy(cr);
  cairo_surface_destroy(surface);
  return written;
}

}  // namespace decouple

namespace decouple {

namespace {

// `text` as one word for /bin/sh, whatever it holds: single-quoted, with each ' written '\''.
std::string shell_quoted(const std::string& text) {
  std::string out = "'";
  for (const char c : text) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

bool ends_with(const std::string& s, const std::string& tail) {
  return s.size() >= tail.size() && s.compare(s.size() - tail.size(), tail.size(), tail) == 0;
}

}  // namespace

Status write_video(const std::vector<const Clip*>& clips, const RenderOptions& options, const std::string& path) {
  if (clips.empty()) return error_at("render", "no clips");
  const bool gif = ends_with(path, ".gif");
  if (!gif && !ends_with(path, ".mp4")) return error_at(path, "a video's name must end in .mp4 (H.264) or .gif, the two formats written");
  if (std::system("command -v ffmpeg > /dev/null 2>&1") != 0) return error_at("render", "--video needs ffmpeg (apt-get install ffmpeg)");
  std::vector<GlobalPoses> poses;
  int frames = 0;
  for (const Clip* c : clips) {
    poses.push_back(forward_kinematics(*c));
    frames = std::max(frames, c->num_frames);
  }
  Result<Figure> first = Figure::make_from_poses(clips, poses, {0}, options);
  if (!first) return first.status();
  const int w = first.value().width(), h = first.value().height();
  // Encoded beside the target and renamed into place; the container is named with -f since the
  // temporary name has no extension (it ends in the process id, for remove_stale_temporaries).
  remove_stale_temporaries(std::filesystem::path(path).parent_path().string());
  const std::string temp = temporary_path_for(path);
  char fps[32];
  std::snprintf(fps, sizeof fps, "%.6f", clips.front()->frame_rate());
  // Raw frames on ffmpeg's stdin; libx264 wants even sizes, which the panels' defaults are.
  const std::string command = "ffmpeg -y -loglevel error -f rawvideo -pixel_format bgra -video_size " + std::to_string(w) + "x" +
                              std::to_string(h) + " -framerate " + fps + " -i - " +
                              (gif ? std::string("-vf \"split[a][b];[a]palettegen[p];[b][p]paletteuse\" -f gif ")
                                   : std::string("-pix_fmt yuv420p -c:v libx264 -f mp4 ")) +
                              shell_quoted(temp);
  FILE* pipe = ::popen(command.c_str(), "w");
  if (!pipe) return error_at(path, "cannot start ffmpeg");
  cairo_surface_t* surface = cairo_image_surface_create(CAIRO_FORMAT_ARGB32, w, h);
  bool ok = true;
  for (int f = 0; f < frames && ok; ++f) {
    const Figure frame = first.value().reframed(poses, {f});
    cairo_t* cr = cairo_create(surface);
    frame.draw(cr);
    cairo_destroy(cr);
    cairo_surface_flush(surface);
    const unsigned char* data = cairo_image_surface_get_data(surface);
    const int stride = cairo_image_surface_get_stride(surface);
    for (int y = 0; y < h && ok; ++y) ok = std::fwrite(data + y * stride, 4, w, pipe) == static_cast<std::size_t>(w);
  }
  cairo_surface_destroy(surface);
  const int status = ::pclose(pipe);
  if (!ok || status != 0) {
    std::remove(temp.c_str());
    return error_at(path, "ffmpeg failed to encode the video");
  }
  if (std::rename(temp.c_str(), path.c_str()) != 0) {
    std::remove(temp.c_str());
    return error_at(path, "cannot rename the encoded video into place");
  }
  return Status::success();
}

}  // namespace decouple
