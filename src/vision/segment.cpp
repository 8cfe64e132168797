// Automatic, multi-view consistent segmentation (ThresholdMode::kAuto) and the views' mutual
// support: a voxel carving of the box that the cameras share, projected back into each view.
#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <functional>
#include <limits>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <optional>

#include "internal/opencv_image.hpp"
#include "internal/parallel.hpp"
#include "internal/segment.hpp"
#include "visgrasp/core/error.hpp"
#include "visgrasp/vision/silhouette.hpp"

namespace visgrasp::vision {
namespace {

using Eigen::Vector3d;

// How many views say a voxel is outside their silhouette, and how many inside.
struct Carving {
  Vector3d lo = Vector3d::Zero();
  double step = 1;
  int n = 0;
  std::vector<std::uint16_t> outside, inside;

  Vector3d Centre(int x, int y, int z) const {
    return lo + step * Vector3d(x + 0.5, y + 0.5, z + 0.5);
  }
  size_t Index(int x, int y, int z) const {
    return (static_cast<size_t>(z) * n + y) * n + static_cast<size_t>(x);
  }
};

// Each voxel's count of views that see it outside their silhouette and inside it. Counting stops
// at `enough` views outside (the callers reject a voxel from a number of views outside on, and
// then read neither count further); z slabs in `threads` threads.
Carving Carve(const camera::ViewSet& views, const SilhouetteLookup& lookup, const Vector3d& lo,
              const Vector3d& hi, int n, int enough = std::numeric_limits<int>::max(),
              int threads = 1) {
  Carving c;
  c.n = n;
  c.step = (hi - lo).maxCoeff() / n;
  c.lo = 0.5 * (lo + hi) - 0.5 * n * c.step * Vector3d::Ones();
  const size_t total = static_cast<size_t>(n) * n * n;
  c.outside.assign(total, 0);
  c.inside.assign(total, 0);
  std::optional<Eigen::Vector4d> plane;
  if (views.support_plane) plane = *views.support_plane / views.support_plane->head<3>().norm();
  internal::ParallelFor(static_cast<size_t>(n), threads, [&](size_t zs) {
    const int z = static_cast<int>(zs);
    for (int y = 0; y < n; ++y)
      for (int x = 0; x < n; ++x) {
        const size_t k = c.Index(x, y, z);
        const Vector3d p = c.Centre(x, y, z);
        if (plane && plane->head<3>().dot(p) + (*plane)[3] < 0.5 * c.step) {
          c.outside[k] = std::numeric_limits<std::uint16_t>::max();  // on or under the table
          continue;
        }
        for (size_t i = 0; i < lookup.size() && c.outside[k] < enough; ++i) {
          const Membership m = lookup.Test(i, p);
          if (m == Membership::kInside) {
            ++c.inside[k];
          } else if (m == Membership::kOutside) {
            ++c.outside[k];
          }
        }
      }
  });
  return c;
}

// The volume that every view but i and at most `tolerance` more agree on (and some view but i
// sees inside), projected into view i: its surface voxels drawn as
// discs of their projected half-diagonal.
// `table_band`: leave out the voxels less than that many voxels above the views' support
// plane (the object's shadow on the table is consistent with every view just above it).
cv::Mat ProjectAgreed(const camera::ViewSet& views, const SilhouetteLookup& lookup,
                      const Carving& c, size_t i, int tolerance, double table_band = 0) {
  const camera::View& view = views.views[i];
  std::optional<Eigen::Vector4d> plane;
  if (views.support_plane && table_band > 0)
    plane = *views.support_plane / views.support_plane->head<3>().norm();
  const int n = c.n;
  std::vector<std::uint8_t> in(c.outside.size(), 0);
  for (int z = 0; z < n; ++z)
    for (int y = 0; y < n; ++y)
      for (int x = 0; x < n; ++x) {
        const size_t k = c.Index(x, y, z);
        if (static_cast<int>(c.outside[k]) > tolerance + 1) continue;  // cheap rejection
        const Vector3d p = c.Centre(x, y, z);
        if (plane && plane->head<3>().dot(p) + (*plane)[3] < table_band * c.step) continue;
        const Membership own = lookup.Test(i, p);
        in[k] = static_cast<int>(c.outside[k]) - (own == Membership::kOutside) <= tolerance &&
                static_cast<int>(c.inside[k]) - (own == Membership::kInside) > 0;
      }
  cv::Mat out(view.camera.height, view.camera.width, CV_8UC1, cv::Scalar(0));
  const double f = std::max(view.camera.K(0, 0), view.camera.K(1, 1));
  const Eigen::Isometry3d T = view.camera.T_world_cam.Inverse().Isometry();
  auto at = [&](int x, int y, int z) {
    return x >= 0 && y >= 0 && z >= 0 && x < n && y < n && z < n && in[c.Index(x, y, z)];
  };
  for (int z = 0; z < n; ++z)
    for (int y = 0; y < n; ++y)
      for (int x = 0; x < n; ++x) {
        if (!in[c.Index(x, y, z)]) continue;
        // A ray through a solid enters it through a surface voxel: those are enough.
        if (at(x - 1, y, z) && at(x + 1, y, z) && at(x, y - 1, z) && at(x, y + 1, z) &&
            at(x, y, z - 1) && at(x, y, z + 1))
          continue;
        const Vector3d p = c.Centre(x, y, z);
        Eigen::Vector2d uv;
        if (!view.camera.Project(p, &uv)) continue;
        const double depth = (T * p).z();
        if (!(depth > 1e-9)) continue;
        const int r = static_cast<int>(std::ceil(0.87 * c.step * f / depth));
        cv::circle(
            out,
            cv::Point(static_cast<int>(std::lround(uv.x())), static_cast<int>(std::lround(uv.y()))),
            r, cv::Scalar(255), cv::FILLED);
      }
  return out;
}

cv::Mat Rgb(const camera::View& view) {
  cv::Mat img = internal::Wrap(view.image);
  if (view.image.channels == 3) return img;
  cv::Mat rgb;
  cv::cvtColor(img, rgb, cv::COLOR_GRAY2RGB);
  return rgb;
}

int BorderBand(const cv::Mat& img) { return std::max(2, std::min(img.cols, img.rows) / 160); }

// Calls visit(pixel) for every pixel of the image's border band; returns how many.
template <typename Visit>
long ForEachBorderPixel(const cv::Mat& img, Visit&& visit) {
  const int band = BorderBand(img);
  long samples = 0;
  for (int v = 0; v < img.rows; ++v) {
    const bool edge_row = v < band || v >= img.rows - band;
    const cv::Vec3b* row = img.ptr<cv::Vec3b>(v);
    for (int u = 0; u < img.cols; ++u) {
      if (!edge_row && u >= band && u < img.cols - band) {
        u = img.cols - band - 1;
        continue;
      }
      visit(row[u]);
      ++samples;
    }
  }
  return samples;
}

// GrabCut on the part of `img` around the probable region of `labels` (GC_* values; changed in
// place), at 1/`shrink` of the image's resolution (GrabCut's cost is per pixel). With `refine`,
// the cut is then redrawn at full resolution with the colour models learned at the coarse one
// (OpenCV's GC_EVAL_FREEZE_MODEL: one graph cut, no new models). The RNG of k-means inside is
// reset first: the result does not depend on the thread.
void GrabCutRegion(const cv::Mat& img, cv::Mat& labels, int shrink, bool refine) {
  cv::Mat probable = (labels == cv::GC_PR_FGD) | (labels == cv::GC_FGD);
  const cv::Rect fg = cv::boundingRect(probable);
  if (fg.area() == 0) return;
  const int margin = 12 * shrink;
  const cv::Rect roi =
      cv::Rect(fg.x - margin, fg.y - margin, fg.width + 2 * margin, fg.height + 2 * margin) &
      cv::Rect(0, 0, img.cols, img.rows);
  cv::Mat sub = labels(roi);
  if (cv::countNonZero((sub == cv::GC_BGD) | (sub == cv::GC_PR_BGD)) == 0) return;
  cv::Mat bgd, fgd;
  cv::theRNG().state = 0x9E3779B97F4A7C15ull;
  if (shrink <= 1) {
    cv::Mat m = sub.clone();
    cv::grabCut(img(roi), m, cv::Rect(), bgd, fgd, 3, cv::GC_INIT_WITH_MASK);
    m.copyTo(sub);
    return;
  }
  const cv::Size small((roi.width + shrink - 1) / shrink, (roi.height + shrink - 1) / shrink);
  cv::Mat small_img, m;
  cv::resize(img(roi), small_img, small, 0, 0, cv::INTER_AREA);
  cv::resize(sub, m, small, 0, 0, cv::INTER_NEAREST);
  cv::grabCut(small_img, m, cv::Rect(), bgd, fgd, 3, cv::GC_INIT_WITH_MASK);
  // Back to full resolution through a smooth mask (no staircase); the sure labels stay.
  const cv::Mat object = (m == cv::GC_FGD) | (m == cv::GC_PR_FGD);
  cv::Mat up;
  cv::resize(object, up, roi.size(), 0, 0, cv::INTER_LINEAR);
  cv::Mat result(roi.size(), CV_8UC1, cv::Scalar(cv::GC_PR_BGD));
  result.setTo(cv::GC_PR_FGD, up >= 128);
  sub.copyTo(result, (sub == cv::GC_BGD) | (sub == cv::GC_FGD));
  if (refine) cv::grabCut(img(roi), result, cv::Rect(), bgd, fgd, 1, cv::GC_EVAL_FREEZE_MODEL);
  result.copyTo(sub);
}

}  // namespace

namespace detail {

cv::Mat BorderModelForeground(const camera::View& view) {
  const cv::Mat img = Rgb(view);
  constexpr int kLevels = 32, kShift = 3;  // 8 grey levels per bin
  std::vector<int> hist(kLevels * kLevels * kLevels, 0);
  auto bin = [](const cv::Vec3b& p) {
    return ((p[0] >> kShift) * kLevels + (p[1] >> kShift)) * kLevels + (p[2] >> kShift);
  };
  const long samples =
      ForEachBorderPixel(img, [&](const cv::Vec3b& p) { ++hist[static_cast<size_t>(bin(p))]; });
  // A colour is background when the border shows it (or a neighbouring one: noise and shading
  // move a colour by a bin) often enough not to be the object reaching the border.
  const int min_count = std::max(2, static_cast<int>(samples / 1000));
  std::vector<std::uint8_t> bg(hist.size(), 0);
  for (int r = 0; r < kLevels; ++r)
    for (int g = 0; g < kLevels; ++g)
      for (int b = 0; b < kLevels; ++b) {
        if (hist[static_cast<size_t>((r * kLevels + g) * kLevels + b)] < min_count) continue;
        for (int dr = -1; dr <= 1; ++dr)
          for (int dg = -1; dg <= 1; ++dg)
            for (int db = -1; db <= 1; ++db) {
              const int R = r + dr, G = g + dg, B = b + db;
              if (R < 0 || G < 0 || B < 0 || R >= kLevels || G >= kLevels || B >= kLevels) continue;
              bg[static_cast<size_t>((R * kLevels + G) * kLevels + B)] = 1;
            }
      }
  cv::Mat fg(img.rows, img.cols, CV_8UC1);
  for (int v = 0; v < img.rows; ++v) {
    const cv::Vec3b* row = img.ptr<cv::Vec3b>(v);
    std::uint8_t* out = fg.ptr<std::uint8_t>(v);
    for (int u = 0; u < img.cols; ++u) out[u] = bg[static_cast<size_t>(bin(row[u]))] ? 0 : 255;
  }
  cv::morphologyEx(fg, fg, cv::MORPH_OPEN,
                   cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(3, 3)));
  return fg;
}

cv::Mat ShadowedBackground(const camera::View& view) {
  const cv::Mat img = Rgb(view);
  // Chromaticity of the linear radiance (the image is taken as sRGB-like, gamma 2.2): a shadow
  // scales the radiance, so it keeps the surface's chromaticity.
  float linear[256];
  for (int k = 0; k < 256; ++k) linear[k] = std::pow(k / 255.0f, 2.2f);
  constexpr int kChroma = 40;
  auto chroma = [&](const cv::Vec3b& p, float* sum) {
    const float r = linear[p[0]], g = linear[p[1]], b = linear[p[2]];
    *sum = r + g + b;
    if (*sum < 0.01f) return -1;  // too dark to have a colour
    const int cr = std::min(kChroma - 1, static_cast<int>(r / *sum * kChroma));
    const int cg = std::min(kChroma - 1, static_cast<int>(g / *sum * kChroma));
    return cr * kChroma + cg;
  };
  std::vector<int> count(kChroma * kChroma, 0);
  std::vector<float> brightest(kChroma * kChroma, 0);
  const long samples = ForEachBorderPixel(img, [&](const cv::Vec3b& p) {
    float sum = 0;
    const int c = chroma(p, &sum);
    if (c < 0) return;
    ++count[static_cast<size_t>(c)];
    brightest[static_cast<size_t>(c)] = std::max(brightest[static_cast<size_t>(c)], sum);
  });
  const int min_count = std::max(2, static_cast<int>(samples / 1000));
  std::vector<float> top(count.size(), 0);  // 0: not a border chromaticity
  for (int r = 0; r < kChroma; ++r)
    for (int g = 0; g < kChroma; ++g) {
      if (count[static_cast<size_t>(r * kChroma + g)] < min_count) continue;
      for (int dr = -1; dr <= 1; ++dr)
        for (int dg = -1; dg <= 1; ++dg) {
          const int R = r + dr, G = g + dg;
          if (R < 0 || G < 0 || R >= kChroma || G >= kChroma) continue;
          float& t = top[static_cast<size_t>(R * kChroma + G)];
          t = std::max(t, brightest[static_cast<size_t>(r * kChroma + g)]);
        }
    }
  cv::Mat out(img.rows, img.cols, CV_8UC1, cv::Scalar(0));
  for (int v = 0; v < img.rows; ++v) {
    const cv::Vec3b* row = img.ptr<cv::Vec3b>(v);
    std::uint8_t* o = out.ptr<std::uint8_t>(v);
    for (int u = 0; u < img.cols; ++u) {
      float sum = 0;
      const int c = chroma(row[u], &sum);
      if (c >= 0 && sum < top[static_cast<size_t>(c)]) o[u] = 255;
    }
  }
  return out;
}

cv::Mat SegmentOneView(const camera::View& view, const cv::Mat& initial, int shrink) {
  const cv::Mat img = Rgb(view);
  cv::Mat labels(img.rows, img.cols, CV_8UC1, cv::Scalar(cv::GC_PR_BGD));
  labels.setTo(cv::GC_PR_FGD, initial);
  const int band = BorderBand(img);
  labels.rowRange(0, band).setTo(cv::GC_BGD);
  labels.rowRange(img.rows - band, img.rows).setTo(cv::GC_BGD);
  labels.colRange(0, band).setTo(cv::GC_BGD);
  labels.colRange(img.cols - band, img.cols).setTo(cv::GC_BGD);
  GrabCutRegion(img, labels, shrink, true);
  return (labels == cv::GC_FGD) | (labels == cv::GC_PR_FGD);
}

void SegmentViews(const camera::ViewSet& views, const std::vector<size_t>& which,
                  const SilhouetteOptions& o, std::vector<Silhouette>& sil,
                  const std::function<Silhouette(size_t, const cv::Mat&)>& finish) {
  if (which.empty()) return;
  std::vector<cv::Mat> initial(views.size()), shadowed(views.size());
  internal::ParallelFor(which.size(), o.threads, [&](size_t j) {
    initial[which[j]] = BorderModelForeground(views.views[which[j]]);
    // Cast shadows fall on the table: without one the test is left out.
    if (views.support_plane) shadowed[which[j]] = ShadowedBackground(views.views[which[j]]);
  });
  for (const size_t i : which) {
    sil[i].mask = internal::FromMat(initial[i]);
    sil[i].segmentation.method = "auto";
    sil[i].segmentation.initial_px = cv::countNonZero(initial[i]);
  }
  Vector3d lo, hi;
  CommonViewBox(views, &lo, &hi);
  {
    // Coarse to fine: the box shrunk to what a quarter of the views may miss, at a quarter of
    // the voxels, padded by two of those voxels; the rounds carve it at full resolution.
    const SilhouetteLookup lookup(views, sil);
    const int coarse = std::max(16, o.voxel_grid / 2);
    const int tolerance = std::max(1, static_cast<int>(views.size()) / 4);
    const Carving c = Carve(views, lookup, lo, hi, coarse, tolerance + 1, o.threads);
    Vector3d a = Vector3d::Constant(std::numeric_limits<double>::infinity()), b = -a;
    for (int z = 0; z < coarse; ++z)
      for (int y = 0; y < coarse; ++y)
        for (int x = 0; x < coarse; ++x) {
          const size_t k = c.Index(x, y, z);
          if (static_cast<int>(c.outside[k]) > tolerance || c.inside[k] == 0) continue;
          a = a.cwiseMin(c.Centre(x, y, z));
          b = b.cwiseMax(c.Centre(x, y, z));
        }
    if (a.allFinite() && b.allFinite()) {
      lo = lo.cwiseMax(a - 2.5 * c.step * Vector3d::Ones());
      hi = hi.cwiseMin(b + 2.5 * c.step * Vector3d::Ones());
    }
  }
  std::vector<long> rejected(views.size(), 0);
  for (int round = 0; round < o.auto_rounds; ++round) {
    const SilhouetteLookup lookup(views, sil);
    // What a quarter of the views may have missed (the wide projection below); the projections
    // read no voxel that more views than that and two see outside.
    const int wide = std::max(1, static_cast<int>(views.size()) / 4);
    const Carving c = Carve(views, lookup, lo, hi, o.voxel_grid, wide + 2, o.threads);
    std::vector<Silhouette> next(which.size());
    internal::ParallelFor(which.size(), o.threads, [&](size_t j) {
      const size_t i = which[j];
      const camera::View& view = views.views[i];
      const cv::Mat img = Rgb(view);
      const cv::Mat disc = cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(5, 5));
      // Probable object: what every view but one agrees on, a voxel and a half above the table.
      cv::Mat agreed = ProjectAgreed(views, lookup, c, i, 1, 1.5);
      cv::dilate(agreed, agreed, disc);
      const cv::Mat current = internal::Wrap(sil[i].mask);
      if (round == 0) rejected[i] = cv::countNonZero(current & ~agreed);
      cv::Mat labels(img.rows, img.cols, CV_8UC1, cv::Scalar(cv::GC_BGD));
      // Possible object: what a quarter of the views may have missed, down to the table.
      cv::Mat possible = ProjectAgreed(views, lookup, c, i, wide);
      cv::dilate(possible, possible, disc);
      labels.setTo(cv::GC_PR_BGD, possible | agreed);
      // The first round trusts the views' agreement over the colour model (which misses an
      // object the colour of the backdrop behind it, in several views); later rounds refine the
      // last cut inside it.
      // Background in shadow is not taken for probable object, unless most
      // of the agreed region reads as shadow: then the object has the background's
      // chromaticity (a grey object before grey), and the test tells nothing.
      const cv::Mat probable = round == 0 ? agreed : cv::Mat(agreed & current);
      // (A new matrix: assigning an expression to a copy of `probable` would write into it.)
      const cv::Mat unshadowed = shadowed[i].empty() ? probable : cv::Mat(probable & ~shadowed[i]);
      labels.setTo(cv::GC_PR_FGD, 2 * cv::countNonZero(unshadowed) >= cv::countNonZero(probable)
                                      ? unshadowed
                                      : probable);
      const bool last = round + 1 == o.auto_rounds;
      GrabCutRegion(img, labels, o.auto_shrink, last);
      cv::Mat cut = (labels == cv::GC_FGD) | (labels == cv::GC_PR_FGD);
      {
        // Holes: until the last round every one is filled (the next carving must not lose the
        // object through a spot the cut missed); the last round's are GrabCut's own, the
        // background seen through a torus or a handle.
        if (round + 1 < o.auto_rounds) {
          cv::Mat padded;
          cv::copyMakeBorder(cut, padded, 1, 1, 1, 1, cv::BORDER_CONSTANT, 0);
          cv::floodFill(padded, cv::Point(0, 0), 128);
          cut.setTo(255, padded(cv::Rect(1, 1, cut.cols, cut.rows)) == 0);
        }
      }
      if (round + 1 == o.auto_rounds) {
        next[j] = finish(i, cut);
      } else {
        next[j].mask = internal::FromMat(cut);  // every part kept for the next carving
      }
    });
    for (size_t j = 0; j < which.size(); ++j) {
      const SegmentationInfo info = sil[which[j]].segmentation;
      sil[which[j]] = std::move(next[j]);
      sil[which[j]].segmentation = info;
    }
  }
  const std::vector<double> support =
      SilhouetteSupport(views, sil, lo, hi, o.voxel_grid, o.threads);
  for (const size_t i : which) {
    sil[i].segmentation.rejected_px = rejected[i];
    sil[i].segmentation.support = support[i];
  }
}

}  // namespace detail

