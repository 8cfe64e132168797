// Silhouettes: from masks or by thresholding images against a dark or uniform background, with
// their bounding boxes, areas, centroids and border contact; and the fast point-in-silhouette
// lookup that the reconstruction calls n_s x n times per step.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "visgrasp/camera/view_set.hpp"
#include "visgrasp/core/image.hpp"

namespace visgrasp::vision {

/// How images are segmented.
enum class ThresholdMode {
  /// The views segmented together (ExtractSilhouettes; docs/preshape.md "Automatic
  /// segmentation"): a colour model of each image's border gives a first estimate, the volume
  /// that every view but at most one agrees on (a voxel carving) is projected back into each
  /// image as probable object, what projects outside it is background, and OpenCV's GrabCut
  /// draws the boundary; twice. ExtractSilhouette on one view: the border model and GrabCut.
  kAuto,
  kBackground,  ///< background level = median of the image border; object differs by > delta
  kOtsu,        ///< Otsu's threshold (for well separated, bimodal images)
  kFixed,       ///< `threshold`
};

struct SilhouetteOptions {
  ThresholdMode mode = ThresholdMode::kAuto;
  /// kFixed: grey threshold in (0, 1) (the object brighter, unless object_darker).
  double threshold = 0.19;
  /// kBackground: grey-level difference from the background, in (0, 1).
  double background_delta = 0.08;
  bool object_darker = false;  ///< the object is darker than the background
  int open_px = 1;             ///< morphological opening radius (removes specks)
  int close_px = 2;            ///< morphological closing radius (bridges small gaps)
  int dilate_px = 0;           ///< extra dilation (the Middlebury recipe: 10)
  int erode_px = 0;            ///< extra erosion after it (the Middlebury recipe: 7)
  bool largest_component = true;
  bool fill_holes = true;
  /// Use a view's mask when it has one (else its image).
  bool prefer_masks = true;
  /// ExtractSilhouettes: worker threads, each taking every threads-th view (1: in the calling
  /// thread). The silhouettes, and an error's message (the first bad view's), do not depend on
  /// it.
  int threads = 2;
  /// kAuto: rounds of carving and GrabCut (1..5) and the carving's voxels per side (16..256).
  int auto_rounds = 2;
  int voxel_grid = 64;
  /// kAuto: GrabCut works at 1/auto_shrink of the image's resolution (1..8); the last round's
  /// cut is then redrawn at full resolution with the colour models learned there.
  int auto_shrink = 2;

  void Validate() const;
};

/// How a view's silhouette was made and how far the other views back it.
struct SegmentationInfo {
  std::string method = "mask";  ///< "mask", "auto" or "threshold"
  long initial_px = 0;          ///< kAuto: the border colour model's object pixels
  long rejected_px = 0;  ///< kAuto: of those, the ones no volume consistent with the views backs
  /// kAuto: the share of the final silhouette that the other views' carved hull backs (the
  /// confidence of the view, 1 when every object pixel is seen by the others too).
  double support = 1;
};

/// Pixel bounding box, inclusive: u in [u0, u1], v in [v0, v1].
struct PixelBox {
  int u0 = 0, v0 = 0, u1 = -1, v1 = -1;
  bool empty() const { return u1 < u0 || v1 < v0; }
};

/// \brief One view's silhouette. `touches_*` says which image borders the silhouette reaches
/// (the object may go on beyond them: that side of the box bounds nothing).
struct Silhouette {
  core::Image mask;  ///< 1 channel, 0 / 255, the camera's size
  PixelBox box;
  long area_px = 0;
  Eigen::Vector2d centroid_px = Eigen::Vector2d::Zero();
  bool touches_left = false, touches_right = false, touches_top = false, touches_bottom = false;
  long border_pixels = 0;  ///< silhouette pixels on the image border
  SegmentationInfo segmentation;
  bool TouchesBorder() const {
    return touches_left || touches_right || touches_top || touches_bottom;
  }
};

/// \brief Silhouette of one view. Throws core::Error naming the view for an empty silhouette or
/// one that covers the whole image.
Silhouette ExtractSilhouette(const camera::View& view, const SilhouetteOptions& options = {});

/// Silhouettes of every view (in order). Throws as ExtractSilhouette.
std::vector<Silhouette> ExtractSilhouettes(const camera::ViewSet& views,
                                           const SilhouetteOptions& options = {});

/// \brief For each view, the share of its silhouette's pixels whose ray passes through the
/// volume that every other view agrees on (a voxel carving, `grid` voxels per side, of the box
/// `[lo, hi]`; points under the support plane excluded; a view that cannot see a voxel does not
/// carve it). Silhouettes of one object from correct cameras give about 1 (the voxels' size
/// blurs the border by a voxel); a wrong silhouette or a wrong camera gives its view much less.
/// `threads`: worker threads (the result does not depend on them).
std::vector<double> SilhouetteSupport(const camera::ViewSet& views,
                                      const std::vector<Silhouette>& silhouettes,
                                      const Eigen::Vector3d& lo, const Eigen::Vector3d& hi,
                                      int grid = 64, int threads = 1);

/// The box that every camera sees: about the point nearest the optical axes, as large as the
/// largest sphere there that lies in every view's field of view. Throws core::Error when the
/// axes are parallel.
void CommonViewBox(const camera::ViewSet& views, Eigen::Vector3d* lo, Eigen::Vector3d* hi);

/// Silhouette statistics of a ready mask (no thresholding, no morphology).
Silhouette SilhouetteFromMask(core::Image mask);

/// Otsu's threshold of a grey image, in [0, 1].
double OtsuThreshold(const core::Image& grey);

/// What a view says about a world point.
enum class Membership : std::uint8_t { kOutside = 0, kInside = 1, kUnknown = 2 };

/// \brief Fast point-in-silhouette tests for all views at once. Projection matrices are
/// precomputed (cameras with distortion go through Camera::Project). A point projecting outside
/// an image, or behind a camera, is unknown for that view; unknown counts as inside unless
/// `unknown_is_inside` is false. When `use_support_plane` and the view set has a support plane,
/// points on its far side (under the table) are outside the hull: the cameras cannot see there,
/// but the object cannot be there either. Thread-safe for concurrent readers.
class SilhouetteLookup {
 public:
  SilhouetteLookup(const camera::ViewSet& views, const std::vector<Silhouette>& silhouettes,
                   bool unknown_is_inside = true, bool use_support_plane = true);
  // Each view's data points into cameras_: a copy would point into the original. Moving keeps
  // the vectors' buffers, and so the pointers.
  SilhouetteLookup(const SilhouetteLookup&) = delete;
  SilhouetteLookup& operator=(const SilhouetteLookup&) = delete;
  SilhouetteLookup(SilhouetteLookup&&) = default;
  SilhouetteLookup& operator=(SilhouetteLookup&&) = default;

