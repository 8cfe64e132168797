// How good a reconstruction is: image consistency against the silhouettes (pixels), and, when
// the true object is known, distances to the true surface and to a dense visual hull carved in
// voxels (an evaluation reference only), and coverage of the true surface.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <vector>

#include "visgrasp/camera/view_set.hpp"
#include "visgrasp/core/image.hpp"
#include "visgrasp/mesh/mesh.hpp"
#include "visgrasp/vision/silhouette.hpp"

namespace visgrasp::eval {

struct AccuracyOptions {
  double inside_tolerance_px = 1.0;  ///< inside every silhouette within this
  double border_tolerance_px = 1.5;  ///< on the border of at least one within this
  double voxel_m = 0.001;  ///< dense visual hull resolution (1 mm or finer; coarsened to keep
                           ///< at most ~300 voxels along the longest side, reported)
  double coverage_tolerance_px = 3;  ///< true surface within this (pixel-equivalents) is covered
  bool carve_hull = true;            ///< (the dense hull uses the view set's support plane, as the
                                     ///< reconstruction's hull test does)
  int threads = 2;  ///< worker threads of the dense hull (the result does not depend on them)

  void Validate() const;
};

struct ReconstructionAccuracy {
  int points = 0;
  int consistent_points = 0;
  double consistent_fraction = 0;
  double mean_outside_px = 0;  ///< mean over points of max(0, largest signed distance)
  double max_outside_px = 0;
  double mean_border_px = 0;  ///< mean over points of the smallest |signed distance|
  /// Per view, the points that lie outside its silhouette by more than inside_tolerance_px.
  std::vector<int> outside_points;
  double metres_per_pixel = 0;  ///< pixel-equivalent at the object: mean depth / focal length
  // With the truth:
  bool truth_known = false;
  double to_truth_mean_mm = 0, to_truth_max_mm = 0;
  double to_hull_mean_mm = 0, to_hull_max_mm = 0;
  double to_hull_mean_px = 0;  ///< the same in pixel-equivalents
  double coverage = 0;         ///< fraction of the true surface area covered
  double hull_voxel_mm = 0;
  long hull_voxels = 0;
};

/// \brief Signed pixel distance of `p_world` to view i's silhouette outline (negative inside),
/// bilinear in the exact Euclidean distance transform of the silhouette (a pixel's distance to
/// the nearest pixel of the other kind); nullopt when it projects outside the image.
///
/// kDistanceMaps computes each view's transform over the whole frame (OpenCV's), for many
/// queries per view. kNearestEdge computes none: a pixel's nearest pixel of the other kind is
/// always one on the silhouette's edge (beside a pixel of the first kind), so each query looks
/// it up among the edge pixels, bucketed in cells of 8 pixels, the four pixels of a bilinear
/// lookup at once. The values are the same (test
/// Reconstruction.SilhouetteDistancesFromTheEdgeEqualTheDistanceMaps); the run's second gate
/// evaluates the reconstruction's points so, 2.8 times faster on the default scene
/// (BM_SilhouetteDistances). A silhouette without an edge (empty, or the whole frame) gets the
/// distance maps either way.
class SilhouetteDistances {
 public:
  enum class Lookup { kDistanceMaps, kNearestEdge };
  SilhouetteDistances(const camera::ViewSet& views, const std::vector<vision::Silhouette>& sil,
                      Lookup lookup = Lookup::kDistanceMaps);
  std::optional<double> Signed(size_t view, const Eigen::Vector3d& p_world) const;
  size_t size() const { return views_.size(); }

 private:
  // Edge pixels of one kind, bucketed in square cells.
  struct EdgeGrid {
    int cells_x = 0, cells_y = 0;
    std::vector<int> start;  // per cell, its first pixel in `pixels`; one more at the end
    std::vector<Eigen::Vector2i> pixels;
    /// The squared distance of each of the n query pixels to its nearest edge pixel.
    void NearestSquared(const Eigen::Vector2i* q, int n, long* best) const;
  };
  struct View {
    int width = 0;
    std::vector<float> sdf;  // kDistanceMaps, or a silhouette without an edge: row-major
    core::Image mask;        // kNearestEdge: which kind each pixel is
    EdgeGrid object_edge, background_edge;
  };
  std::vector<camera::Camera> cameras_;
  std::vector<View> views_;
};

/// \brief Evaluates reconstruction points (and its surface mesh, for the truth distances).
/// `truth` may be null.
ReconstructionAccuracy EvaluateReconstruction(const camera::ViewSet& views,
                                              const std::vector<vision::Silhouette>& silhouettes,
                                              const std::vector<Eigen::Vector3d>& points,
                                              const mesh::TriangleMesh& surface,
                                              const mesh::TriangleMesh* truth,
                                              const AccuracyOptions& options = {});

/// \brief The points against the silhouettes alone, for the run's gate: of
/// EvaluateReconstruction's figures only points, consistent_points, consistent_fraction,
/// outside_points and metres_per_pixel, the same to the bit. A signed distance is computed only
/// where the silhouette's outline is within a few pixels of the point's projection (elsewhere its
/// sign settles both tests), from the mask itself, without distance maps or edge lists.
ReconstructionAccuracy SilhouetteConsistency(const camera::ViewSet& views,
                                             const std::vector<vision::Silhouette>& silhouettes,
                                             const std::vector<Eigen::Vector3d>& points,
                                             const AccuracyOptions& options = {});

}  // namespace visgrasp::eval
