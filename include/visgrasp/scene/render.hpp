// Rendering synthetic views: exact silhouette masks by rasterising triangles (a pixel is object
// iff its centre is covered) and Lambert-shaded images for testing silhouette extraction.
#pragma once

#include <cstdint>
#include <string>

#include "visgrasp/camera/camera.hpp"
#include "visgrasp/camera/view_set.hpp"
#include "visgrasp/core/image.hpp"
#include "visgrasp/mesh/mesh.hpp"

namespace visgrasp::scene {

/// \brief The silhouette of `mesh` in `camera`: 255 where a pixel centre is covered by a
/// projected triangle, else 0. Triangles are projected vertex by vertex (exact for cameras
/// without distortion). Vertices behind the camera make the triangle skipped. For a closed,
/// outward-oriented mesh `cull_back_faces` gives the same mask at half the cost (every ray into
/// the object enters through a front face).
core::Image RenderMask(const mesh::TriangleMesh& mesh, const camera::Camera& camera,
                       bool cull_back_faces = false);

/// What lies behind and under the object in a shaded image.
enum class Background {
  kPlain,  ///< dark and uniform
  kTable,  ///< a tiled table z = 0 (5 cm wood tiles) under a grey sky
  kWood,   ///< a wood-grain table, a light wall with posters around it (world-fixed textures)
  kCloth,  ///< a grey felt table, a dark folded cloth hanging around it
};

/// "plain", "table", "wood", "cloth"; throws core::Error for anything else.
Background ParseBackground(const std::string& name);
const char* BackgroundName(Background background);

struct ShadingOptions {
  Background background = Background::kPlain;
  Eigen::Vector3d light_dir_world = Eigen::Vector3d(0.3, -0.4, 1.0);  ///< towards the light
  Eigen::Vector3d object_rgb = Eigen::Vector3d(0.85, 0.80, 0.72);     ///< albedo in [0, 1]
  double ambient = 0.25;
  double noise_sigma = 0;  ///< Gaussian noise, grey levels (0..255)
  std::uint64_t seed = 1;
  /// The object's soft shadow on the table (kWood, kCloth): an area light of 8 samples about
  /// light_dir_world, each a shadow map of the object seen along it. The table and the backdrop
  /// are lit by the same light.
  bool shadows = false;
  /// Vignetting: the image dims by this share at its corners (quadratic in the distance from the
  /// principal point), in [0, 1).
  double vignetting = 0;
  /// Auto exposure: the radiance scaled so the 99th percentile of luminance maps to 0.95, then
  /// gamma-encoded (1 / 2.2), as a camera's automatic exposure and tone curve do.
  bool auto_exposure = false;

  void Validate() const;
};

/// The harder synthetic images of issue 19's suite: `background`, soft shadows, vignetting 0.35,
/// auto exposure and sensor noise of 3 grey levels.
ShadingOptions HarderShading(Background background, std::uint64_t seed = 1);

/// A Lambert-shaded RGB image of `mesh` (z-buffered) over a plain dark background or a table.
core::Image RenderShaded(const mesh::TriangleMesh& mesh, const camera::Camera& camera,
                         const ShadingOptions& options = {});

/// \brief The full synthetic view set: masks, shaded images, and the table z = 0 as support
/// plane. View names are view_000, view_001, ...
camera::ViewSet RenderViews(const mesh::TriangleMesh& mesh,
                            const std::vector<camera::Camera>& cameras,
                            const ShadingOptions& shading = {});

}  // namespace visgrasp::scene