  size_t size() const { return views_.size(); }
  /// Membership of `p_world` in view `i`.
  Membership Test(size_t i, const Eigen::Vector3d& p_world) const;
  /// Inside every view's silhouette (the visual hull): no view says outside and at least one
  /// says inside (unknown views count as inside unless unknown_is_inside is false);
  /// `unknown_views`, when given, receives the number of views that could not tell.
  bool InsideHull(const Eigen::Vector3d& p_world, int* unknown_views = nullptr) const;
  /// InsideHull(p_world), the same answer, testing view `*first` first; a view that finds the
  /// point outside is left in `*first` (the elastic surface keeps one per point: a point off the
  /// hull is mostly off the same view's silhouette from one step to the next).
  bool InsideHullFirst(const Eigen::Vector3d& p_world, int* first) const;
  /// The masks' summed-area tables, for TestBox (4 bytes a pixel and view).
  void BuildBoxTables();
  /// What view i says of every point of the box [lo, hi] (BuildBoxTables first): kInside when
  /// Test says so of each, kOutside likewise, kUnknown when they may differ or the box is not
  /// wholly in front of an undistorted camera and inside its frame (a pixel of margin).
  Membership TestBox(size_t i, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) const;
  /// InsideHull(p_world), the same answer, taking view i's membership as given[i] where that is
  /// kInside or kOutside (TestBox of a box holding p_world) and testing the other views.
  bool InsideHullGiven(const Eigen::Vector3d& p_world, const Membership* given) const;
  /// Above the support plane (when used) and outside no view but `skip`.
  bool InsideAllBut(size_t skip, const Eigen::Vector3d& p_world) const;
  bool unknown_is_inside() const { return unknown_is_inside_; }
  /// View i's camera centre, world frame.
  Eigen::Vector3d CameraCentre(size_t i) const { return views_[i].camera->Centre(); }

 private:
  /// The hull's answer for p: view `first` asked first, then the others in order, view i's
  /// membership from membership(i); a view that finds p outside is left in *rejected.
  template <class MembershipOf>
  bool Verdict(const Eigen::Vector3d& p, int first, const MembershipOf& membership,
               int* rejected) const;
  struct ViewData {
    Eigen::Matrix<double, 3, 4> P;  // pixels ~ P [p; 1] (no distortion)
    const camera::Camera* camera;   // for distorted cameras: points into cameras_
    bool distorted;
    int width, height;
    std::vector<std::uint8_t> mask;  // 0 outside, else inside (the silhouette's own values)
    std::vector<int> table;          // BuildBoxTables: (width + 1) x (height + 1) prefix sums
  };
  std::vector<ViewData> views_;
  std::vector<camera::Camera> cameras_;
  bool unknown_is_inside_;
  bool has_plane_ = false;
  Eigen::Vector4d plane_ = Eigen::Vector4d::Zero();
};

/// \brief The point nearest (least squares) to the rays through the silhouette centroids:
/// x* = (sum (I - d d^T))^-1 sum (I - d d^T) o. `residual_m` is the RMS distance to the rays.
struct CentroidResult {
  Eigen::Vector3d point = Eigen::Vector3d::Zero();
  double residual_m = 0;
  double condition = 0;  ///< inverse condition number of the 3x3 system (0: rays all parallel)
};
CentroidResult TriangulateCentroid(const camera::ViewSet& views,
                                   const std::vector<Silhouette>& silhouettes);

/// Draws the silhouette outline (green) and bounding box (red) over the view's image (or mask).
core::Image DrawSilhouette(const camera::View& view, const Silhouette& silhouette);

}  // namespace visgrasp::vision