void CommonViewBox(const camera::ViewSet& views, Vector3d* lo, Vector3d* hi) {
  Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
  Vector3d b = Vector3d::Zero();
  for (const auto& v : views.views) {
    const camera::Ray r = v.camera.BackProject({v.camera.K(0, 2), v.camera.K(1, 2)});
    const Eigen::Matrix3d M = Eigen::Matrix3d::Identity() - r.direction * r.direction.transpose();
    A += M;
    b += M * r.origin;
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(A);
  if (views.size() < 2 || !(es.eigenvalues()(0) > 1e-8 * std::max(1.0, es.eigenvalues()(2)))) {
    core::ThrowInvalid(views.source, "views", "parallel optical axes",
                       "the cameras' optical axes do not meet: no common view of an object");
  }
  const Vector3d c = A.ldlt().solve(b);
  double radius = std::numeric_limits<double>::infinity();
  for (const auto& v : views.views) {
    const double half_fov = std::min(std::atan2(0.5 * v.camera.width, v.camera.K(0, 0)),
                                     std::atan2(0.5 * v.camera.height, v.camera.K(1, 1)));
    radius = std::min(radius, (c - v.camera.Centre()).norm() * std::sin(half_fov));
  }
  // Half as large again: an object may reach out of some frames (the Middlebury dino does).
  radius *= 1.5;
  *lo = c - radius * Vector3d::Ones();
  *hi = c + radius * Vector3d::Ones();
}

std::vector<double> SilhouetteSupport(const camera::ViewSet& views,
                                      const std::vector<Silhouette>& silhouettes,
                                      const Vector3d& lo, const Vector3d& hi, int grid,
                                      int threads) {
  VISGRASP_ASSERT(views.size() == silhouettes.size());
  core::Validator("SilhouetteSupport")
      .Require(grid >= 8 && grid <= 512, "grid", grid, "must be in [8, 512]")
      .Require(lo.allFinite() && hi.allFinite() && (hi - lo).minCoeff() > 0, "box",
               (hi - lo).minCoeff(), "must be a finite box of positive size")
      .Throw();
  const SilhouetteLookup lookup(views, silhouettes);
  // ProjectAgreed with no tolerance reads no voxel that two views see outside.
  const Carving c = Carve(views, lookup, lo, hi, grid, 2, threads);
  std::vector<double> out(views.size(), 1.0);
  internal::ParallelFor(views.size(), threads, [&](size_t i) {
    const cv::Mat backed = ProjectAgreed(views, lookup, c, i, 0);
    const cv::Mat mask = internal::Wrap(silhouettes[i].mask);
    const double area = cv::countNonZero(mask);
    out[i] = area > 0 ? cv::countNonZero(mask & backed) / area : 0.0;
  });
  return out;
}

}  // namespace visgrasp::vision
