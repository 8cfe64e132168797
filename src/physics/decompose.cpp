#include <VHACD.h>

#include <chrono>
#include <map>
#include <mutex>

#include "internal/qhull.hpp"
#include "visgrasp/core/error.hpp"
#include "visgrasp/mesh/distance.hpp"
#include "visgrasp/physics/physics.hpp"

namespace visgrasp::physics {
namespace {

// FNV-1a over the mesh's bytes and the options: the cache key.
uint64_t Fingerprint(const mesh::TriangleMesh& m, const DecompositionOptions& o) {
  uint64_t h = 1469598103934665603ull;
  auto add = [&](const void* data, size_t n) {
    const auto* p = static_cast<const unsigned char*>(data);
    for (size_t i = 0; i < n; ++i) h = (h ^ p[i]) * 1099511628211ull;
  };
  for (const auto& v : m.vertices) add(v.data(), 3 * sizeof(double));
  for (const auto& t : m.triangles) add(t.data(), 3 * sizeof(int));
  add(&o.max_hulls, sizeof o.max_hulls);
  add(&o.resolution, sizeof o.resolution);
  add(&o.max_vertices_per_hull, sizeof o.max_vertices_per_hull);
  add(&o.convex_fraction, sizeof o.convex_fraction);
  return h;
}

// The convex hull of the mesh's vertices (qhull): its vertices and volume; empty when degenerate.
std::vector<Eigen::Vector3d> ConvexHull(const mesh::TriangleMesh& m, double* volume) {
  std::vector<coordT> coords;
  for (const auto& v : m.vertices) coords.insert(coords.end(), {v.x(), v.y(), v.z()});
  internal::Qhull q(3, coords, "Qt");
  *volume = 0;
  std::vector<Eigen::Vector3d> out;
  if (!q.ok()) return out;
  qhT* qh = q.qh();
  Eigen::Vector3d inner = Eigen::Vector3d::Zero();
  for (const auto& v : m.vertices) inner += v;
  inner /= static_cast<double>(m.vertices.size());
  // Triangulated (Qt) facets: the volume as tetrahedra from a point inside.
  facetT* facet;
  FORALLfacets {
    Eigen::Vector3d p[3];
    int k = 0;
    vertexT *vertex, **vertexp;
    FOREACHvertex_(facet->vertices) {
      if (k < 3) p[k] = Eigen::Vector3d(vertex->point[0], vertex->point[1], vertex->point[2]);
      ++k;
    }
    if (k == 3) *volume += std::abs((p[0] - inner).dot((p[1] - inner).cross(p[2] - inner))) / 6;
  }
  vertexT* vertex;
  FORALLvertices { out.emplace_back(vertex->point[0], vertex->point[1], vertex->point[2]); }
  return out;
}

std::mutex cache_mutex;
std::map<uint64_t, ConvexDecomposition>& Cache() {
  static std::map<uint64_t, ConvexDecomposition> cache;
  return cache;
}

}  // namespace

void DecompositionOptions::Validate() const {
  core::Validator("DecompositionOptions")
      .Require(max_hulls >= 1 && max_hulls <= 256, "max_hulls", max_hulls, "must be in [1, 256]")
      .Require(resolution >= 1000 && resolution <= 10000000, "resolution", resolution,
               "must be in [1000, 10000000]")
      .Require(max_vertices_per_hull >= 8 && max_vertices_per_hull <= 1024, "max_vertices_per_hull",
               max_vertices_per_hull, "must be in [8, 1024]")
      .Throw();
}

ConvexDecomposition Decompose(const mesh::TriangleMesh& m, const DecompositionOptions& o) {
  o.Validate();
  if (m.empty()) {
    throw core::Error(core::ErrorKind::kInvalidInput, "", "object", "empty mesh",
                      "nothing to decompose");
  }
  const uint64_t key = Fingerprint(m, o);
  {
    std::lock_guard<std::mutex> lock(cache_mutex);
    const auto it = Cache().find(key);
    if (it != Cache().end()) {
      ConvexDecomposition d = it->second;
      d.cached = true;
      d.time_ms = 0;
      return d;
    }
  }
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<double> points;
  points.reserve(3 * m.vertices.size());
  for (const auto& v : m.vertices) points.insert(points.end(), {v.x(), v.y(), v.z()});
  std::vector<uint32_t> triangles;
  triangles.reserve(3 * m.triangles.size());
  for (const auto& t : m.triangles)
    for (int k = 0; k < 3; ++k) triangles.push_back(static_cast<uint32_t>(t[k]));
  // A (nearly) convex object is its own hull: V-HACD would only carve its voxels into pieces.
  double hull_volume = 0;
  std::vector<Eigen::Vector3d> hull = ConvexHull(m, &hull_volume);
  const double volume = std::abs(mesh::Volume(m));
  ConvexDecomposition d;
  std::vector<std::pair<Eigen::Vector3d, double>> faces;  // the hulls' face centres and areas
  if (hull.size() >= 4 && volume >= o.convex_fraction * hull_volume) {
    d.hulls.push_back(std::move(hull));
    d.convex = true;
    d.time_ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    std::lock_guard<std::mutex> lock(cache_mutex);
    Cache().emplace(key, d);
    return d;
  }
  VHACD::IVHACD::Parameters p;
  p.m_maxConvexHulls = static_cast<uint32_t>(o.max_hulls);
  p.m_resolution = static_cast<uint32_t>(o.resolution);
  p.m_maxNumVerticesPerCH = static_cast<uint32_t>(o.max_vertices_per_hull);
  p.m_asyncACD = false;
  VHACD::IVHACD* vhacd = VHACD::CreateVHACD();
  const bool ok = vhacd->Compute(points.data(), static_cast<uint32_t>(m.vertices.size()),
                                 triangles.data(), static_cast<uint32_t>(m.triangles.size()), p);
  if (ok) {
    for (uint32_t i = 0; i < vhacd->GetNConvexHulls(); ++i) {
      VHACD::IVHACD::ConvexHull ch;
      if (!vhacd->GetConvexHull(i, ch) || ch.m_points.size() < 4) continue;
      std::vector<Eigen::Vector3d> hull;
      for (const auto& v : ch.m_points) hull.emplace_back(v.mX, v.mY, v.mZ);
      for (const auto& t : ch.m_triangles) {
        const Eigen::Vector3d& a = hull[t.mI0];
        const Eigen::Vector3d& b = hull[t.mI1];
        const Eigen::Vector3d& c = hull[t.mI2];
        faces.emplace_back((a + b + c) / 3, 0.5 * (b - a).cross(c - a).norm());
      }
      d.hulls.push_back(std::move(hull));
    }
  }
  vhacd->Release();
  if (d.hulls.empty()) {
    throw core::Error(core::ErrorKind::kInvalidInput, "", "object",
                      std::to_string(m.vertices.size()) + " vertices",
                      "V-HACD found no convex piece (is the mesh closed?)");
  }
  // How closely the pieces follow the mesh: how far their faces stand out of it (area-weighted
  // over the face centres outside the mesh; a piece's faces inside the object are no error, a
  // single hull's faces across a cavity are).
  const mesh::MeshDistance distance(m);
  double area = 0;
  for (const auto& [x, a] : faces) {
    const double e = distance.Contains(x) ? 0.0 : distance.Distance(x);
    d.mean_distance_m += a * e;
    d.max_distance_m = std::max(d.max_distance_m, e);
    area += a;
  }
  d.mean_distance_m /= std::max(area, 1e-18);
  d.time_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  std::lock_guard<std::mutex> lock(cache_mutex);
  Cache().emplace(key, d);
  return d;
}

}  // namespace visgrasp::physics
