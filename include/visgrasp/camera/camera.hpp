// Calibrated pinhole cameras (OpenCV model: fx, fy, cx, cy, skew, k1 k2 p1 p2 k3) with their
// pose in the world: projection with its Jacobian, and back-projection of pixels to rays.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <string>

namespace visgrasp::camera {

/// \brief A rigid transform stored as a unit quaternion and a translation, so that poses read
/// from files ([x, y, z, w] quaternions) round-trip bit for bit.
/// `T_a_b * p_b` maps coordinates in frame b to frame a.
struct Pose {
  Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();

  Eigen::Vector3d operator*(const Eigen::Vector3d& p) const { return rotation * p + translation; }
  Pose Inverse() const;
  Eigen::Isometry3d Isometry() const;
  static Pose FromIsometry(const Eigen::Isometry3d& T);
  /// From a rotation matrix (orthonormalised first) and a translation.
  static Pose FromRt(const Eigen::Matrix3d& R, const Eigen::Vector3d& t);
};

/// A ray in the world frame: origin + s * direction, s >= 0, direction of unit length.
struct Ray {
  Eigen::Vector3d origin;
  Eigen::Vector3d direction;
};

/// \brief A calibrated camera. Optical frame: x right, y down, z forward; pixel centres at
/// integer coordinates, (0, 0) the centre of the top-left pixel.
struct Camera {
  int width = 0;   ///< pixels
  int height = 0;  ///< pixels
  /// Intrinsics [fx s cx; 0 fy cy; 0 0 1], pixels.
  Eigen::Matrix3d K = Eigen::Matrix3d::Identity();
  /// OpenCV distortion k1, k2, p1, p2, k3 (dimensionless).
  Eigen::Matrix<double, 5, 1> distortion = Eigen::Matrix<double, 5, 1>::Zero();
  /// Camera-to-world pose: p_world = T_world_cam * p_cam.
  Pose T_world_cam;

  /// \brief Projects a world point to pixels. Returns false (and leaves `uv` unset) when the
  /// point is not in front of the camera (z_cam <= 1e-9 m). When `J` is given it receives
  /// d(u, v)/d(p_world), 2 x 3, pixels per metre.
  bool Project(const Eigen::Vector3d& p_world, Eigen::Vector2d* uv,
               Eigen::Matrix<double, 2, 3>* J = nullptr) const;
  /// Applies distortion and intrinsics to a normalised image point (x, y) = (X/Z, Y/Z).
  Eigen::Vector2d DistortAndScale(const Eigen::Vector2d& xy) const;
  /// Inverse of DistortAndScale, by Gauss-Newton (converges to 1e-14 on calibrations
  /// of real lenses inside the image).
  Eigen::Vector2d Undistort(const Eigen::Vector2d& uv) const;
  /// The world ray through pixel (u, v), starting at the camera centre.
  Ray BackProject(const Eigen::Vector2d& uv) const;
  /// The camera centre in the world frame.
  Eigen::Vector3d Centre() const { return T_world_cam.translation; }
  bool HasDistortion() const { return !distortion.isZero(0.0); }
};

/// \brief Checks a camera for the degenerate calibrations a user can supply: non-positive or
/// non-finite focal length, K not upper-triangular with K(2,2) = 1, image size <= 0, a
/// quaternion that is not unit length. Throws core::Error naming `file` and `field_prefix`.
void ValidateCamera(const Camera& camera, const std::string& file, const std::string& field_prefix);

/// A camera at `eye` looking at `target`, with the image's "up" (−y) as close as possible to
/// `up_world`.
Pose LookAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& target,
            const Eigen::Vector3d& up_world = Eigen::Vector3d::UnitZ());

/// fx for an image `width` pixels wide with horizontal field of view `hfov` radians.
double FocalFromHorizontalFov(int width, double hfov);

}  // namespace visgrasp::camera
