#include "visgrasp/scene/cameras.hpp"

#include <cmath>
#include <random>

#include "visgrasp/core/error.hpp"
#include "visgrasp/core/image.hpp"

namespace visgrasp::scene {

void CameraRigOptions::Validate() const {
  core::Validator v("CameraRigOptions");
  v.Require(views >= 1, "views", views, "must be >= 1")
      .Require(views <= 1000, "views", views, "must be <= 1000")
      .Require(width > 0 && width <= 16384, "width", width, "must be in [1, 16384] pixels")
      .Require(height > 0 && height <= 16384, "height", height, "must be in [1, 16384] pixels")
      .Require(hfov_deg > 1 && hfov_deg < 170, "hfov_deg", hfov_deg, "must be in (1, 170) degrees")
      .Require(distance >= 0 && std::isfinite(distance), "distance", distance,
               "must be >= 0 m (0 = automatic)")
      .Require(elevation_min_deg >= -89 && elevation_min_deg <= elevation_max_deg,
               "elevation_min_deg", elevation_min_deg, "must be in [-89, elevation_max_deg]")
      .Require(elevation_max_deg <= 89, "elevation_max_deg", elevation_max_deg,
               "must be <= 89 degrees (a camera straight above has no defined up)")
      .Require(azimuth_range_deg > 0 && azimuth_range_deg <= 360, "azimuth_range_deg",
               azimuth_range_deg, "must be in (0, 360] degrees")
      .Require(jitter >= 0 && jitter <= 0.2, "jitter", jitter, "must be in [0, 0.2]");
  v.Throw();
  // What ReadImage reads back, and bounded work: rendering costs about 0.45 us a pixel here
  // (docs/cli.md, "How long each command takes").
  const double pixels = static_cast<double>(width) * height;
  v.Require(pixels <= core::kMaxImagePixels, "width", width,
            "times height " + core::ToText(height) + " must be at most " +
                core::ToText(core::kMaxImagePixels) + " pixels (the largest image ReadImage reads)")
      .Require(pixels * views <= kMaxRenderPixels, "views", views,
               "times " + core::ToText(width) + " x " + core::ToText(height) +
                   " pixels must be at most " + core::ToText(kMaxRenderPixels) +
                   " pixels in all (bounded work: about 2 minutes)");
  v.Throw();
}

std::vector<camera::Camera> MakeEyeInHandCameras(const mesh::TriangleMesh& object,
                                                 const CameraRigOptions& o) {
  o.Validate();
  if (object.empty()) core::ThrowInvalid("", "object", "empty", "the object mesh has no triangles");
  const mesh::Box box = mesh::BoundingBox(object);
  const Eigen::Vector3d target = box.Centre();
  double radius = 0;
  for (const auto& v : object.vertices) radius = std::max(radius, (v - target).norm());

  const double fx = camera::FocalFromHorizontalFov(o.width, o.hfov_deg * M_PI / 180);
  const double half_v = std::atan(0.5 * o.height / fx);
  const double half_h = std::atan(0.5 * o.width / fx);
  const double fit = radius / std::sin(std::min(half_v, half_h));
  const double distance = o.distance > 0 ? o.distance : 1.2 * fit;

  std::mt19937_64 rng(o.seed);
  std::normal_distribution<double> gauss(0.0, 1.0);
  const double full = o.azimuth_range_deg >= 360;
  std::vector<camera::Camera> cameras;
  cameras.reserve(o.views);
  for (int i = 0; i < o.views; ++i) {
    const double t = o.views == 1 ? 0.5 : static_cast<double>(i) / (o.views - 1);
    double elevation =
        (o.elevation_min_deg + (o.elevation_max_deg - o.elevation_min_deg) * t) * M_PI / 180;
    double azimuth;
    if (full) {
      azimuth = (o.azimuth_start_deg + 360.0 * i / o.views) * M_PI / 180;
    } else {
      azimuth =
          (o.azimuth_start_deg - 0.5 * o.azimuth_range_deg + o.azimuth_range_deg * t) * M_PI / 180;
    }
    elevation += o.jitter * gauss(rng);
    azimuth += o.jitter * gauss(rng);
    const double d = distance * (1 + o.jitter * gauss(rng));
    const Eigen::Vector3d aim =
        target + o.jitter * radius * Eigen::Vector3d(gauss(rng), gauss(rng), gauss(rng));
    const Eigen::Vector3d eye =
        target + d * Eigen::Vector3d(std::cos(elevation) * std::cos(azimuth),
                                     std::cos(elevation) * std::sin(azimuth), std::sin(elevation));
    camera::Camera cam;
    cam.width = o.width;
    cam.height = o.height;
    cam.K << fx, 0, 0.5 * (o.width - 1), 0, fx, 0.5 * (o.height - 1), 0, 0, 1;
    cam.T_world_cam = camera::LookAt(eye, aim);
    cameras.push_back(cam);
  }
  return cameras;
}

}  // namespace visgrasp::scene
