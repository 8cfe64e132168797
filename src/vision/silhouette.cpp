#include "visgrasp/vision/silhouette.hpp"

#include <Eigen/Dense>
#include <cmath>
#include <cstring>
#include <limits>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "internal/opencv_image.hpp"
#include "internal/parallel.hpp"
#include "internal/segment.hpp"
#include "visgrasp/core/error.hpp"

namespace visgrasp::vision {
namespace {

using core::ToText;

using internal::FromMat;
using internal::Wrap;

cv::Mat Disk(int r) {
  return cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * r + 1, 2 * r + 1));
}

// Median grey level of the image border: the background of an object that is mostly in view.
double BorderMedian(const cv::Mat& grey) {
  int hist[256] = {0};
  long n = 0;
  auto add = [&](int u, int v) {
    ++hist[grey.at<std::uint8_t>(v, u)];
    ++n;
  };
  for (int u = 0; u < grey.cols; ++u) add(u, 0), add(u, grey.rows - 1);
  for (int v = 1; v + 1 < grey.rows; ++v) add(0, v), add(grey.cols - 1, v);
  long acc = 0;
  for (int g = 0; g < 256; ++g) {
    acc += hist[g];
    if (2 * acc >= n) return g;
  }
  return 255;
}

std::string ViewLabel(const camera::View& view) {
  return !view.mask_file.empty() ? view.mask_file
                                 : (!view.image_file.empty() ? view.image_file : view.name);
}

}  // namespace

void SilhouetteOptions::Validate() const {
  core::Validator v("SilhouetteOptions");
  v.Require(threshold > 0 && threshold < 1, "threshold", threshold, "must be in (0, 1)")
      .Require(background_delta > 0 && background_delta < 1, "background_delta", background_delta,
               "must be in (0, 1)")
      .Require(open_px >= 0 && open_px <= 50, "open_px", open_px, "must be in [0, 50]")
      .Require(close_px >= 0 && close_px <= 50, "close_px", close_px, "must be in [0, 50]")
      .Require(dilate_px >= 0 && dilate_px <= 50, "dilate_px", dilate_px, "must be in [0, 50]")
      .Require(erode_px >= 0 && erode_px <= 50, "erode_px", erode_px, "must be in [0, 50]")
      .Require(threads >= 1 && threads <= 256, "threads", threads, "must be in [1, 256]")
      .Require(auto_rounds >= 1 && auto_rounds <= 5, "auto_rounds", auto_rounds,
               "must be in [1, 5]")
      .Require(voxel_grid >= 16 && voxel_grid <= 256, "voxel_grid", voxel_grid,
               "must be in [16, 256]")
      .Require(auto_shrink >= 1 && auto_shrink <= 8, "auto_shrink", auto_shrink,
               "must be in [1, 8]");
  v.Throw();
}

double OtsuThreshold(const core::Image& grey) {
  cv::Mat dst;
  const double t = cv::threshold(Wrap(grey), dst, 0, 255, cv::THRESH_BINARY | cv::THRESH_OTSU);
  return t / 255.0;
}

