// Eye-in-hand camera poses for synthetic scenes: n views on a spherical cap around the object,
// each looking at it, like a webcam carried by a robot arm.
#pragma once

#include <cstdint>
#include <vector>

#include "visgrasp/camera/camera.hpp"
#include "visgrasp/mesh/mesh.hpp"

namespace visgrasp::scene {

/// A rendered view set holds at most this many pixels over all its views (rendering and writing
/// cost about 0.45 us a pixel on our machine: about 2 minutes at the bound).
inline constexpr double kMaxRenderPixels = 2.5e8;

struct CameraRigOptions {
  int views = 13;
  int width = 640;       ///< pixels
  int height = 480;      ///< pixels
  double hfov_deg = 60;  ///< horizontal field of view
  double distance = 0;   ///< m from the target; 0 = fit the object in the frame with margin
  double elevation_min_deg = 15;
  double elevation_max_deg = 65;
  double azimuth_range_deg = 360;  ///< azimuth coverage, centred on azimuth_start_deg
  double azimuth_start_deg = 0;
  double jitter = 0.02;  ///< relative jitter of distance, angles (rad) and aim
  std::uint64_t seed = 1;

  void Validate() const;
};

/// \brief Cameras on a spherical cap about the object's bounding-box centre, elevation rising
/// along a spiral so the views surround the object. Deterministic for a given seed. Every camera
/// sees the whole bounding sphere of `object` when distance = 0.
std::vector<camera::Camera> MakeEyeInHandCameras(const mesh::TriangleMesh& object,
                                                 const CameraRigOptions& options);

}  // namespace visgrasp::scene
