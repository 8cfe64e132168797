#include "visgrasp/scene/render.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "visgrasp/scene/cameras.hpp"
#include "visgrasp/scene/objects.hpp"

namespace visgrasp::scene {
namespace {

// Analytic area (pixels) of the ellipse a sphere projects to, for a camera without distortion
// or skew: the silhouette cone {X : (X.C)^2 >= |X|^2 (|C|^2 - r^2)} cut by the plane z = 1 is the
// conic M = C C^T - (|C|^2 - r^2) I, of area pi |det M| / det(M_2x2)^(3/2).
double ProjectedSphereArea(const camera::Camera& cam, const Eigen::Vector3d& centre_world,
                           double r) {
  const Eigen::Vector3d C = cam.T_world_cam.Inverse() * centre_world;
  const Eigen::Matrix3d M =
      C * C.transpose() - (C.squaredNorm() - r * r) * Eigen::Matrix3d::Identity();
  const double area_normalised =
      M_PI * std::abs(M.determinant()) / std::pow(M.topLeftCorner<2, 2>().determinant(), 1.5);
  return area_normalised * cam.K(0, 0) * cam.K(1, 1);
}

TEST(Render, SphereMaskAreaMatchesTheProjectedEllipse) {
  const Object sphere = MakeProceduralObject("sphere");
  CameraRigOptions rig;
  rig.views = 8;
  rig.jitter = 0.05;  // off-centre views: real ellipses, not circles
  const auto cams = MakeEyeInHandCameras(sphere.mesh, rig);
  for (size_t i = 0; i < cams.size(); ++i) {
    const core::Image mask = RenderMask(sphere.mesh, cams[i]);
    long pixels = 0;
    for (auto p : mask.pixels) pixels += p == 255 ? 1 : 0;
    const double analytic = ProjectedSphereArea(cams[i], {0, 0, 0.05}, 0.05);
    EXPECT_NEAR(pixels / analytic, 1.0, 0.005)
        << "view " << i << ": " << pixels << " vs " << analytic;
  }
}

TEST(Render, BackFaceCullingGivesTheSameMaskForClosedMeshes) {
  for (const std::string name : {"teddy", "torus", "bottle"}) {
    const Object obj = MakeProceduralObject(name);
    CameraRigOptions rig;
    rig.views = 4;
    for (const auto& cam : MakeEyeInHandCameras(obj.mesh, rig)) {
      const core::Image all = RenderMask(obj.mesh, cam, false);
      const core::Image culled = RenderMask(obj.mesh, cam, true);
      long differ = 0, area = 0;
      for (size_t i = 0; i < all.pixels.size(); ++i) {
        differ += all.pixels[i] != culled.pixels[i];
        area += all.pixels[i] != 0;
      }
      // Only pixel centres exactly on a silhouette edge may differ.
      EXPECT_LE(differ, area / 10000 + 2) << name;
    }
  }
}

TEST(Render, CamerasSurroundTheObjectAndSeeAllOfIt) {
  const Object teddy = MakeProceduralObject("teddy");
  CameraRigOptions rig;
  const auto cams = MakeEyeInHandCameras(teddy.mesh, rig);
  ASSERT_EQ(cams.size(), 13u);
  const Eigen::Vector3d centre = mesh::BoundingBox(teddy.mesh).Centre();
  Eigen::Vector3d mean_dir = Eigen::Vector3d::Zero();
  for (const auto& cam : cams) {
    EXPECT_EQ(cam.width, 640);
    EXPECT_EQ(cam.height, 480);
    // About 60 degrees horizontal field of view.
    EXPECT_NEAR(2 * std::atan(320.0 / cam.K(0, 0)) * 180 / M_PI, 60.0, 1e-9);
    EXPECT_GT(cam.Centre().z(), 0);  // above the table
    mean_dir += (cam.Centre() - centre).normalized();
    // The whole object is in the frame, not touching the border.
    const core::Image mask = RenderMask(teddy.mesh, cam);
    for (int v = 0; v < 480; ++v) {
      EXPECT_EQ(mask.at(0, v), 0);
      EXPECT_EQ(mask.at(639, v), 0);
    }
    for (int u = 0; u < 640; ++u) {
      EXPECT_EQ(mask.at(u, 0), 0);
      EXPECT_EQ(mask.at(u, 479), 0);
    }
  }
  // Surrounding: the mean horizontal viewing direction nearly cancels.
  EXPECT_LT(mean_dir.head<2>().norm() / cams.size(), 0.15);
}

TEST(Render, SameSeedSameCamerasOtherSeedOtherCameras) {
  const Object box = MakeProceduralObject("box");
  CameraRigOptions rig;
  const auto a = MakeEyeInHandCameras(box.mesh, rig);
  const auto b = MakeEyeInHandCameras(box.mesh, rig);
  rig.seed = 2;
  const auto c = MakeEyeInHandCameras(box.mesh, rig);
  EXPECT_EQ(a[5].T_world_cam.translation, b[5].T_world_cam.translation);
  EXPECT_NE(a[5].T_world_cam.translation, c[5].T_world_cam.translation);
}

TEST(Render, ShadedImageObjectIsBrightWhereTheMaskIs) {
  const Object bottle = MakeProceduralObject("bottle");
  CameraRigOptions rig;
  rig.views = 1;
  const auto cams = MakeEyeInHandCameras(bottle.mesh, rig);
  const core::Image mask = RenderMask(bottle.mesh, cams[0]);
  const core::Image img = RenderShaded(bottle.mesh, cams[0]);
  ASSERT_EQ(img.channels, 3);
  long agree = 0, total = 0;
  for (int v = 0; v < img.height; ++v) {
    for (int u = 0; u < img.width; ++u) {
      const bool object = mask.at(u, v) == 255;
      const bool bright = img.at(u, v, 0) > 40;  // background is 18, lit object >= 54
      agree += object == bright ? 1 : 0;
      ++total;
    }
  }
  EXPECT_EQ(agree, total);
}

TEST(Render, RenderViewsNamesViewsAndSetsTheTable) {
  const Object sphere = MakeProceduralObject("sphere");
  CameraRigOptions rig;
  rig.views = 3;
  const camera::ViewSet set = RenderViews(sphere.mesh, MakeEyeInHandCameras(sphere.mesh, rig));
  ASSERT_EQ(set.size(), 3u);
  EXPECT_EQ(set.views[2].name, "view_002");
  ASSERT_TRUE(set.support_plane.has_value());
  EXPECT_EQ(*set.support_plane, Eigen::Vector4d(0, 0, 1, 0));
  EXPECT_FALSE(set.views[0].mask.empty());
  EXPECT_FALSE(set.views[0].image.empty());
}

}  // namespace
}  // namespace visgrasp::scene
