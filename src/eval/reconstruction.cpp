#include "visgrasp/eval/reconstruction.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <unordered_map>

#include "internal/parallel.hpp"
#include "visgrasp/core/error.hpp"
#include "visgrasp/mesh/distance.hpp"

namespace visgrasp::eval {

void AccuracyOptions::Validate() const {
  core::Validator v("AccuracyOptions");
  v.Require(inside_tolerance_px >= 0, "inside_tolerance_px", inside_tolerance_px, "must be >= 0")
      .Require(border_tolerance_px >= 0, "border_tolerance_px", border_tolerance_px, "must be >= 0")
      .Require(voxel_m > 1e-5 && voxel_m <= 0.001, "voxel_m", voxel_m,
               "must be in (1e-5, 0.001] m (1 mm or finer)")
      .Require(coverage_tolerance_px > 0, "coverage_tolerance_px", coverage_tolerance_px,
               "must be > 0")
      .Require(threads >= 1 && threads <= 256, "threads", threads, "must be in [1, 256]");
  v.Throw();
}

namespace {
constexpr int kEdgeCell = 8;  // pixels a side of an edge grid's cell

// A corner's signed distance as the distance transform computes it: the square root, in float,
// of the squared integer distance to the nearest pixel of the other kind; the outline half a
// pixel beyond. `sign` -1 inside the object, +1 outside.
double CornerDistance(double sign, long d2) {
  return sign * (std::sqrt(static_cast<float>(d2)) - 0.5f);
}

// The bilinear lookup of four corners (u0, v0), (u0 + 1, v0), (u0, v0 + 1), (u0 + 1, v0 + 1).
double Bilinear(const double d[4], double fu, double fv) {
  return (1 - fv) * ((1 - fu) * d[0] + fu * d[1]) + fv * ((1 - fu) * d[2] + fu * d[3]);
}

// Where a point projects in a view: the lookup's top-left corner and fractions, as
// SilhouetteDistances::Signed takes them; false outside the image.
bool LookupCorner(const camera::Camera& c, const Eigen::Vector3d& p, int* u0, int* v0, double* fu,
                  double* fv) {
  Eigen::Vector2d uv;
  if (!c.Project(p, &uv)) return false;
  if (!(uv.x() >= 0 && uv.y() >= 0 && uv.x() <= c.width - 1 && uv.y() <= c.height - 1))
    return false;
  *u0 = std::min(static_cast<int>(uv.x()), c.width - 2);
  *v0 = std::min(static_cast<int>(uv.y()), c.height - 2);
  *fu = uv.x() - *u0;
  *fv = uv.y() - *v0;
  return true;
}

// The pixel-equivalent at the points' centre: the mean over views of depth / focal length.
double MetresPerPixel(const camera::ViewSet& views, const std::vector<Eigen::Vector3d>& points) {
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (const auto& p : points) centre += p;
  centre /= std::max<size_t>(1, points.size());
  double mpp = 0;
  for (const auto& v : views.views) {
    const Eigen::Vector3d pc = v.camera.T_world_cam.Inverse() * centre;
    mpp += std::abs(pc.z()) / v.camera.K(0, 0);
  }
  return mpp / std::max<size_t>(1, views.size());
}
}  // namespace

SilhouetteDistances::SilhouetteDistances(const camera::ViewSet& views,
                                         const std::vector<vision::Silhouette>& sil,
                                         Lookup lookup) {
  for (size_t i = 0; i < views.size(); ++i) {
    cameras_.push_back(views.views[i].camera);
    const core::Image& m = sil[i].mask;
    const int w = m.width, h = m.height;
    auto object = [&](int u, int v) { return m.pixels[static_cast<size_t>(v) * w + u] != 0; };
    View view;
    view.width = w;
    if (lookup == Lookup::kNearestEdge) {
      // The edges lie within the object's box and one pixel around it.
      int x0 = w, y0 = h, x1 = -1, y1 = -1;
      size_t count = 0;
      for (int v = 0; v < h; ++v)
        for (int u = 0; u < w; ++u)
          if (object(u, v)) {
            x0 = std::min(x0, u), y0 = std::min(y0, v), x1 = std::max(x1, u), y1 = std::max(y1, v);
            ++count;
          }
      std::vector<Eigen::Vector2i> object_edge, background_edge;
      for (int v = std::max(0, y0 - 1); v <= std::min(h - 1, y1 + 1); ++v)
        for (int u = std::max(0, x0 - 1); u <= std::min(w - 1, x1 + 1); ++u) {
          const bool here = object(u, v);
          if ((u > 0 && object(u - 1, v) != here) || (u + 1 < w && object(u + 1, v) != here) ||
              (v > 0 && object(u, v - 1) != here) || (v + 1 < h && object(u, v + 1) != here))
            (here ? object_edge : background_edge).emplace_back(u, v);
        }
      // A silhouette of one kind only (empty, or the whole frame) has no edge: the maps.
      if (count > 0 && count < static_cast<size_t>(w) * h) {
        auto bucket = [&](std::vector<Eigen::Vector2i>& px, EdgeGrid& g) {
          g.cells_x = (w + kEdgeCell - 1) / kEdgeCell;
          g.cells_y = (h + kEdgeCell - 1) / kEdgeCell;
          g.start.assign(static_cast<size_t>(g.cells_x) * g.cells_y + 1, 0);
          auto cell = [&](const Eigen::Vector2i& p) {
            return static_cast<size_t>(p.y() / kEdgeCell) * g.cells_x + p.x() / kEdgeCell;
          };
          for (const auto& p : px) ++g.start[cell(p) + 1];
          for (size_t c = 1; c < g.start.size(); ++c) g.start[c] += g.start[c - 1];
          g.pixels.resize(px.size());
          std::vector<int> fill(g.start.begin(), g.start.end() - 1);
          for (const auto& p : px) g.pixels[static_cast<size_t>(fill[cell(p)]++)] = p;
        };
        bucket(object_edge, view.object_edge);
        bucket(background_edge, view.background_edge);
        view.mask = m;
        views_.push_back(std::move(view));
        continue;
      }
    }
    const cv::Mat mask(h, w, CV_8UC1, const_cast<std::uint8_t*>(m.pixels.data()));
    cv::Mat inv = mask == 0, d_bg, d_obj;
    cv::distanceTransform(mask, d_bg, cv::DIST_L2, cv::DIST_MASK_PRECISE);  // inside: to background
    cv::distanceTransform(inv, d_obj, cv::DIST_L2, cv::DIST_MASK_PRECISE);  // outside: to object
    view.sdf.resize(static_cast<size_t>(w) * h);
    for (int v = 0; v < h; ++v)
      for (int u = 0; u < w; ++u) {
        // Pixel centres: the outline lies half a pixel beyond the last object pixel.
        view.sdf[static_cast<size_t>(v) * w + u] =
            object(u, v) ? -(d_bg.at<float>(v, u) - 0.5f) : d_obj.at<float>(v, u) - 0.5f;
      }
    views_.push_back(std::move(view));
  }
}

void SilhouetteDistances::EdgeGrid::NearestSquared(const Eigen::Vector2i* q, int n,
                                                   long* best) const {
  // The cells around the first pixel, ring by ring; the others lie within a pixel of it.
  const int cu = q[0].x() / kEdgeCell, cv = q[0].y() / kEdgeCell;
  for (int k = 0; k < n; ++k) best[k] = std::numeric_limits<long>::max();
  auto visit = [&](int x, int y) {
    if (x < 0 || y < 0 || x >= cells_x || y >= cells_y) return;
    const size_t c = static_cast<size_t>(y) * cells_x + x;
    for (int e = start[c]; e < start[c + 1]; ++e) {
      const Eigen::Vector2i& p = pixels[static_cast<size_t>(e)];
      for (int k = 0; k < n; ++k) {
        const long dx = p.x() - q[k].x(), dy = p.y() - q[k].y();
        best[k] = std::min(best[k], dx * dx + dy * dy);
      }
    }
  };
  for (int r = 0; r <= std::max(cells_x, cells_y); ++r) {
    for (int dy = -r; dy <= r; ++dy) {
      if (dy == -r || dy == r) {
        for (int dx = -r; dx <= r; ++dx) visit(cu + dx, cv + dy);
      } else {
        visit(cu - r, cv + dy);
        visit(cu + r, cv + dy);
      }
    }
    // A pixel of a cell beyond ring r lies at least r cells' width from each query pixel (the
    // first is in the centre cell, the others at most a pixel further on).
    const long reach = static_cast<long>(r) * kEdgeCell;
    if (*std::max_element(best, best + n) <= reach * reach) break;
  }
}

std::optional<double> SilhouetteDistances::Signed(size_t i, const Eigen::Vector3d& p) const {
  const camera::Camera& c = cameras_[i];
  int u0 = 0, v0 = 0;
  double fu = 0, fv = 0;
  if (!LookupCorner(c, p, &u0, &v0, &fu, &fv)) return std::nullopt;
  double d[4];  // (u0, v0), (u0 + 1, v0), (u0, v0 + 1), (u0 + 1, v0 + 1)
  const View& view = views_[i];
  if (!view.sdf.empty()) {
    for (int k = 0; k < 4; ++k)
      d[k] = view.sdf[static_cast<size_t>(v0 + (k >> 1)) * view.width + u0 + (k & 1)];
  } else {
    Eigen::Vector2i inside[4], outside[4];
    int n_in = 0, n_out = 0, slot[4];
    for (int k = 0; k < 4; ++k) {
      const Eigen::Vector2i q(u0 + (k & 1), v0 + (k >> 1));
      const bool object = view.mask.pixels[static_cast<size_t>(q.y()) * view.width + q.x()] != 0;
      slot[k] = object ? n_in : n_out;
      (object ? inside[n_in++] : outside[n_out++]) = q;
      d[k] = object ? -1 : 1;  // the sign, until the distance is known
    }
    long d_in[4], d_out[4];
    if (n_in > 0) view.background_edge.NearestSquared(inside, n_in, d_in);
    if (n_out > 0) view.object_edge.NearestSquared(outside, n_out, d_out);
    for (int k = 0; k < 4; ++k)
      d[k] = CornerDistance(d[k], d[k] < 0 ? d_in[slot[k]] : d_out[slot[k]]);
  }
  return Bilinear(d, fu, fv);
}

namespace {

// Nearest-neighbour queries on a point set through a uniform bucket grid.
class PointGrid {
 public:
  PointGrid(const std::vector<Eigen::Vector3d>& pts, double cell) : pts_(pts), cell_(cell) {
    for (size_t i = 0; i < pts.size(); ++i)
      buckets_[Key(Cell(pts[i]))].push_back(static_cast<int>(i));
  }
  /// Indices of the k nearest points, nearest first.
  std::vector<int> KNearest(const Eigen::Vector3d& p, size_t k) const {
    std::vector<std::pair<double, int>> found;
    if (pts_.empty()) return {};
    const Eigen::Vector3i c = Cell(p);
    for (int r = 0; r < 4096; ++r) {
      for (int dx = -r; dx <= r; ++dx)
        for (int dy = -r; dy <= r; ++dy)
          for (int dz = -r; dz <= r; ++dz) {
            if (std::max({std::abs(dx), std::abs(dy), std::abs(dz)}) != r) continue;
            auto it = buckets_.find(Key(c + Eigen::Vector3i(dx, dy, dz)));
            if (it == buckets_.end()) continue;
            for (int i : it->second) found.emplace_back((pts_[i] - p).norm(), i);
          }
      if (found.size() >= k) {
        std::partial_sort(found.begin(), found.begin() + static_cast<long>(k), found.end());
        if (found[k - 1].first <= r * cell_) break;  // no farther ring can hold a nearer one
      }
      if (found.size() >= pts_.size()) break;
    }
    std::sort(found.begin(), found.end());
    std::vector<int> out;
    for (size_t i = 0; i < std::min(k, found.size()); ++i) out.push_back(found[i].second);
    return out;
  }

