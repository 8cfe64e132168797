#include "visgrasp/recon/preshape.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <mutex>

#include "internal/cdd.hpp"
#include "internal/qhull.hpp"
#include "visgrasp/core/error.hpp"

namespace visgrasp::recon {
namespace {

using core::ToText;
using Eigen::Vector3d;

// Cameras closer together than this, or a bounding polyhedron thinner than this, bound no object.
constexpr double kMinBaseline = 1e-6;  // m

void Dedupe(std::vector<Vector3d>& pts, double tol) {
  std::vector<Vector3d> out;
  for (const auto& p : pts) {
    bool dup = false;
    for (const auto& q : out) {
      if ((p - q).norm() <= tol) {
        dup = true;
        break;
      }
    }
    if (!dup) out.push_back(p);
  }
  pts = std::move(out);
}

// {x : A x <= 0} = {0} (the polyhedron is bounded) iff the rows' normals positively span R^3,
// i.e. the origin lies strictly inside their convex hull: checked with qhull, robustly, before
// and independently of the vertex enumeration.
bool NormalsPositivelySpan(const Eigen::Matrix<double, Eigen::Dynamic, 3>& A) {
  if (A.rows() < 4) return false;
  std::vector<coordT> coords;
  for (Eigen::Index i = 0; i < A.rows(); ++i) {
    const Vector3d n = A.row(i).transpose().normalized();
    coords.insert(coords.end(), {n.x(), n.y(), n.z()});
  }
  internal::Qhull hull(3, coords, "");
  bool inside = hull.ok();
  if (inside) {
    qhT* qh = hull.qh();  // FORALLfacets reads `qh`
    facetT* facet;
    FORALLfacets {
      if (!(facet->offset < -1e-9)) inside = false;
    }
  }
  return inside;
}

[[noreturn]] void ThrowUnbounded(const std::string& source, const std::string& value) {
  core::ThrowInvalid(source, "bounding polyhedron", "unbounded (" + value + ")",
                     "the views do not surround the object: add views from other directions "
                     "(or silhouettes leave the image on too many sides)");
}

}  // namespace

HalfSpaces BoundingHalfSpaces(const camera::ViewSet& views,
                              const std::vector<vision::Silhouette>& sil, bool use_support_plane) {
  VISGRASP_ASSERT(views.size() == sil.size());
  std::vector<Eigen::RowVector3d> rows;
  std::vector<double> ds;
  HalfSpaces h;
  for (size_t i = 0; i < views.size(); ++i) {
    const camera::Camera& cam = views.views[i].camera;
    const vision::Silhouette& s = sil[i];
    if (s.box.empty()) continue;
    // A mask pixel is object when its centre is: the true outline lies between the last object
    // pixel centre and the next background one, so a full pixel of margin keeps the box
    // conservative (the polyhedron must contain the visual hull).
    const double u0 = s.box.u0 - 1.0, u1 = s.box.u1 + 1.0, v0 = s.box.v0 - 1.0, v1 = s.box.v1 + 1.0;
    const Eigen::Vector2d corners[4] = {{u0, v0}, {u1, v0}, {u1, v1}, {u0, v1}};
    const bool skip[4] = {s.touches_top, s.touches_right, s.touches_bottom, s.touches_left};
    const Vector3d centre_dir = cam.BackProject({0.5 * (u0 + u1), 0.5 * (v0 + v1)}).direction;
    const Vector3d C = cam.Centre();
    for (int k = 0; k < 4; ++k) {
      if (skip[k]) {
        ++h.sides_skipped;
        continue;
      }
      const Vector3d a = cam.BackProject(corners[k]).direction;
      const Vector3d b = cam.BackProject(corners[(k + 1) % 4]).direction;
      Vector3d n = a.cross(b);
      if (n.norm() < 1e-12) continue;
      n.normalize();
      if (n.dot(centre_dir) > 0) n = -n;  // outward: the box's inside has n . (x - C) <= 0
      rows.push_back(n.transpose());
      ds.push_back(n.dot(C));
      h.view.push_back(static_cast<int>(i));
    }
  }
  if (use_support_plane && views.support_plane) {
    const Eigen::Vector4d& p = *views.support_plane;
    const double len = p.head<3>().norm();
    // a x + b y + c z + d >= 0  <=>  -(a, b, c) . x <= d
    rows.push_back(-p.head<3>().transpose() / len);
    ds.push_back(p[3] / len);
    h.view.push_back(-1);
  }
  h.A.resize(static_cast<Eigen::Index>(rows.size()), 3);
  h.d.resize(static_cast<Eigen::Index>(rows.size()));
  for (size_t r = 0; r < rows.size(); ++r) {
    h.A.row(static_cast<Eigen::Index>(r)) = rows[r];
    h.d[static_cast<Eigen::Index>(r)] = ds[r];
  }
  return h;
}

std::vector<Vector3d> PolyhedronVertices(const HalfSpaces& h, const std::string& source) {
  if (h.rows() < 4) {
    core::ThrowInvalid(source, "bounding planes", ToText(h.rows()),
                       "fewer than 4 bounding planes: the views cannot bound the object");
  }
  if (!NormalsPositivelySpan(h.A)) ThrowUnbounded(source, "the planes leave a direction open");
  std::lock_guard<std::mutex> lock(internal::CddMutex());
  // cdd's H-representation: rows [b  -A] meaning b - A x >= 0. Work relative to a local origin
  // (the mean plane offset point) to keep the numbers well scaled.
  const dd_rowrange m = static_cast<dd_rowrange>(h.rows());
  dd_MatrixPtr M = dd_CreateMatrix(m, 4);
  M->representation = dd_Inequality;
  M->numbtype = dd_Real;
  for (dd_rowrange i = 0; i < m; ++i) {
    dd_set_d(M->matrix[i][0], h.d[i]);
    for (int j = 0; j < 3; ++j) dd_set_d(M->matrix[i][j + 1], -h.A(i, j));
  }
  dd_ErrorType err = dd_NoError;
  dd_PolyhedraPtr poly = dd_DDMatrix2Poly(M, &err);
  if (err != dd_NoError || poly == nullptr) {
    // Floating-point cddlib gives up on nearly degenerate systems (nearly parallel planes):
    // the bounded case is then small enough for the exhaustive enumeration.
    if (poly != nullptr) dd_FreePolyhedra(poly);
    dd_FreeMatrix(M);
    std::vector<Vector3d> vertices = PolyhedronVerticesBruteForce(h, 1e-9);
    if (vertices.empty()) {
      core::ThrowInvalid(source, "bounding polyhedron", "empty",
                         "the silhouettes' bounding boxes do not intersect: inconsistent "
                         "calibration or silhouettes of different objects");
    }
    return vertices;
  }
  dd_MatrixPtr G = dd_CopyGenerators(poly);
  std::vector<Vector3d> vertices;
  int rays = 0;
  for (dd_rowrange i = 0; i < G->rowsize; ++i) {
    const double t = dd_get_d(G->matrix[i][0]);
    const bool is_line = set_member(i + 1, G->linset);
    if (t > 0.5 && !is_line) {
      vertices.emplace_back(dd_get_d(G->matrix[i][1]), dd_get_d(G->matrix[i][2]),
                            dd_get_d(G->matrix[i][3]));
    } else {
      ++rays;
    }
  }
  dd_FreeMatrix(G);
  dd_FreePolyhedra(poly);
  dd_FreeMatrix(M);
  if (vertices.empty()) {
    core::ThrowInvalid(source, "bounding polyhedron", "empty",
                       "the silhouettes' bounding boxes do not intersect: inconsistent calibration "
                       "or silhouettes of different objects");
  }
  if (rays > 0) ThrowUnbounded(source, ToText(rays) + " rays");
  Dedupe(vertices, 1e-9);
  return vertices;
}

std::vector<Vector3d> PolyhedronVerticesBruteForce(const HalfSpaces& h, double tol) {
  std::vector<Vector3d> out;
  const int m = static_cast<int>(h.rows());
  for (int i = 0; i < m; ++i)
    for (int j = i + 1; j < m; ++j)
      for (int k = j + 1; k < m; ++k) {
        Eigen::Matrix3d A;
        A.row(0) = h.A.row(i);
        A.row(1) = h.A.row(j);
        A.row(2) = h.A.row(k);
        if (std::abs(A.determinant()) < 1e-12) continue;
        const Vector3d x = A.partialPivLu().solve(Vector3d(h.d[i], h.d[j], h.d[k]));
        if (((h.A * x - h.d).array() <= tol).all()) out.push_back(x);
      }
  Dedupe(out, 1e-7);
  return out;
}

mesh::TriangleMesh ConvexHullMesh(const std::vector<Vector3d>& points) {
  mesh::TriangleMesh out;
  if (points.size() < 4) return out;
  std::vector<coordT> coords;
  coords.reserve(points.size() * 3);
  for (const auto& p : points) coords.insert(coords.end(), {p.x(), p.y(), p.z()});
  QHULL_LIB_CHECK
  internal::Qhull hull(3, coords, "Qt");
  if (hull.ok()) {
    qhT* qh = hull.qh();  // FORALLfacets reads `qh`
    out.vertices = points;
    Vector3d centre = Vector3d::Zero();
    for (const auto& p : points) centre += p;
    centre /= static_cast<double>(points.size());
    facetT* facet;
    FORALLfacets {
      int ids[3], k = 0;
      vertexT *vertex, **vertexp;
      FOREACHvertex_(facet->vertices) {
        if (k < 3) ids[k] = qh_pointid(qh, vertex->point);
        ++k;
      }
      if (k != 3) continue;
      Eigen::Vector3i t(ids[0], ids[1], ids[2]);
      const Vector3d n = (points[t[1]] - points[t[0]]).cross(points[t[2]] - points[t[0]]);
      if (n.dot(points[t[0]] - centre) < 0) std::swap(t[1], t[2]);
      out.triangles.push_back(t);
    }
  }
  // Drop points that are not hull vertices.
  if (!out.triangles.empty()) {
    std::vector<int> remap(out.vertices.size(), -1);
    std::vector<Vector3d> kept;
    for (auto& t : out.triangles)
      for (int k = 0; k < 3; ++k) {
        if (remap[t[k]] < 0) {
          remap[t[k]] = static_cast<int>(kept.size());
          kept.push_back(out.vertices[t[k]]);
        }
        t[k] = remap[t[k]];
      }
    out.vertices = std::move(kept);
    mesh::ComputeVertexNormals(out);
  }
  return out;
}

double Ellipsoid::Level(const Vector3d& p) const {
  const Vector3d q = axes.transpose() * (p - centre);
  return q.cwiseQuotient(semi_axes).squaredNorm();
}

Vector3d Ellipsoid::Normal(const Vector3d& p) const {
  const Vector3d q = axes.transpose() * (p - centre);
  const Vector3d g = q.cwiseQuotient(semi_axes.cwiseProduct(semi_axes));
  return (axes * g).normalized();
}

Vector3d Ellipsoid::SurfacePoint(const Vector3d& dir) const {
  const Vector3d q = axes.transpose() * dir.normalized();
  const double s = 1.0 / q.cwiseQuotient(semi_axes).norm();
  return centre + s * dir.normalized();
}

mesh::TriangleMesh Ellipsoid::Mesh(int parallels, int meridians) const {
  mesh::TriangleMesh m;
  m.vertices.push_back(centre + semi_axes[0] * axes.col(0));
  for (int j = 1; j <= parallels; ++j) {
    const double th = M_PI * j / (parallels + 1);
    for (int i = 0; i < meridians; ++i) {
      const double ph = 2 * M_PI * i / meridians;
      const Vector3d q(std::cos(th), std::sin(th) * std::cos(ph), std::sin(th) * std::sin(ph));
      m.vertices.push_back(centre + axes * q.cwiseProduct(semi_axes));
    }
  }
  m.vertices.push_back(centre - semi_axes[0] * axes.col(0));
  const int south = static_cast<int>(m.vertices.size()) - 1;
  auto id = [&](int j, int i) { return 1 + (j - 1) * meridians + (i % meridians); };
  for (int i = 0; i < meridians; ++i) m.triangles.emplace_back(0, id(1, i), id(1, i + 1));
  for (int j = 1; j < parallels; ++j)
    for (int i = 0; i < meridians; ++i) {
      m.triangles.emplace_back(id(j, i), id(j + 1, i), id(j + 1, i + 1));
      m.triangles.emplace_back(id(j, i), id(j + 1, i + 1), id(j, i + 1));
    }
  for (int i = 0; i < meridians; ++i)
    m.triangles.emplace_back(south, id(parallels, i + 1), id(parallels, i));
  if (mesh::Volume(m) < 0) mesh::FlipOrientation(m);
  mesh::ComputeVertexNormals(m);
  return m;
}

Ellipsoid FitPseudoInertiaEllipsoid(const std::vector<Vector3d>& vertices, const Vector3d& centre,
                                    double margin) {
  VISGRASP_ASSERT(!vertices.empty());
  Vector3d mean = Vector3d::Zero();
  for (const auto& v : vertices) mean += v;
  mean /= static_cast<double>(vertices.size());
  Eigen::Matrix3d I = Eigen::Matrix3d::Zero();  // the paper's central moments mu_ijk
  for (const auto& v : vertices) I += (v - mean) * (v - mean).transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(I);
  Ellipsoid e;
  e.centre = centre;
  // Descending order: column 0 is the major axis.
  for (int k = 0; k < 3; ++k) {
    e.axes.col(k) = es.eigenvectors().col(2 - k);
    e.semi_axes[k] = std::sqrt(std::max(es.eigenvalues()(2 - k), 1e-6 * es.eigenvalues()(2)));
  }
  if (e.axes.determinant() < 0) e.axes.col(2) *= -1;
  double worst = 0;
  for (const auto& v : vertices) worst = std::max(worst, e.Level(v));
  e.semi_axes *= std::sqrt(worst) * (1.0 + margin);
  return e;
}

void PreshapeOptions::Validate() const {
  core::Validator v("PreshapeOptions");
  v.Require(margin >= 0 && margin <= 1, "margin", margin, "must be in [0, 1]")
      .Require(fingers >= 2 && fingers <= 8, "fingers", fingers, "must be in [2, 8]")
      .Require(support_clearance >= 0, "support_clearance", support_clearance, "must be >= 0 m");
  v.Throw();
}

const char* PrincipalPlaneName(int plane) {
  static const char* const kNames[3] = {"perpendicular to the major axis",
                                        "perpendicular to the middle axis",
                                        "perpendicular to the minor axis"};
  if (plane < 0 || plane > 2) return "a sampled plane normal";
  return kNames[plane];
}

InitialGrasp InitialGraspOnPlane(const Ellipsoid& e, int fingers, int plane,
                                 const std::optional<Eigen::Vector4d>& support, double offset) {
  VISGRASP_ASSERT(plane >= 0 && plane < 3 && fingers >= 2 && std::abs(offset) < 1);
  auto height = [&](const Vector3d& p) {
    if (!support) return std::numeric_limits<double>::infinity();
    return (support->head<3>().dot(p) + (*support)[3]) / support->head<3>().norm();
  };
  // The section's centre: `offset` semi-axes along the plane's axis, on the side away from the
  // support. The section is the ellipse of semi-axes sqrt(1 - offset^2) s_i, s_j.
  Vector3d axis = e.axes.col(plane);
  if (support && axis.dot(support->head<3>()) < 0) axis = -axis;
  const Vector3d centre = e.centre + offset * e.semi_axes[plane] * axis;
  const double shrink = std::sqrt(1 - offset * offset);
  auto contacts_for = [&](double phase) {
    const int i = (plane + 1) % 3, j = (plane + 2) % 3;
    std::vector<Vector3d> pts;
    for (int f = 0; f < fingers; ++f) {
      const double th = phase + 2 * M_PI * f / fingers;
      const double r =
          shrink / std::hypot(std::cos(th) / e.semi_axes[i], std::sin(th) / e.semi_axes[j]);
      pts.push_back(centre + r * (std::cos(th) * e.axes.col(i) + std::sin(th) * e.axes.col(j)));
    }
    return pts;
  };
  // The phase that keeps the lowest contact highest (36 samples of one finger period).
  InitialGrasp g;
  g.plane = plane;
  g.clearance_m = -std::numeric_limits<double>::infinity();
  for (int s = 0; s < 36; ++s) {
    const double phase = 2 * M_PI / fingers * s / 36.0;
    double low = std::numeric_limits<double>::infinity();
    for (const auto& p : contacts_for(phase)) low = std::min(low, height(p));
    if (low > g.clearance_m + 1e-12) {
      g.clearance_m = low;
      g.phase = phase;
    }
    if (!support) break;
  }
  g.contacts = contacts_for(g.phase);
  for (const auto& p : g.contacts) g.normals.push_back(e.Normal(p));
  g.plane_normal = e.axes.col(plane);
  g.offset = offset;
  g.reason = PrincipalPlaneName(plane);
  return g;
}

InitialGrasp InitialGraspConfiguration(const Ellipsoid& e, int fingers,
                                       const std::optional<Eigen::Vector4d>& support,
                                       double clearance) {
  InitialGrasp best;
  best.clearance_m = -std::numeric_limits<double>::infinity();
  bool found = false;
  for (int plane = 0; plane < 3 && !found; ++plane) {
    InitialGrasp g = InitialGraspOnPlane(e, fingers, plane, support);
    found = g.clearance_m >= clearance;
    if (found || g.clearance_m > best.clearance_m) best = std::move(g);
  }
  best.above_support = found;
  best.reason = std::string(PrincipalPlaneName(best.plane)) +
                (best.plane == 0 ? " (the paper's choice)"
                 : found ? ": the planes before it put a contact under the support clearance"
                         : ": no principal plane keeps every contact above the support "
                           "clearance; the highest one was taken");
  return best;
}

PreshapeResult Preshape(const camera::ViewSet& views, const std::vector<vision::Silhouette>& sil,
                        const PreshapeOptions& o) {
  o.Validate();
  // Cameras at one position see the scene along rays from one point: their cones meet only
  // there, and no view set of them bounds an object (a common cause: camera-from-world poses
  // given where world-from-camera ones are expected, with the cameras looking at the origin).
  if (views.size() >= 2) {
    const Vector3d c0 = views.views[0].camera.Centre();
    double baseline = 0;
    for (const auto& v : views.views)
      baseline = std::max(baseline, (v.camera.Centre() - c0).norm());
    if (!(baseline > kMinBaseline)) {
      core::ThrowInvalid(
          views.source, "views",
          ToText(views.size()) + " cameras at (" + ToText(c0.x()) + ", " + ToText(c0.y()) + ", " +
              ToText(c0.z()) + ")",
          "the cameras are at one position (" + ToText(baseline) +
              " m apart at most): a visual hull needs views from different positions");
    }
  }
  PreshapeResult r;
  r.centroid = vision::TriangulateCentroid(views, sil);
  r.half_spaces = BoundingHalfSpaces(views, sil, o.use_support_plane);
  r.vertices = PolyhedronVertices(r.half_spaces, views.source);
  {
    Vector3d lo = r.vertices[0], hi = r.vertices[0];
    for (const auto& x : r.vertices) lo = lo.cwiseMin(x), hi = hi.cwiseMax(x);
    if (!((hi - lo).minCoeff() > kMinBaseline)) {
      core::ThrowInvalid(views.source, "bounding polyhedron",
                         ToText((hi - lo).minCoeff()) + " m thick",
                         "the views' cones meet in a point, a line or a plane, not a volume: the "
                         "cameras do not surround one object (check their poses)");
    }
  }
  // The centroid should lie inside the polyhedron; if the triangulation is off (silhouettes cut
  // by the border shift their centroids) fall back to the polyhedron's vertex mean.
  Vector3d centre = r.centroid.point;
  if (((r.half_spaces.A * centre - r.half_spaces.d).array() > 1e-9).any()) {
    centre = Vector3d::Zero();
    for (const auto& v : r.vertices) centre += v;
    centre /= static_cast<double>(r.vertices.size());
  }
  r.ellipsoid = FitPseudoInertiaEllipsoid(r.vertices, centre, o.margin);
  r.grasp = InitialGraspConfiguration(r.ellipsoid, o.fingers,
                                      o.use_support_plane ? views.support_plane : std::nullopt,
                                      o.support_clearance);
  return r;
}

}  // namespace visgrasp::recon