namespace {

// Statistics of the non-zero pixels of mask rows [v0, v1) and columns [u0, u1): the rest of the
// mask is known to be zero. Integer sums per row keep the inner loop branch-light.
void MaskStatistics(Silhouette& s, int u0, int v0, int u1, int v1) {
  const int W = s.mask.width, H = s.mask.height;
  s.box = {W, H, -1, -1};
  double su = 0, sv = 0;
  for (int v = v0; v < v1; ++v) {
    const std::uint8_t* row = &s.mask.pixels[static_cast<size_t>(v) * W];
    // The row's first and last object pixels, then the count and sum between them (a loop
    // without branches, which the compiler vectorises).
    int first = u0;
    while (first < u1 && row[first] == 0) ++first;
    if (first == u1) continue;
    int last = u1 - 1;
    while (row[last] == 0) --last;
    long count = 0, sum_u = 0;
    for (int u = first; u <= last; ++u) {
      const int on = row[u] != 0;
      count += on;
      sum_u += on * u;
    }
    s.area_px += count;
    su += static_cast<double>(sum_u);
    sv += static_cast<double>(count) * v;
    s.box.u0 = std::min(s.box.u0, first);
    s.box.u1 = std::max(s.box.u1, last);
    s.box.v0 = std::min(s.box.v0, v);
    s.box.v1 = std::max(s.box.v1, v);
    if (v == 0 || v == H - 1) {
      s.border_pixels += count;
    } else {
      s.border_pixels += (row[0] != 0) + (W > 1 && row[W - 1] != 0);
    }
  }
  if (s.area_px > 0) {
    s.centroid_px = Eigen::Vector2d(su / s.area_px, sv / s.area_px);
    s.touches_left = s.box.u0 == 0;
    s.touches_top = s.box.v0 == 0;
    s.touches_right = s.box.u1 == W - 1;
    s.touches_bottom = s.box.v1 == H - 1;
  } else {
    s.box = {};
  }
}

}  // namespace

Silhouette SilhouetteFromMask(core::Image mask) {
  Silhouette s;
  s.mask = std::move(mask);
  MaskStatistics(s, 0, 0, s.mask.width, s.mask.height);
  return s;
}

namespace {

bool UsesMask(const camera::View& view, const SilhouetteOptions& o) {
  return !view.mask.empty() && (o.prefer_masks || view.image.empty());
}

// A view's 0/255 mask made into its silhouette: opened and closed (unless it is a given mask),
// dilated and eroded, its largest component kept and its holes filled, all on the region
// around the foreground; then its statistics. Throws for an empty or a full silhouette.
// `fill`: fill the holes (when options.fill_holes; the automatic segmentation fills its own).
Silhouette FinishMask(const cv::Mat& bin, const camera::View& view, const SilhouetteOptions& o,
                      bool morphology, bool fill = true) {
  // Everything works on the region around the foreground only: the object covers a small part
  // of a typical frame (5-10x less work).
  const cv::Rect fg = cv::boundingRect(bin);
  const int pad = o.open_px + o.close_px + o.dilate_px + o.erode_px + 2;
  const cv::Rect roi = (cv::Rect(fg.x - pad, fg.y - pad, fg.width + 2 * pad, fg.height + 2 * pad) &
                        cv::Rect(0, 0, bin.cols, bin.rows));
  cv::Mat sub = roi.area() > 0 ? bin(roi).clone() : cv::Mat(1, 1, CV_8UC1, cv::Scalar(0));
  if (roi.area() > 0 && morphology) {
    if (o.open_px > 0) cv::morphologyEx(sub, sub, cv::MORPH_OPEN, Disk(o.open_px));
    if (o.close_px > 0) cv::morphologyEx(sub, sub, cv::MORPH_CLOSE, Disk(o.close_px));
  }
  if (o.dilate_px > 0) cv::dilate(sub, sub, Disk(o.dilate_px));
  if (o.erode_px > 0) cv::erode(sub, sub, Disk(o.erode_px));
  if (o.largest_component && cv::countNonZero(sub) > 0) {
    // The areas counted here: OpenCV's statistics (centroids, boxes) cost 4 times the labelling.
    cv::Mat labels;
    const int n = cv::connectedComponents(sub, labels, 8, CV_32S);
    if (n > 2) {
      std::vector<long> area(static_cast<size_t>(n), 0);
      for (int v = 0; v < labels.rows; ++v) {
        const int* row = labels.ptr<int>(v);
        for (int u = 0; u < labels.cols; ++u) ++area[static_cast<size_t>(row[u])];
      }
      int best = 0;
      long best_area = 0;
      for (int i = 1; i < n; ++i) {
        if (area[static_cast<size_t>(i)] > best_area) {
          best_area = area[static_cast<size_t>(i)];
          best = i;
        }
      }
      sub = (labels == best);
    }
  }
  if (fill && o.fill_holes && cv::countNonZero(sub) > 0) {
    // Background reachable from the border stays background; every other zero is a hole.
    cv::Mat padded;
    cv::copyMakeBorder(sub, padded, 1, 1, 1, 1, cv::BORDER_CONSTANT, 0);
    cv::floodFill(padded, cv::Point(0, 0), 128);
    cv::Mat holes = padded(cv::Rect(1, 1, sub.cols, sub.rows)) == 0;
    sub.setTo(255, holes);
  }
  Silhouette s;
  s.mask = core::Image(bin.cols, bin.rows, 1, 0);
  for (int v = 0; v < roi.height; ++v) {
    std::memcpy(&s.mask.pixels[static_cast<size_t>(roi.y + v) * bin.cols + roi.x], sub.ptr(v),
                static_cast<size_t>(roi.width));
  }
  MaskStatistics(s, roi.x, roi.y, roi.x + roi.width, roi.y + roi.height);
  const long total = static_cast<long>(bin.cols) * bin.rows;
  if (s.area_px == 0) {
    const bool automatic = o.mode == ThresholdMode::kAuto && !UsesMask(view, o);
    core::ThrowInvalid(ViewLabel(view), "view " + view.name, "0 pixels",
                       automatic ? "empty silhouette: the automatic segmentation found no object "
                                   "(one of the background's colours?); try --segmentation "
                                   "background, otsu or fixed, or give masks"
                                 : "empty silhouette: no object found (check the mask or the "
                                   "threshold)");
  }
  if (s.area_px >= total - 0) {
    core::ThrowInvalid(ViewLabel(view), "view " + view.name, ToText(s.area_px) + " pixels",
                       "the silhouette covers the whole image: no background to bound the object");
  }
  return s;
}

}  // namespace