 private:
  Eigen::Vector3i Cell(const Eigen::Vector3d& p) const {
    return (p / cell_).array().floor().cast<int>().matrix();
  }
  static long long Key(const Eigen::Vector3i& c) {
    return (static_cast<long long>(c.x() + 1048576) << 42) ^
           (static_cast<long long>(c.y() + 1048576) << 21) ^
           static_cast<long long>(c.z() + 1048576);
  }
  const std::vector<Eigen::Vector3d>& pts_;
  double cell_;
  std::unordered_map<long long, std::vector<int>> buckets_;
};

}  // namespace

void CarveAndMeasure(const camera::ViewSet& views, const std::vector<vision::Silhouette>& sil,
                     const std::vector<Eigen::Vector3d>& points, const mesh::TriangleMesh& surface,
                     const AccuracyOptions& o, ReconstructionAccuracy& a);

ReconstructionAccuracy EvaluateReconstruction(const camera::ViewSet& views,
                                              const std::vector<vision::Silhouette>& sil,
                                              const std::vector<Eigen::Vector3d>& points,
                                              const mesh::TriangleMesh& surface,
                                              const mesh::TriangleMesh* truth,
                                              const AccuracyOptions& o) {
  o.Validate();
  ReconstructionAccuracy a;
  a.points = static_cast<int>(points.size());
  const SilhouetteDistances sd(views, sil, SilhouetteDistances::Lookup::kNearestEdge);
  a.metres_per_pixel = MetresPerPixel(views, points);
  // Where the support plane bounds the hull (the object's underside on the table), the plane is
  // the hull's border there: a point on it counts as on a border.
  Eigen::Vector4d plane = Eigen::Vector4d::Zero();
  if (views.support_plane) plane = *views.support_plane / views.support_plane->head<3>().norm();
  a.outside_points.assign(sd.size(), 0);
  for (const auto& p : points) {
    double worst = -std::numeric_limits<double>::infinity(),
           border = std::numeric_limits<double>::infinity();
    for (size_t i = 0; i < sd.size(); ++i) {
      const auto s = sd.Signed(i, p);
      if (!s) continue;
      if (*s > o.inside_tolerance_px) ++a.outside_points[i];
      worst = std::max(worst, *s);
      border = std::min(border, std::abs(*s));
    }
    if (!std::isfinite(worst)) continue;  // seen by no view: not consistent
    if (views.support_plane) {
      border = std::min(border, std::abs(plane.head<3>().dot(p) + plane[3]) / a.metres_per_pixel);
    }
    a.mean_outside_px += std::max(0.0, worst);
    a.max_outside_px = std::max(a.max_outside_px, worst);
    a.mean_border_px += border;
    if (worst <= o.inside_tolerance_px && border <= o.border_tolerance_px) ++a.consistent_points;
  }
  if (a.points > 0) {
    a.consistent_fraction = static_cast<double>(a.consistent_points) / a.points;
    a.mean_outside_px /= a.points;
    a.mean_border_px /= a.points;
  }
  if (o.carve_hull) CarveAndMeasure(views, sil, points, surface, o, a);
  if (truth == nullptr || truth->empty()) return a;
  a.truth_known = true;
  const mesh::MeshDistance to_truth(*truth);
  for (const auto& p : points) {
    const double d = to_truth.Distance(p);
    a.to_truth_mean_mm += 1e3 * d;
    a.to_truth_max_mm = std::max(a.to_truth_max_mm, 1e3 * d);
  }
  a.to_truth_mean_mm /= std::max(1, a.points);
  // Coverage: the true surface's area within the tolerance of the reconstruction.
  const mesh::MeshDistance to_recon(surface);
  double covered = 0, total = 0;
  const double tol = o.coverage_tolerance_px * a.metres_per_pixel;
  for (const auto& t : truth->triangles) {
    const Eigen::Vector3d& A = truth->vertices[t[0]];
    const Eigen::Vector3d& B = truth->vertices[t[1]];
    const Eigen::Vector3d& C = truth->vertices[t[2]];
    const double area = 0.5 * (B - A).cross(C - A).norm();
    total += area;
    if (to_recon.Distance((A + B + C) / 3) <= tol) covered += area;
  }
  a.coverage = total > 0 ? covered / total : 0;
  return a;
}

namespace {

// The squared distance from pixel (x, y) of kind `object` to the nearest pixel of the other kind
// within Chebyshev distance `max_ring`, ring by ring (after ring r every pixel not visited lies
// at least r + 1 away); -1 when there is none so near.
long NearestOtherSquared(const core::Image& m, int x, int y, bool object, int max_ring) {
  long best = std::numeric_limits<long>::max();
  auto visit = [&](int u, int v) {
    if (u < 0 || v < 0 || u >= m.width || v >= m.height) return;
    if ((m.pixels[static_cast<size_t>(v) * m.width + u] != 0) == object) return;
    const long dx = u - x, dy = v - y;
    best = std::min(best, dx * dx + dy * dy);
  };
  for (int r = 1; r <= max_ring; ++r) {
    for (int d = -r; d <= r; ++d) {
      visit(x + d, y - r);
      visit(x + d, y + r);
      if (d != -r && d != r) visit(x - r, y + d), visit(x + r, y + d);
    }
    if (best <= static_cast<long>(r + 1) * (r + 1)) return best;
  }
  return best == std::numeric_limits<long>::max() ? -1 : best;
}

}  // namespace

ReconstructionAccuracy SilhouetteConsistency(const camera::ViewSet& views,
                                             const std::vector<vision::Silhouette>& sil,
                                             const std::vector<Eigen::Vector3d>& points,
                                             const AccuracyOptions& o) {
  o.Validate();
  VISGRASP_ASSERT(views.size() == sil.size());
  // Where every pixel within kWindow of a lookup's four pixels is of one kind, the signed
  // distance there is at least kWindow + 0.5 in magnitude (the nearest pixel of the other kind
  // is at least kWindow + 1 away), beyond both tolerances: only its sign is needed. Elsewhere the
  // nearest pixel of the other kind lies within kWindow + 1 of each corner, so a search out to
  // kExact rings (7² > 2 (kWindow + 1)²) finds it: the distance is exact.
  constexpr int kWindow = 3, kExact = 6;
  bool fast = o.inside_tolerance_px < kWindow + 0.5 && o.border_tolerance_px < kWindow + 0.5;
  for (size_t i = 0; i < sil.size() && fast; ++i) {
    const core::Image& m = sil[i].mask;
    const cv::Mat mat(m.height, m.width, CV_8UC1, const_cast<std::uint8_t*>(m.pixels.data()));
    const int count = cv::countNonZero(mat);
    fast = count > 0 && count < m.width * m.height;  // an edge: the distances are the edges'
  }
  if (!fast) {
    AccuracyOptions ao = o;
    ao.carve_hull = false;
    return EvaluateReconstruction(views, sil, points, mesh::TriangleMesh(), nullptr, ao);
  }
  ReconstructionAccuracy a;
  a.points = static_cast<int>(points.size());
  a.metres_per_pixel = MetresPerPixel(views, points);
  a.outside_points.assign(views.size(), 0);
  Eigen::Vector4d plane = Eigen::Vector4d::Zero();
  if (views.support_plane) plane = *views.support_plane / views.support_plane->head<3>().norm();
  for (const auto& p : points) {
    bool seen = false, outside = false, border = false;
    for (size_t i = 0; i < views.size(); ++i) {
      int u0 = 0, v0 = 0;
      double fu = 0, fv = 0;
      if (!LookupCorner(views.views[i].camera, p, &u0, &v0, &fu, &fv)) continue;
      seen = true;
      const core::Image& m = sil[i].mask;
      auto object = [&](int u, int v) {
        return m.pixels[static_cast<size_t>(v) * m.width + u] != 0;
      };
      const bool kind = object(u0, v0);
      bool uniform = true;
      const int ua = std::max(0, u0 - kWindow), ub = std::min(m.width - 1, u0 + 1 + kWindow);
      const int va = std::max(0, v0 - kWindow), vb = std::min(m.height - 1, v0 + 1 + kWindow);
      for (int v = va; v <= vb && uniform; ++v) {
        const std::uint8_t* row = m.pixels.data() + static_cast<size_t>(v) * m.width;
        for (int u = ua; u <= ub; ++u)
          if ((row[u] != 0) != kind) {
            uniform = false;
            break;
          }
      }
      double s = kind ? -(kWindow + 0.5) : kWindow + 0.5;  // uniform: the sign and a bound
      if (!uniform) {
        double d[4];
        for (int k = 0; k < 4; ++k) {
          const int x = u0 + (k & 1), y = v0 + (k >> 1);
          const bool here = object(x, y);
          const long d2 = NearestOtherSquared(m, x, y, here, kExact);
          VISGRASP_ASSERT(d2 >= 0);
          d[k] = CornerDistance(here ? -1 : 1, d2);
        }
        s = Bilinear(d, fu, fv);
      }
      if (s > o.inside_tolerance_px) ++a.outside_points[i], outside = true;
      if (std::abs(s) <= o.border_tolerance_px) border = true;
    }
    if (!seen) continue;  // seen by no view: not consistent
    if (views.support_plane && !border)
      border =
          std::abs(plane.head<3>().dot(p) + plane[3]) / a.metres_per_pixel <= o.border_tolerance_px;
    if (!outside && border) ++a.consistent_points;
  }
  if (a.points > 0) a.consistent_fraction = static_cast<double>(a.consistent_points) / a.points;
  return a;
}

void CarveAndMeasure(const camera::ViewSet& views, const std::vector<vision::Silhouette>& sil,
                     const std::vector<Eigen::Vector3d>& points, const mesh::TriangleMesh& surface,
                     const AccuracyOptions& o, ReconstructionAccuracy& a) {
  // The dense visual hull by voxel carving over the surface's box (plus a margin).
  vision::SilhouetteLookup hull(views, sil);
  hull.BuildBoxTables();
  mesh::Box box = mesh::BoundingBox(surface);
  // voxel_m, coarsened for large objects so that the grid stays below ~300 voxels a side (a
  // 60 cm box at 1 mm would take 2e8 hull tests; the pixel-equivalent distances stay meaningful
  // as long as a voxel is not much larger than a pixel's footprint).
  const double h = std::max(o.voxel_m, (box.max - box.min).maxCoeff() / 300.0);
  box.min.array() -= 3 * h;
  box.max.array() += 3 * h;
  const Eigen::Vector3i n = ((box.max - box.min) / h).array().ceil().cast<int>().matrix();
  std::vector<char> in(static_cast<size_t>(n.x()) * n.y() * n.z(), 0);
  auto idx = [&](int x, int y, int z) { return (static_cast<size_t>(z) * n.y() + y) * n.x() + x; };
  auto centre_of = [&](int x, int y, int z) {
    return Eigen::Vector3d(box.min + h * Eigen::Vector3d(x + 0.5, y + 0.5, z + 0.5));
  };
  // Blocks of kBlock^3 voxels, rows of blocks in the worker threads. A view that sees a whole
  // block's centres on one side of its outline (SilhouetteLookup::TestBox) answers for all of
  // them; the others are asked voxel by voxel: the same voxels as InsideHull on each.
  constexpr int kBlock = 8;
  const Eigen::Vector3i blocks = (n.array() + kBlock - 1) / kBlock;
  std::vector<long> row_voxels(static_cast<size_t>(blocks.z()) * blocks.y(), 0);
  internal::ParallelFor(row_voxels.size(), o.threads, [&](size_t row) {
    const int bz = static_cast<int>(row) / blocks.y(), by = static_cast<int>(row) % blocks.y();
    long& count = row_voxels[row];
    std::vector<vision::Membership> given(hull.size());
    for (int bx = 0; bx < blocks.x(); ++bx) {
      const Eigen::Vector3i b0(bx * kBlock, by * kBlock, bz * kBlock);
      const Eigen::Vector3i b1 = (b0.array() + kBlock).min(n.array()).matrix();  // exclusive
      const Eigen::Vector3d lo = centre_of(b0.x(), b0.y(), b0.z()),
                            hi = centre_of(b1.x() - 1, b1.y() - 1, b1.z() - 1);
      bool out = false;
      for (size_t i = 0; i < hull.size() && !out; ++i) {
        given[i] = hull.TestBox(i, lo, hi);
        out = given[i] == vision::Membership::kOutside;
      }
      if (out) continue;
      for (int z = b0.z(); z < b1.z(); ++z)
        for (int y = b0.y(); y < b1.y(); ++y)
          for (int x = b0.x(); x < b1.x(); ++x)
            if (hull.InsideHullGiven(centre_of(x, y, z), given.data())) {
              in[idx(x, y, z)] = 1;
              ++count;
            }
    }
  });
  for (const long v : row_voxels) a.hull_voxels += v;
  // Hull boundary samples: on every voxel edge from an inside to an outside centre, the
  // crossing found by bisection with the hull test itself (to h / 2^12).
  std::vector<std::vector<Eigen::Vector3d>> slab_boundary(static_cast<size_t>(n.z()));
  const Eigen::Vector3i steps[3] = {Eigen::Vector3i(1, 0, 0), Eigen::Vector3i(0, 1, 0),
                                    Eigen::Vector3i(0, 0, 1)};
  internal::ParallelFor(static_cast<size_t>(n.z()), o.threads, [&](size_t zs) {
    const int z = static_cast<int>(zs);
    std::vector<Eigen::Vector3d>& out = slab_boundary[zs];
    std::vector<vision::Membership> given(hull.size());
    for (int y = 0; y < n.y(); ++y)
      for (int x = 0; x < n.x(); ++x) {
        const bool here = in[idx(x, y, z)];
        for (const auto& d : steps) {
          const int X = x + d.x(), Y = y + d.y(), Z = z + d.z();
          if (X >= n.x() || Y >= n.y() || Z >= n.z()) continue;
          if (static_cast<bool>(in[idx(X, Y, Z)]) == here) continue;
          Eigen::Vector3d a_in = centre_of(x, y, z), b_out = centre_of(X, Y, Z);
          if (!here) std::swap(a_in, b_out);
          // The views that see the whole edge on one side answer for every midpoint.
          for (size_t i = 0; i < hull.size(); ++i)
            given[i] = hull.TestBox(i, a_in.cwiseMin(b_out), a_in.cwiseMax(b_out));
          for (int it = 0; it < 12; ++it) {
            const Eigen::Vector3d mid = 0.5 * (a_in + b_out);
            (hull.InsideHullGiven(mid, given.data()) ? a_in : b_out) = mid;
          }
          out.push_back(0.5 * (a_in + b_out));
        }
      }
  });
  std::vector<Eigen::Vector3d> boundary;
  for (const auto& b : slab_boundary) boundary.insert(boundary.end(), b.begin(), b.end());
  // Point-to-hull distance: to the plane fitted to the nearest boundary samples (the samples are
  // about one voxel apart, so the nearest sample alone would be up to h / 2 off).
  const PointGrid grid(boundary, 4 * h);
  for (const auto& p : points) {
    const std::vector<int> near = grid.KNearest(p, 8);
    double d =
        near.empty() ? std::numeric_limits<double>::infinity() : (boundary[near[0]] - p).norm();
    if (near.size() >= 3 && d < 2 * h) {
      Eigen::Vector3d mean = Eigen::Vector3d::Zero();
      for (int k : near) mean += boundary[k];
      mean /= static_cast<double>(near.size());
      Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
      for (int k : near) C += (boundary[k] - mean) * (boundary[k] - mean).transpose();
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(C);
      d = std::abs(es.eigenvectors().col(0).dot(p - mean));
    }
    a.to_hull_mean_mm += 1e3 * d;
    a.to_hull_max_mm = std::max(a.to_hull_max_mm, 1e3 * d);
  }
  a.to_hull_mean_mm /= std::max(1, a.points);
  a.to_hull_mean_px = a.metres_per_pixel > 0 ? 1e-3 * a.to_hull_mean_mm / a.metres_per_pixel : 0;
  a.hull_voxel_mm = 1e3 * h;
}

}  // namespace visgrasp::eval
