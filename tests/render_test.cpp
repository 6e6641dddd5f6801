// Pictures: a known pose lands on the expected pixels, and the PNG has the joints drawn there.

#include "render/activity_map.h"
#include "render/renderer.h"
#include "synth/actor.h"
#include "test_support.h"

#include <gtest/gtest.h>

#include <cairo.h>

namespace decouple {
namespace {

// The CMU-layout actor in its rest pose (arms out), hips at (100, h, -40).
Clip rest_clip() {
  Clip c = Clip::make(synth::make_cmu_skeleton(synth::ActorShape{}), 1, 1.0 / 60);
  c.set_local_translation(0, 0, Eigen::Vector3d(100, 95, -40));
  return c;
}

TEST(Render, KnownPoseLandsOnExpectedPixels) {
  const Clip c = rest_clip();
  RenderOptions o;
  o.azimuth_deg = 0.0;  // straight from the front: x right, y up
  o.elevation_deg = 0.0;
  o.panel_width = 300;
  o.panel_height = 400;
  Result<Figure> f = Figure::make({&c, &c}, {0}, o);
  ASSERT_TRUE(f.ok()) << f.message();
  EXPECT_EQ(f.value().width(), 600);
  EXPECT_EQ(f.value().height(), 400);
  // The lowest point is on the floor line (88% down the panel); the tallest clip fills 78% of it.
  // World positions of the rest pose by hand: each joint at its parent plus its OFFSET.
  const Skeleton& s = c.skeleton;
  std::vector<Eigen::Vector3d> p(s.size());
  double lo = 1e9, hi = -1e9;
  for (int j = 0; j < s.size(); ++j) {
    const int parent = s.joints[j].parent;
    p[j] = parent < 0 ? c.root_position(0) : Eigen::Vector3d(p[parent] + s.joints[j].offset);
    for (const Eigen::Vector3d& point : {p[j], s.joints[j].end_site ? Eigen::Vector3d(p[j] + *s.joints[j].end_site) : p[j]}) {
      lo = std::min(lo, point.y());
      hi = std::max(hi, point.y());
    }
  }
  const double scale = 0.78 * 400 / (hi - lo);
  for (int column : {0, 1})
    for (int j : {0, s.find("Head"), s.find("LeftHand"), s.find("RightFoot")}) {
      const Eigen::Vector2d want(column * 300 + 150 + scale * (p[j].x() - p[0].x()), 0.88 * 400 - scale * (p[j].y() - lo));
      const Eigen::Vector2d got = f.value().joint_pixel(column, 0, j);
      EXPECT_NEAR(got.x(), want.x(), 1.0) << s.joints[j].name;
      EXPECT_NEAR(got.y(), want.y(), 1.0) << s.joints[j].name;
    }
  // The left hand is to the right of the hips in a front view (the actor's left is +X), the head above.
  EXPECT_GT(f.value().joint_pixel(0, 0, s.find("LeftHand")).x(), f.value().joint_pixel(0, 0, 0).x() + 50);
  EXPECT_LT(f.value().joint_pixel(0, 0, s.find("Head")).y(), f.value().joint_pixel(0, 0, 0).y() - 50);
}

TEST(Render, PngShowsJointsWhereTheyProject) {
  const Clip c = rest_clip();
  RenderOptions o;
  o.show_labels = false;
  Result<Figure> f = Figure::make({&c}, {0}, o);
  ASSERT_TRUE(f.ok());
  const std::string path = testing::temp_path("rest.png");
  ASSERT_TRUE(f.value().write_png(path).ok());
  cairo_surface_t* img = cairo_image_surface_create_from_png(path.c_str());
  ASSERT_EQ(cairo_surface_status(img), CAIRO_STATUS_SUCCESS);
  EXPECT_EQ(cairo_image_surface_get_width(img), o.panel_width);
  const unsigned char* data = cairo_image_surface_get_data(img);
  const int stride = cairo_image_surface_get_stride(img);
  auto dark = [&](const Eigen::Vector2d& at) {
    const int x = static_cast<int>(std::lround(at.x())), y = static_cast<int>(std::lround(at.y()));
    const unsigned char* px = data + y * stride + 4 * x;  // BGRX
    return px[0] < 80 && px[1] < 80 && px[2] < 80;
  };
  for (int j = 0; j < c.num_joints(); ++j) EXPECT_TRUE(dark(f.value().joint_pixel(0, 0, j))) << c.skeleton.joints[j].name;
  EXPECT_FALSE(dark(Eigen::Vector2d(5, 5)));  // the background is white
  cairo_surface_destroy(img);
  EXPECT_FALSE(f.value().write_png("/nonexistent-dir/x.png").ok());
}

TEST(Render, TheActivityMapColoursEachJointByItsActivity) {
  // Two joints over 600 frames: the first fully active for the first half only, the second at 0.5.
  const int frames = 600, stride = 3;
  std::vector<float> a(frames * stride, 0.0f);
  for (int f = 0; f < frames; ++f) {
    a[f * stride + 2] = f < 300 ? 1.0f : 0.0f;
    a[f * stride + 1] = 0.5f;
  }
  const std::string path = testing::temp_path("activity.png");
  ASSERT_TRUE(write_activity_map({{"left arm", "LeftArm", 2}, {"head", "Head", 1}}, a, frames, stride, 1.0 / 60, "test", path).ok());
  cairo_surface_t* img = cairo_image_surface_create_from_png(path.c_str());
  ASSERT_EQ(cairo_surface_status(img), CAIRO_STATUS_SUCCESS);
  const unsigned char* data = cairo_image_surface_get_data(img);
  const int stride_bytes = cairo_image_surface_get_stride(img);
  auto colour_at = [&](int column, int row) -> Eigen::Vector3d {
    const unsigned char* px = data + (kActivityMapTop + row * kActivityMapRowHeight + 6) * stride_bytes + 4 * (kActivityMapLeft + column);
    return Eigen::Vector3d(px[2] / 255.0, px[1] / 255.0, px[0] / 255.0);  // BGRX
  };
  auto expected = [](double activity) {
    double rgb[3];
    activity_colour(activity, rgb);
    return Eigen::Vector3d(rgb[0], rgb[1], rgb[2]);
  };
  EXPECT_LT((colour_at(100, 0) - expected(1.0)).norm(), 0.01);
  EXPECT_LT((colour_at(450, 0) - expected(0.0)).norm(), 0.01);
  EXPECT_LT((colour_at(450, 1) - expected(0.5)).norm(), 0.01);
  EXPECT_GT((expected(1.0) - expected(0.0)).norm(), 0.5);  // the map tells them apart
  cairo_surface_destroy(img);
  EXPECT_FALSE(write_activity_map({}, a, frames, stride, 1.0 / 60, "none", path).ok());
  const Status outside = write_activity_map({{"x", "X", 3}}, a, frames, stride, 1.0 / 60, "bad", path);
  ASSERT_FALSE(outside.ok());
  EXPECT_NE(outside.message().find("activity map row 'X' is outside the frame's joints"), std::string::npos) << outside.message();
}

TEST(Render, BadOptionsAreErrors) {
  const Clip c = rest_clip();
  RenderOptions o;
  o.panel_width = 5;
  EXPECT_FALSE(Figure::make({&c}, {0}, o).ok());
  EXPECT_FALSE(Figure::make({}, {0}, RenderOptions{}).ok());
  EXPECT_FALSE(Figure::make({&c}, {}, RenderOptions{}).ok());
}

}  // namespace
}  // namespace decouple