Silhouette ExtractSilhouette(const camera::View& view, const SilhouetteOptions& o) {
  o.Validate();
  if (UsesMask(view, o)) {
    // Read only: FinishMask clones the region before any change.
    Silhouette s = FinishMask(Wrap(view.mask), view, o, false);
    s.segmentation.method = "mask";
    return s;
  }
  if (view.image.empty())
    core::ThrowInvalid(ViewLabel(view), "view " + view.name, "", "has neither image nor mask");
  if (o.mode == ThresholdMode::kAuto) {
    const cv::Mat initial = detail::BorderModelForeground(view);
    Silhouette s = FinishMask(detail::SegmentOneView(view, initial, o.auto_shrink), view, o, true);
    s.segmentation.method = "auto";
    s.segmentation.initial_px = cv::countNonZero(initial);
    return s;
  }
  cv::Mat img = Wrap(view.image), grey, bin;
  if (view.image.channels == 3) {
    cv::cvtColor(img, grey, cv::COLOR_RGB2GRAY);
  } else {
    grey = img;
  }
  int type = o.object_darker ? cv::THRESH_BINARY_INV : cv::THRESH_BINARY;
  double t = o.threshold * 255;
  if (o.mode == ThresholdMode::kOtsu) {
    type |= cv::THRESH_OTSU;
    t = 0;
  } else if (o.mode == ThresholdMode::kBackground) {
    t = BorderMedian(grey) + (o.object_darker ? -1 : 1) * o.background_delta * 255;
  }
  cv::threshold(grey, bin, t, 255, type);
  Silhouette s = FinishMask(bin, view, o, true);
  s.segmentation.method = "threshold";
  return s;
}

