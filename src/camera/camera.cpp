#include "visgrasp/camera/camera.hpp"

#include <cmath>

#include "visgrasp/core/error.hpp"

namespace visgrasp::camera {

Pose Pose::Inverse() const {
  Pose inv;
  inv.rotation = rotation.conjugate();
  inv.translation = -(inv.rotation * translation);
  return inv;
}

Eigen::Isometry3d Pose::Isometry() const {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = rotation.toRotationMatrix();
  T.translation() = translation;
  return T;
}

Pose Pose::FromIsometry(const Eigen::Isometry3d& T) { return FromRt(T.linear(), T.translation()); }

Pose Pose::FromRt(const Eigen::Matrix3d& R, const Eigen::Vector3d& t) {
  // Nearest rotation (polar decomposition) so that slightly non-orthonormal input is accepted.
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(R, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d Rn = svd.matrixU() * svd.matrixV().transpose();
  if (Rn.determinant() < 0) {
    Eigen::Matrix3d U = svd.matrixU();
    U.col(2) *= -1;
    Rn = U * svd.matrixV().transpose();
  }
  Pose pose;
  pose.rotation = Eigen::Quaterniond(Rn).normalized();
  if (pose.rotation.w() < 0) pose.rotation.coeffs() *= -1;
  pose.translation = t;
  return pose;
}

Eigen::Vector2d Camera::DistortAndScale(const Eigen::Vector2d& xy) const {
  const double x = xy.x(), y = xy.y();
  const double k1 = distortion[0], k2 = distortion[1], p1 = distortion[2], p2 = distortion[3],
               k3 = distortion[4];
  const double r2 = x * x + y * y;
  const double radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3));
  const double xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x);
  const double yd = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y;
  return {K(0, 0) * xd + K(0, 1) * yd + K(0, 2), K(1, 1) * yd + K(1, 2)};
}

namespace {

// d(xd, yd)/d(x, y) of the OpenCV distortion model.
Eigen::Matrix2d DistortionJacobian(const Eigen::Matrix<double, 5, 1>& d, double x, double y) {
  const double k1 = d[0], k2 = d[1], p1 = d[2], p2 = d[3], k3 = d[4];
  const double r2 = x * x + y * y;
  const double radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3));
  const double dradial_dr2 = k1 + r2 * (2 * k2 + 3 * k3 * r2);
  Eigen::Matrix2d J;
  J(0, 0) = radial + x * dradial_dr2 * 2 * x + 2 * p1 * y + p2 * 6 * x;
  J(0, 1) = x * dradial_dr2 * 2 * y + 2 * p1 * x + p2 * 2 * y;
  J(1, 0) = y * dradial_dr2 * 2 * x + p1 * 2 * x + 2 * p2 * y;
  J(1, 1) = radial + y * dradial_dr2 * 2 * y + p1 * 6 * y + 2 * p2 * x;
  return J;
}

}  // namespace

bool Camera::Project(const Eigen::Vector3d& p_world, Eigen::Vector2d* uv,
                     Eigen::Matrix<double, 2, 3>* J) const {
  const Eigen::Matrix3d R_cam_world = T_world_cam.rotation.conjugate().toRotationMatrix();
  const Eigen::Vector3d p_cam = R_cam_world * (p_world - T_world_cam.translation);
  if (!(p_cam.z() > 1e-9)) return false;
  const double inv_z = 1.0 / p_cam.z();
  const Eigen::Vector2d xy(p_cam.x() * inv_z, p_cam.y() * inv_z);
  *uv = DistortAndScale(xy);
  if (J != nullptr) {
    Eigen::Matrix<double, 2, 3> dxy_dp;
    dxy_dp << inv_z, 0, -xy.x() * inv_z, 0, inv_z, -xy.y() * inv_z;
    Eigen::Matrix2d dscale;
    dscale << K(0, 0), K(0, 1), 0, K(1, 1);
    const Eigen::Matrix2d dd = HasDistortion() ? DistortionJacobian(distortion, xy.x(), xy.y())
                                               : Eigen::Matrix2d::Identity();
    *J = dscale * dd * dxy_dp * R_cam_world;
  }
  return true;
}

