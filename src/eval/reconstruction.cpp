#include "visgrasp/eval/reconstruction.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <unordered_map>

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
               "must be > 0");
  v.Throw();
}

SilhouetteDistances::SilhouetteDistances(const camera::ViewSet& views,
                                         const std::vector<vision::Silhouette>& sil,
                                         const std::vector<Eigen::Vector3d>* points) {
  for (size_t i = 0; i < views.size(); ++i) {
    const camera::Camera& cam = views.views[i].camera;
    cameras_.push_back(cam);
    const core::Image& m = sil[i].mask;
    Map map;
    map.width = m.width;
    map.height = m.height;
    if (points != nullptr) {
      // The region: the object's pixels and the points' projections, 2 pixels around (the
      // bilinear lookup reads the next pixel; the border ring is background).
      int x0 = m.width, y0 = m.height, x1 = -1, y1 = -1;
      auto take = [&](int u, int v) {
        x0 = std::min(x0, u), y0 = std::min(y0, v), x1 = std::max(x1, u), y1 = std::max(y1, v);
      };
      for (int v = 0; v < m.height; ++v) {
        const std::uint8_t* row = m.pixels.data() + static_cast<size_t>(v) * m.width;
        for (int u = 0; u < m.width; ++u)
          if (row[u] != 0) take(u, v);
      }
      if (x1 >= 0) {  // no object pixel: the whole frame, as without points
        for (const Eigen::Vector3d& p : *points) {
          Eigen::Vector2d uv;
          if (cam.Project(p, &uv) && uv.x() >= 0 && uv.y() >= 0 && uv.x() <= m.width - 1 &&
              uv.y() <= m.height - 1)
            take(static_cast<int>(uv.x()), static_cast<int>(uv.y()));
        }
        map.x0 = std::max(0, x0 - 2);
        map.y0 = std::max(0, y0 - 2);
        map.width = std::min(m.width, x1 + 3) - map.x0;
        map.height = std::min(m.height, y1 + 3) - map.y0;
      }
    }
    const cv::Mat full(m.height, m.width, CV_8UC1, const_cast<std::uint8_t*>(m.pixels.data()));
    const cv::Mat mask = full(cv::Rect(map.x0, map.y0, map.width, map.height));
    cv::Mat inv = mask == 0, d_bg, d_obj;
    cv::distanceTransform(mask, d_bg, cv::DIST_L2, cv::DIST_MASK_PRECISE);  // inside: to background
    cv::distanceTransform(inv, d_obj, cv::DIST_L2, cv::DIST_MASK_PRECISE);  // outside: to object
    map.sdf.resize(static_cast<size_t>(map.width) * map.height);
    for (int v = 0; v < map.height; ++v)
      for (int u = 0; u < map.width; ++u) {
        // Pixel centres: the outline lies half a pixel beyond the last object pixel.
        map.sdf[static_cast<size_t>(v) * map.width + u] = mask.at<std::uint8_t>(v, u) != 0
                                                              ? -(d_bg.at<float>(v, u) - 0.5f)
                                                              : d_obj.at<float>(v, u) - 0.5f;
      }
    if (map.width != m.width || map.height != m.height) map.mask = m;
    maps_.push_back(std::move(map));
  }
}

float SilhouetteDistances::At(size_t view, int u, int v) const {
  const Map& m = maps_[view];
  const int x = u - m.x0, y = v - m.y0;
  if (x >= 0 && y >= 0 && x < m.width && y < m.height)
    return m.sdf[static_cast<size_t>(y) * m.width + x];
  // Beyond the region: background, at the distance of the nearest object pixel (as the
  // distance transform computes it: in float, from the squared integer distance).
  long best = std::numeric_limits<long>::max();
  for (int y = 0; y < m.mask.height; ++y)
    for (int x = 0; x < m.mask.width; ++x)
      if (m.mask.pixels[static_cast<size_t>(y) * m.mask.width + x] != 0) {
        const long dx = x - u, dy = y - v;
        best = std::min(best, dx * dx + dy * dy);
      }
  return std::sqrt(static_cast<float>(best)) - 0.5f;
}