std::vector<Silhouette> ExtractSilhouettes(const camera::ViewSet& views,
                                           const SilhouetteOptions& o) {
  o.Validate();
  std::vector<Silhouette> out(views.size());
  std::vector<size_t> together;  // kAuto: the views segmented from their images, together
  for (size_t i = 0; i < views.size(); ++i)
    if (o.mode == ThresholdMode::kAuto && !UsesMask(views.views[i], o) &&
        !views.views[i].image.empty())
      together.push_back(i);
  std::vector<size_t> alone;
  for (size_t i = 0, j = 0; i < views.size(); ++i) {
    if (j < together.size() && together[j] == i) {
      ++j;
    } else {
      alone.push_back(i);
    }
  }
  // An error is the first bad view's, whatever the thread count.
  internal::ParallelFor(alone.size(), o.threads, [&](size_t j) {
    out[alone[j]] = ExtractSilhouette(views.views[alone[j]], o);
  });
  detail::SegmentViews(views, together, o, out, [&](size_t i, const cv::Mat& bin) {
    return FinishMask(bin, views.views[i], o, true, false);
  });
  return out;
}

SilhouetteLookup::SilhouetteLookup(const camera::ViewSet& views,
                                   const std::vector<Silhouette>& silhouettes,
                                   bool unknown_is_inside, bool use_support_plane)
    : unknown_is_inside_(unknown_is_inside) {
  if (use_support_plane && views.support_plane) {
    has_plane_ = true;
    plane_ = *views.support_plane / views.support_plane->head<3>().norm();
  }
  VISGRASP_ASSERT(views.size() == silhouettes.size());
  cameras_.reserve(views.size());
  for (const auto& v : views.views) cameras_.push_back(v.camera);
  views_.reserve(views.size());
  for (size_t i = 0; i < views.size(); ++i) {
    const camera::Camera& c = cameras_[i];
    ViewData d;
    const camera::Pose T = c.T_world_cam.Inverse();
    Eigen::Matrix<double, 3, 4> Rt;
    Rt.leftCols<3>() = T.rotation.toRotationMatrix();
    Rt.col(3) = T.translation;
    d.P = c.K * Rt;
    d.camera = &cameras_[i];
    d.distorted = c.HasDistortion();
    d.width = c.width;
    d.height = c.height;
    d.mask = silhouettes[i].mask.pixels;  // one copy; Test reads any non-zero as inside
    views_.push_back(std::move(d));
  }
}

Membership SilhouetteLookup::Test(size_t i, const Eigen::Vector3d& p) const {
  const ViewData& d = views_[i];
  double u, v;
  if (!d.distorted) {
    const Eigen::Vector3d h = d.P.leftCols<3>() * p + d.P.col(3);
    if (!(h.z() > 1e-9)) return Membership::kUnknown;
    u = h.x() / h.z();
    v = h.y() / h.z();
  } else {
    Eigen::Vector2d uv;
    if (!d.camera->Project(p, &uv)) return Membership::kUnknown;
    u = uv.x();
    v = uv.y();
  }
  // Nearest pixel centre: pixel (iu, iv) covers [iu - 0.5, iu + 0.5).
  const double fu = std::floor(u + 0.5), fv = std::floor(v + 0.5);
  if (!(fu >= 0 && fv >= 0 && fu < d.width && fv < d.height)) return Membership::kUnknown;
  const size_t idx = static_cast<size_t>(fv) * d.width + static_cast<size_t>(fu);
  return d.mask[idx] ? Membership::kInside : Membership::kOutside;
}

bool SilhouetteLookup::InsideAllBut(size_t skip, const Eigen::Vector3d& p) const {
  if (has_plane_ && plane_.head<3>().dot(p) + plane_[3] < 0) return false;
  for (size_t i = 0; i < views_.size(); ++i) {
    if (i == skip) continue;
    const Membership m = Test(i, p);
    if (m == Membership::kOutside || (m == Membership::kUnknown && !unknown_is_inside_))
      return false;
  }
  return true;
}