Eigen::Vector2d Camera::Undistort(const Eigen::Vector2d& uv) const {
  // Invert the intrinsics exactly, then the distortion by Gauss-Newton from the undistorted guess.
  const double yd = (uv.y() - K(1, 2)) / K(1, 1);
  const double xd = (uv.x() - K(0, 2) - K(0, 1) * yd) / K(0, 0);
  Eigen::Vector2d target(xd, yd);
  Eigen::Vector2d xy = target;
  if (!HasDistortion()) return xy;
  for (int it = 0; it < 50; ++it) {
    const double x = xy.x(), y = xy.y();
    const double k1 = distortion[0], k2 = distortion[1], p1 = distortion[2], p2 = distortion[3],
                 k3 = distortion[4];
    const double r2 = x * x + y * y;
    const double radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3));
    const Eigen::Vector2d f(x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x) - target.x(),
                            y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y - target.y());
    if (f.squaredNorm() < 1e-30) break;
    const Eigen::Matrix2d Jd = DistortionJacobian(distortion, x, y);
    xy -= Jd.partialPivLu().solve(f);
  }
  return xy;
}

Ray Camera::BackProject(const Eigen::Vector2d& uv) const {
  const Eigen::Vector2d xy = Undistort(uv);
  Ray ray;
  ray.origin = T_world_cam.translation;
  ray.direction = (T_world_cam.rotation * Eigen::Vector3d(xy.x(), xy.y(), 1.0)).normalized();
  return ray;
}

void ValidateCamera(const Camera& c, const std::string& file, const std::string& prefix) {
  core::Validator v(prefix, file);
  v.Require(c.width > 0, "width", c.width, "must be > 0 pixels")
      .Require(c.height > 0, "height", c.height, "must be > 0 pixels")
      .Require(std::isfinite(c.K(0, 0)) && c.K(0, 0) > 0, "K.fx", c.K(0, 0),
               "focal length must be > 0 pixels")
      .Require(std::isfinite(c.K(1, 1)) && c.K(1, 1) > 0, "K.fy", c.K(1, 1),
               "focal length must be > 0 pixels")
      .Require(std::isfinite(c.K(0, 2)) && std::isfinite(c.K(1, 2)) && std::isfinite(c.K(0, 1)),
               "K", "non-finite", "principal point and skew must be finite")
      .Require(c.K(1, 0) == 0 && c.K(2, 0) == 0 && c.K(2, 1) == 0 && c.K(2, 2) == 1, "K",
               "[" + core::ToText(c.K(2, 0)) + " " + core::ToText(c.K(2, 1)) + " " +
                   core::ToText(c.K(2, 2)) + "]",
               "must be upper triangular with last row [0 0 1]")
      .Require(c.distortion.allFinite(), "distortion", "non-finite", "must be finite")
      .Require(std::abs(c.T_world_cam.rotation.norm() - 1.0) < 1e-6, "T_world_cam.rotation_xyzw",
               c.T_world_cam.rotation.norm(), "quaternion must have unit length")
      .Require(c.T_world_cam.translation.allFinite(), "T_world_cam.translation", "non-finite",
               "must be finite");
  v.Throw();
}

Pose LookAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& target,
            const Eigen::Vector3d& up_world) {
  const Eigen::Vector3d z = (target - eye).normalized();
  Eigen::Vector3d x = z.cross(up_world);  // so that y = z x x points along -up
  if (x.norm() < 1e-9) x = z.cross(Eigen::Vector3d::UnitX());
  x.normalize();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Matrix3d R;
  R.col(0) = x;
  R.col(1) = y;
  R.col(2) = z;
  return Pose::FromRt(R, eye);
}

double FocalFromHorizontalFov(int width, double hfov) { return 0.5 * width / std::tan(0.5 * hfov); }

}  // namespace visgrasp::camera
