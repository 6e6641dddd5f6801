#include "render/activity_map.h"

#include "core/text.h"
#include "render/renderer.h"

#include <cairo.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace decouple {
namespace {

void text_at(cairo_t* cr, double x, double y, const std::string& text, double size, bool right_aligned = false, bool centred = false) {
  cairo_set_font_size(cr, size);
  cairo_text_extents_t e;
  cairo_text_extents(cr, text.c_str(), &e);
  cairo_move_to(cr, right_aligned ? x - e.x_advance : centred ? x - e.x_advance / 2 : x, y);
  cairo_show_text(cr, text.c_str());
}

}  // namespace

void activity_colour(double a, double rgb[3]) {
  // Viridis at eight stops: perceptually even and readable in grey scale and by most colour-blind
  // readers, unlike a rainbow.
  static constexpr double kStops[][3] = {{0.267, 0.005, 0.329}, {0.275, 0.194, 0.496}, {0.213, 0.359, 0.552}, {0.153, 0.498, 0.558},
                                         {0.122, 0.633, 0.530}, {0.288, 0.761, 0.432}, {0.626, 0.854, 0.223}, {0.993, 0.906, 0.144}};
  const double x = std::clamp(std::isfinite(a) ? a : 0.0, 0.0, 1.0) * 7.0;
  const int i = std::min(6, static_cast<int>(x));
  const double t = x - i;
  for (int c = 0; c < 3; ++c) rgb[c] = kStops[i][c] + t * (kStops[i + 1][c] - kStops[i][c]);
}

Status write_activity_map(const std::vector<ActivityMapRow>& rows, const std::vector<float>& values, int frames, int stride,
                          double frame_time, const std::string& title, const std::string& path) {
  if (rows.empty() || frames <= 0) return error_at(path, "an activity map needs at least one joint and one frame");
  for (const ActivityMapRow& r : rows)
    if (r.column < 0 || r.column >= stride) return error_at(path, "activity map row " + quoted(r.joint) + " is outside the frame's joints");
  if (values.size() < static_cast<std::size_t>(frames) * stride) return error_at(path, "activity map: fewer values than frames x joints");
  const int row_height = kActivityMapRowHeight, left = kActivityMapLeft, top = kActivityMapTop, bar_width = 18;
  const int plot_width = std::clamp(frames, 480, 1200), plot_height = row_height * static_cast<int>(rows.size());
  const int width = left + plot_width + 90, height = top + plot_height + 52;
  cairo_surface_t* surface = cairo_image_surface_create(CAIRO_FORMAT_RGB24, width, height);
  cairo_t* cr = cairo_create(surface);
  cairo_set_source_rgb(cr, 1, 1, 1);
  cairo_paint(cr);
  cairo_select_font_face(cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);

  // The cells: each pixel column the mean A of the frames it covers.
  for (int x = 0; x < plot_width; ++x) {
    const int f0 = static_cast<int>(static_cast<long>(x) * frames / plot_width);
    const int f1 = std::max(f0 + 1, static_cast<int>(static_cast<long>(x + 1) * frames / plot_width));
    for (std::size_t r = 0; r < rows.size(); ++r) {
      double sum = 0;
      for (int f = f0; f < f1; ++f) sum += values[static_cast<std::size_t>(f) * stride + rows[r].column];
      double rgb[3];
      activity_colour(sum / (f1 - f0), rgb);
      cairo_set_source_rgb(cr, rgb[0], rgb[1], rgb[2]);
      cairo_rectangle(cr, left + x, top + static_cast<double>(r) * row_height, 1, row_height);
      cairo_fill(cr);
    }
  }
  // Joint labels, and each body part's band with its name and a separating line.
  cairo_set_source_rgb(cr, 0.1, 0.1, 0.1);
  for (std::size_t r = 0; r < rows.size(); ++r) text_at(cr, left - 6, top + (r + 1.0) * row_height - 2.5, rows[r].joint, 9, true);
  for (std::size_t r = 0; r < rows.size();) {
    std::size_t end = r;
    while (end < rows.size() && rows[end].group == rows[r].group) ++end;
    text_at(cr, 8, top + (r + end) * row_height / 2.0 + 4, rows[r].group, 11);
    cairo_set_source_rgb(cr, 1, 1, 1);
    cairo_set_line_width(cr, 1.5);
    cairo_move_to(cr, left, top + static_cast<double>(r) * row_height);
    cairo_line_to(cr, left + plot_width, top + static_cast<double>(r) * row_height);
    cairo_stroke(cr);
    cairo_set_source_rgb(cr, 0.1, 0.1, 0.1);
    r = end;
  }
  // Time axis: ticks at a round step giving 5 to 12 labels.
  const double duration = frames * frame_time;
  double step = 0.1;
  for (double s : {0.1, 0.2, 0.5, 1.0, 2.0, 5.0, 10.0, 20.0, 30.0, 60.0, 120.0, 300.0, 600.0})
    if (duration / s <= 12) {
      step = s;
      break;
    }
  cairo_set_line_width(cr, 1);
  for (int k = 0; k * step <= duration + 1e-9; ++k) {
    const double x = left + k * step / duration * plot_width;
    cairo_move_to(cr, x, top + plot_height);
    cairo_line_to(cr, x, top + plot_height + 5);
    cairo_stroke(cr);
    text_at(cr, x, top + plot_height + 17, number_text(k * step, 4), 10, false, true);
  }
  text_at(cr, left + plot_width / 2.0, top + plot_height + 36, "time (s)", 11, false, true);
  text_at(cr, left, 26, title, 13);
  // Colour bar.
  const int bar_x = left + plot_width + 22;
  for (int y = 0; y < plot_height; ++y) {
    double rgb[3];
    activity_colour(1.0 - static_cast<double>(y) / std::max(1, plot_height - 1), rgb);
    cairo_set_source_rgb(cr, rgb[0], rgb[1], rgb[2]);
    cairo_rectangle(cr, bar_x, top + y, bar_width, 1);
    cairo_fill(cr);
  }
  cairo_set_source_rgb(cr, 0.1, 0.1, 0.1);
  for (double a : {0.0, 0.5, 1.0}) text_at(cr, bar_x + bar_width + 4, top + (1.0 - a) * (plot_height - 1) + 4, number_text(a, 2), 10);
  text_at(cr, bar_x + bar_width / 2.0, top - 6, "A", 11, false, true);

  const Status written = write_cairo_png(surface, path);
  cairo_destroy(cr);
  cairo_surface_destroy(surface);
  return written;
}

}  // namespace decouple