bool SilhouetteLookup::InsideHull(const Eigen::Vector3d& p, int* unknown_views) const {
  if (has_plane_ && plane_.head<3>().dot(p) + plane_[3] < 0) {
    if (unknown_views != nullptr) *unknown_views = 0;
    return false;
  }
  int unknown = 0, known_inside = 0;
  bool inside = true;
  for (size_t i = 0; i < views_.size(); ++i) {
    const Membership m = Test(i, p);
    if (m == Membership::kOutside) {
      inside = false;
      if (unknown_views == nullptr) return false;
    } else if (m == Membership::kUnknown) {
      ++unknown;
      if (!unknown_is_inside_) {
        inside = false;
        if (unknown_views == nullptr) return false;
      }
    } else {
      ++known_inside;
    }
  }
  if (unknown_views != nullptr) *unknown_views = unknown;
  // Unknown views give the benefit of the doubt, but some view must actually see the point
  // inside its silhouette: a point outside every frame is not evidence of the object.
  return inside && known_inside > 0;
}

template <class MembershipOf>
bool SilhouetteLookup::Verdict(const Eigen::Vector3d& p, int first, const MembershipOf& membership,
                               int* rejected) const {
  if (has_plane_ && plane_.head<3>().dot(p) + plane_[3] < 0) return false;
  const int n = static_cast<int>(views_.size());
  const int k0 = std::clamp(first, 0, std::max(n - 1, 0));
  int known_inside = 0;
  for (int j = 0; j < n; ++j) {
    const int i = j == 0 ? k0 : (j <= k0 ? j - 1 : j);  // k0, then the others in order
    const Membership m = membership(static_cast<size_t>(i));
    if (m == Membership::kOutside || (m == Membership::kUnknown && !unknown_is_inside_)) {
      if (rejected != nullptr) *rejected = i;
      return false;
    }
    if (m == Membership::kInside) ++known_inside;
  }
  return known_inside > 0;
}

bool SilhouetteLookup::InsideHullFirst(const Eigen::Vector3d& p, int* first) const {
  return Verdict(
      p, *first, [&](size_t i) { return Test(i, p); }, first);
}

void SilhouetteLookup::BuildBoxTables() {
  for (ViewData& d : views_) {
    const int w = d.width, h = d.height;
    d.table.assign(static_cast<size_t>(w + 1) * (h + 1), 0);
    for (int v = 0; v < h; ++v) {
      int row = 0;
      for (int u = 0; u < w; ++u) {
        row += d.mask[static_cast<size_t>(v) * w + u] != 0;
        d.table[static_cast<size_t>(v + 1) * (w + 1) + u + 1] =
            d.table[static_cast<size_t>(v) * (w + 1) + u + 1] + row;
      }
    }
  }
}

Membership SilhouetteLookup::TestBox(size_t i, const Eigen::Vector3d& lo,
                                     const Eigen::Vector3d& hi) const {
  const ViewData& d = views_[i];
  if (d.distorted || d.table.empty()) return Membership::kUnknown;
  // Over a box in front of the camera each pixel coordinate, a ratio of affine functions, takes
  // its extremes at corners.
  double u0 = std::numeric_limits<double>::infinity(), u1 = -u0, v0 = u0, v1 = -u0;
  // The distinct corners only (an edge of a voxel grid has two).
  const int flat =
      (lo.x() == hi.x() ? 1 : 0) | (lo.y() == hi.y() ? 2 : 0) | (lo.z() == hi.z() ? 4 : 0);
  for (int k = 0; k < 8; ++k) {
    if (k & flat) continue;
    const Eigen::Vector3d p((k & 1) ? hi.x() : lo.x(), (k & 2) ? hi.y() : lo.y(),
                            (k & 4) ? hi.z() : lo.z());
    const Eigen::Vector3d q = d.P.leftCols<3>() * p + d.P.col(3);
    if (!(q.z() > 1e-6)) return Membership::kUnknown;  // Test needs > 1e-9 at every point
    const double u = q.x() / q.z(), v = q.y() / q.z();
    u0 = std::min(u0, u), u1 = std::max(u1, u), v0 = std::min(v0, v), v1 = std::max(v1, v);
  }
  // The nearest pixels (as Test rounds), one more each side for rounding.
  const double a = std::floor(u0 + 0.5) - 1, b = std::floor(u1 + 0.5) + 1,
               c = std::floor(v0 + 0.5) - 1, e = std::floor(v1 + 0.5) + 1;
  if (!(a >= 0 && c >= 0 && b < d.width && e < d.height)) return Membership::kUnknown;
  const int x0 = static_cast<int>(a), x1 = static_cast<int>(b) + 1, y0 = static_cast<int>(c),
            y1 = static_cast<int>(e) + 1;  // [x0, x1) x [y0, y1)
  const size_t W = static_cast<size_t>(d.width) + 1;
  const long count = static_cast<long>(d.table[y1 * W + x1]) - d.table[y0 * W + x1] -
                     d.table[y1 * W + x0] + d.table[y0 * W + x0];
  const long area = static_cast<long>(x1 - x0) * (y1 - y0);
  if (count == area) return Membership::kInside;
  if (count == 0) return Membership::kOutside;
  return Membership::kUnknown;
}

