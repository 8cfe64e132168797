#include "visgrasp/camera/camera.hpp"

#include <gtest/gtest.h>

#include "test_support.hpp"

#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <random>

#include "visgrasp/core/error.hpp"

namespace visgrasp::camera {
namespace {

// OpenCV's model has no skew (cv::projectPoints ignores K(0, 1)): compare without it.
Camera DistortedCamera(double skew = 0) {
  Camera c;
  c.width = 640;
  c.height = 480;
  c.K << 520.5, skew, 318.2, 0, 523.1, 241.9, 0, 0, 1;
  c.distortion << -0.28, 0.09, 0.0012, -0.0007, -0.012;
  c.T_world_cam = LookAt({0.4, -0.2, 0.3}, {0.0, 0.02, 0.05});
  return c;
}

std::vector<Eigen::Vector3d> PointsInView(const Camera& c, int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-0.06, 0.06);
  std::vector<Eigen::Vector3d> pts;
  for (int i = 0; i < n; ++i) pts.emplace_back(u(rng), 0.02 + u(rng), 0.05 + u(rng));
  (void)c;
  return pts;
}

TEST(Camera, ProjectionEqualsOpenCvProjectPointsWithDistortion) {
  const Camera c = DistortedCamera();
  const auto pts = PointsInView(c, 200, 1);
  const Pose T_cam_world = c.T_world_cam.Inverse();
  const Eigen::Matrix3d R = T_cam_world.rotation.toRotationMatrix();
  cv::Mat R_cv(3, 3, CV_64F), rvec, tvec(3, 1, CV_64F), K(3, 3, CV_64F), dist(1, 5, CV_64F);
  for (int i = 0; i < 3; ++i) {
    tvec.at<double>(i) = T_cam_world.translation[i];
    for (int j = 0; j < 3; ++j) {
      R_cv.at<double>(i, j) = R(i, j);
      K.at<double>(i, j) = c.K(i, j);
    }
  }
  for (int i = 0; i < 5; ++i) dist.at<double>(i) = c.distortion[i];
  cv::Rodrigues(R_cv, rvec);
  std::vector<cv::Point3d> object;
  for (const auto& p : pts) object.emplace_back(p.x(), p.y(), p.z());
  std::vector<cv::Point2d> image;
  cv::projectPoints(object, rvec, tvec, K, dist, image);
  double worst = 0;
  for (size_t i = 0; i < pts.size(); ++i) {
    Eigen::Vector2d uv;
    ASSERT_TRUE(c.Project(pts[i], &uv));
    worst = std::max(worst, (uv - Eigen::Vector2d(image[i].x, image[i].y)).norm());
  }
  // OpenCV goes through a Rodrigues vector and back: a few ulps of the rotation.
  EXPECT_LT(worst, 1e-9) << "worst pixel difference to cv::projectPoints";
}

TEST(Camera, ProjectionJacobianEqualsCentralDifferences) {
  const Camera c = DistortedCamera(0.7);
  for (const auto& p : PointsInView(c, 20, 2)) {
    Eigen::Vector2d uv;
    Eigen::Matrix<double, 2, 3> J;
    ASSERT_TRUE(c.Project(p, &uv, &J));
    const double h = 1e-6;
    for (int k = 0; k < 3; ++k) {
      Eigen::Vector3d dp = Eigen::Vector3d::Zero();
      dp[k] = h;
      Eigen::Vector2d a, b;
      c.Project(p + dp, &a);
      c.Project(p - dp, &b);
      const Eigen::Vector2d fd = (a - b) / (2 * h);
      // Central differences are exact to O(h^2) ~ 1e-12 relative, plus rounding ~ 1e-10/h.
      EXPECT_LT((J.col(k) - fd).norm(), 1e-6 * std::max(1.0, fd.norm())) << "column " << k;
    }
  }
}

TEST(Camera, BackProjectionInvertsProjection) {
  const Camera c = DistortedCamera(0.7);
  for (const auto& p : PointsInView(c, 100, 3)) {
    Eigen::Vector2d uv;
    ASSERT_TRUE(c.Project(p, &uv));
    const Ray ray = c.BackProject(uv);
    EXPECT_NEAR(ray.direction.norm(), 1.0, 1e-15);
    // The point lies on the ray: distance from the line below a nanometre.
    const Eigen::Vector3d v = p - ray.origin;
    EXPECT_LT((v - v.dot(ray.direction) * ray.direction).norm(), 1e-9);
    EXPECT_GT(v.dot(ray.direction), 0);
    // And re-projecting a point on the ray gives the same pixel.
    Eigen::Vector2d uv2;
    ASSERT_TRUE(c.Project(ray.origin + 0.3 * ray.direction, &uv2));
    EXPECT_LT((uv2 - uv).norm(), 1e-9);
  }
}

TEST(Camera, PointsBehindTheCameraDoNotProject) {
  const Camera c = DistortedCamera();
  const Eigen::Vector3d behind = c.Centre() - (Eigen::Vector3d(0.0, 0.02, 0.05) - c.Centre());
  Eigen::Vector2d uv(-1, -1);
  EXPECT_FALSE(c.Project(behind, &uv));
}

TEST(Camera, LookAtPutsTheTargetAtThePrincipalPointWithUpOnTop) {
  Camera c;
  c.width = 640;
  c.height = 480;
  c.K << 500, 0, 319.5, 0, 500, 239.5, 0, 0, 1;
  c.T_world_cam = LookAt({0.5, 0, 0.2}, {0, 0, 0.1});
  Eigen::Vector2d uv, up;
  ASSERT_TRUE(c.Project({0, 0, 0.1}, &uv));
  EXPECT_NEAR(uv.x(), 319.5, 1e-9);
  EXPECT_NEAR(uv.y(), 239.5, 1e-9);
  ASSERT_TRUE(c.Project({0, 0, 0.15}, &up));
  EXPECT_LT(up.y(), uv.y());  // world up is image up (smaller v)
  EXPECT_NEAR(up.x(), uv.x(), 1e-9);
}

TEST(Camera, ValidateRejectsNonPositiveFocalLength) {
  Camera c = DistortedCamera();
  c.K(1, 1) = 0;
  VISGRASP_EXPECT_THROW_MESSAGE(ValidateCamera(c, "calib.yaml", "views[0]"),
                                "calib.yaml: views[0].K.fy = 0: focal length must be > 0 pixels");
}

}  // namespace
}  // namespace visgrasp::camera