std::optional<double> SilhouetteDistances::Signed(size_t i, const Eigen::Vector3d& p) const {
  const camera::Camera& c = cameras_[i];
  Eigen::Vector2d uv;
  if (!c.Project(p, &uv)) return std::nullopt;
  if (!(uv.x() >= 0 && uv.y() >= 0 && uv.x() <= c.width - 1 && uv.y() <= c.height - 1))
    return std::nullopt;
  const int u0 = std::min(static_cast<int>(uv.x()), c.width - 2),
            v0 = std::min(static_cast<int>(uv.y()), c.height - 2);
  const double fu = uv.x() - u0, fv = uv.y() - v0;
  auto at = [&](int u, int v) { return static_cast<double>(At(i, u, v)); };
  return (1 - fv) * ((1 - fu) * at(u0, v0) + fu * at(u0 + 1, v0)) +
         fv * ((1 - fu) * at(u0, v0 + 1) + fu * at(u0 + 1, v0 + 1));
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
  const SilhouetteDistances sd(views, sil, &points);
  // Pixel-equivalent at the object.
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (const auto& p : points) centre += p;
  centre /= std::max<size_t>(1, points.size());
  double mpp = 0;
  for (const auto& v : views.views) {
    const Eigen::Vector3d pc = v.camera.T_world_cam.Inverse() * centre;
    mpp += std::abs(pc.z()) / v.camera.K(0, 0);
  }
  a.metres_per_pixel = mpp / std::max<size_t>(1, views.size());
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

void CarveAndMeasure(const camera::ViewSet& views, const std::vector<vision::Silhouette>& sil,
                     const std::vector<Eigen::Vector3d>& points, const mesh::TriangleMesh& surface,
                     const AccuracyOptions& o, ReconstructionAccuracy& a) {
  // The dense visual hull by voxel carving over the surface's box (plus a margin).
  const vision::SilhouetteLookup hull(views, sil);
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
  for (int z = 0; z < n.z(); ++z)
    for (int y = 0; y < n.y(); ++y)
      for (int x = 0; x < n.x(); ++x) {
        const Eigen::Vector3d p = centre_of(x, y, z);
        if (hull.InsideHull(p)) {
          in[idx(x, y, z)] = 1;
          ++a.hull_voxels;
        }
      }
  // Hull boundary samples: on every voxel edge from an inside to an outside centre, the
  // crossing found by bisection with the hull test itself (to h / 2^12).
  std::vector<Eigen::Vector3d> boundary;
  const Eigen::Vector3i steps[3] = {Eigen::Vector3i(1, 0, 0), Eigen::Vector3i(0, 1, 0),
                                    Eigen::Vector3i(0, 0, 1)};
  for (int z = 0; z < n.z(); ++z)
    for (int y = 0; y < n.y(); ++y)
      for (int x = 0; x < n.x(); ++x) {
        const bool here = in[idx(x, y, z)];
        for (const auto& d : steps) {
          const int X = x + d.x(), Y = y + d.y(), Z = z + d.z();
          if (X >= n.x() || Y >= n.y() || Z >= n.z()) continue;
          if (static_cast<bool>(in[idx(X, Y, Z)]) == here) continue;
          Eigen::Vector3d a_in = centre_of(x, y, z), b_out = centre_of(X, Y, Z);
          if (!here) std::swap(a_in, b_out);
          for (int it = 0; it < 12; ++it) {
            const Eigen::Vector3d mid = 0.5 * (a_in + b_out);
            (hull.InsideHull(mid) ? a_in : b_out) = mid;
          }
          boundary.push_back(0.5 * (a_in + b_out));
        }
      }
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