bool SilhouetteLookup::InsideHullGiven(const Eigen::Vector3d& p, const Membership* given) const {
  return Verdict(
      p, 0, [&](size_t i) { return given[i] == Membership::kUnknown ? Test(i, p) : given[i]; },
      nullptr);
}

CentroidResult TriangulateCentroid(const camera::ViewSet& views,
                                   const std::vector<Silhouette>& silhouettes) {
  VISGRASP_ASSERT(views.size() == silhouettes.size());
  if (views.size() < 2) {
    core::ThrowInvalid(views.source, "views", ToText(views.size()),
                       "at least 2 views are needed to triangulate the object");
  }
  Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  std::vector<camera::Ray> rays;
  for (size_t i = 0; i < views.size(); ++i) {
    const camera::Ray r = views.views[i].camera.BackProject(silhouettes[i].centroid_px);
    const Eigen::Matrix3d M = Eigen::Matrix3d::Identity() - r.direction * r.direction.transpose();
    A += M;
    b += M * r.origin;
    rays.push_back(r);
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(A);
  CentroidResult out;
  out.condition = es.eigenvalues()(0) / es.eigenvalues()(2);
  if (!(out.condition > 1e-8)) {
    core::ThrowInvalid(views.source, "views", "parallel rays",
                       "the views' rays through the silhouette centroids are parallel: the "
                       "cameras do not surround the object");
  }
  out.point = A.ldlt().solve(b);
  double sum = 0;
  for (const auto& r : rays) {
    const Eigen::Vector3d v = out.point - r.origin;
    sum += (v - v.dot(r.direction) * r.direction).squaredNorm();
  }
  out.residual_m = std::sqrt(sum / rays.size());
  return out;
}

core::Image DrawSilhouette(const camera::View& view, const Silhouette& s) {
  cv::Mat canvas;
  if (!view.image.empty()) {
    canvas = view.image.channels == 3 ? Wrap(view.image).clone() : cv::Mat();
    if (view.image.channels == 1) cv::cvtColor(Wrap(view.image), canvas, cv::COLOR_GRAY2RGB);
  } else {
    cv::cvtColor(Wrap(s.mask), canvas, cv::COLOR_GRAY2RGB);
    canvas *= 0.5;
  }
  std::vector<std::vector<cv::Point>> contours;
  cv::findContours(Wrap(s.mask).clone(), contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
  cv::drawContours(canvas, contours, -1, cv::Scalar(40, 230, 40), 1);
  if (!s.box.empty()) {
    cv::rectangle(canvas, cv::Point(s.box.u0, s.box.v0), cv::Point(s.box.u1, s.box.v1),
                  cv::Scalar(230, 40, 40), 1);
  }
  cv::circle(canvas,
             cv::Point(static_cast<int>(std::lround(s.centroid_px.x())),
                       static_cast<int>(std::lround(s.centroid_px.y()))),
             3, cv::Scalar(255, 220, 0), cv::FILLED);
  return FromMat(canvas);
}

}  // namespace visgrasp::vision
