#include "visgrasp/hand/hand_model.hpp"

#include <dlfcn.h>

#include <console_bridge/console.h>
#include <tinyxml.h>  // TinyXML 1, the parser urdfdom itself uses
#include <urdf_parser/urdf_parser.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <mutex>
#include <sstream>

#include "internal/qhull.hpp"
#include "visgrasp/core/error.hpp"
#include "visgrasp/hand/kinematics.hpp"
#include "visgrasp/mesh/mesh.hpp"

namespace fs = std::filesystem;

namespace visgrasp::hand {
namespace {

using core::ToText;

// urdfdom reports its reasons through console_bridge: collect them instead of printing.
class CollectingHandler : public console_bridge::OutputHandler {
 public:
  void log(const std::string& text, console_bridge::LogLevel level, const char*, int) override {
    if (level >= console_bridge::CONSOLE_BRIDGE_LOG_ERROR && first_error.empty())
      first_error = text;
  }
  std::string first_error;
};

Eigen::Isometry3d ToIsometry(const urdf::Pose& p) {
  double x, y, z, w;
  p.rotation.getQuaternion(x, y, z, w);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::Quaterniond(w, x, y, z).normalized().toRotationMatrix();
  T.translation() = Eigen::Vector3d(p.position.x, p.position.y, p.position.z);
  return T;
}

bool Movable(const urdf::JointConstSharedPtr& j) {
  return j && (j->type == urdf::Joint::REVOLUTE || j->type == urdf::Joint::CONTINUOUS ||
               j->type == urdf::Joint::PRISMATIC);
}

// Paths from `root` to every leaf link.
void Leaves(const urdf::LinkConstSharedPtr& link, std::vector<urdf::LinkConstSharedPtr>& out) {
  if (link->child_links.empty()) {
    out.push_back(link);
    return;
  }
  for (const auto& c : link->child_links) Leaves(c, out);
}

std::vector<urdf::LinkConstSharedPtr> PathFrom(const urdf::LinkConstSharedPtr& root,
                                               const urdf::LinkConstSharedPtr& leaf) {
  std::vector<urdf::LinkConstSharedPtr> path;
  for (auto l = leaf; l; l = l->getParent()) {
    path.push_back(l);
    if (l->name == root->name) break;
  }
  std::reverse(path.begin(), path.end());
  if (path.empty() || path.front()->name != root->name) path.clear();
  return path;
}

std::string ResolveMesh(const std::string& urdf_dir, std::string file) {
  if (file.rfind("package://", 0) == 0) {
    file = file.substr(10);
    const size_t slash = file.find('/');
    file = slash == std::string::npos ? file : file.substr(slash + 1);
  } else if (file.rfind("file://", 0) == 0) {
    file = file.substr(7);
  }
  fs::path p(file);
  return (p.is_absolute() ? p : fs::path(urdf_dir) / p).lexically_normal().string();
}

struct LinkGeometry {
  std::vector<Capsule> capsules;  // in the link frame (link index set later)
  std::vector<Eigen::Vector3d> sphere_centres;
  std::vector<Eigen::Vector3d> solid_centres;  // boxes, cylinders, meshes
  // Half the thickness of each shape above (sphere: its radius; cylinder: its radius; box and
  // mesh: half their smallest side), the fingertip's radius when the tip point is its centre.
  std::vector<double> sphere_radii, solid_radii;
  std::vector<Eigen::Vector3d> box_corners;  // for the palm box
  std::vector<CollisionShape> shapes;        // in the link frame (link index set later)
};

// The vertices of the convex hull of a mesh (qhull); the mesh's own vertices when degenerate.
std::vector<Eigen::Vector3d> HullVertices(const std::vector<Eigen::Vector3d>& points) {
  std::vector<coordT> coords;
  for (const auto& v : points) coords.insert(coords.end(), {v.x(), v.y(), v.z()});
  internal::Qhull q(3, coords, "Qt");
  if (!q.ok()) return points;
  std::vector<Eigen::Vector3d> out;
  qhT* qh = q.qh();
  vertexT* vertex;
  FORALLvertices { out.emplace_back(vertex->point[0], vertex->point[1], vertex->point[2]); }
  return out;
}

// Corner k (0-7, one bit per axis) of the box of half extents `half` about the origin.
Eigen::Vector3d BoxCorner(const Eigen::Vector3d& half, int k) {
  return {k & 1 ? half.x() : -half.x(), k & 2 ? half.y() : -half.y(), k & 4 ? half.z() : -half.z()};
}

// The palm's convex hull (PalmBox): its shapes' points, qhull's triangulated facets, oriented
// outward. Points of a sphere or a cylinder lie on polygons circumscribing their circles, so
// the hull holds the shape.
void BuildPalmHull(const std::vector<CollisionShape>& shapes, PalmBox& palm) {
  constexpr int kSides = 16;
  const double out = 1 / std::cos(M_PI / kSides);
  std::vector<Eigen::Vector3d> points;
  // A polygon circumscribing the circle, turned half a side so that its extreme vertices touch
  // the circle's bounding box (the hull stays within the palm box).
  auto circle = [&](const Eigen::Isometry3d& T, double r, double z) {
    for (int k = 0; k < kSides; ++k) {
      const double a = 2 * M_PI * (k + 0.5) / kSides;
      points.push_back(T * Eigen::Vector3d(out * r * std::cos(a), out * r * std::sin(a), z));
    }
  };
  for (const CollisionShape& sh : shapes) {
    switch (sh.kind) {
      case CollisionShape::Kind::kMesh:
        for (const auto& v : sh.hull) points.push_back(sh.origin * v);
        break;
      case CollisionShape::Kind::kBox:
        for (int k = 0; k < 8; ++k) points.push_back(sh.origin * BoxCorner(sh.size / 2, k));
        break;
      case CollisionShape::Kind::kCylinder:
        circle(sh.origin, sh.size.x(), -sh.size.y() / 2);
        circle(sh.origin, sh.size.x(), sh.size.y() / 2);
        break;
      case CollisionShape::Kind::kSphere:
        // Circles of latitude and the poles.
        for (int k = 1; k < kSides / 2; ++k) {
          const double lat = -M_PI / 2 + 2 * M_PI * k / kSides;
          circle(sh.origin, sh.size.x() * std::cos(lat), sh.size.x() * std::sin(lat));
        }
        points.push_back(sh.origin * Eigen::Vector3d(0, 0, sh.size.x()));
        points.push_back(sh.origin * Eigen::Vector3d(0, 0, -sh.size.x()));
        break;
    }
  }
  if (points.size() < 4) return;
  std::vector<coordT> coords;
  for (const auto& v : points) coords.insert(coords.end(), {v.x(), v.y(), v.z()});
  internal::Qhull q(3, coords, "Qt");
  if (!q.ok()) return;  // flat or degenerate: the box stands in
  qhT* qh = q.qh();
  std::map<int, int> index;  // qhull's vertex id -> ours
  vertexT* vertex;
  FORALLvertices {
    index[static_cast<int>(vertex->id)] = static_cast<int>(palm.hull_vertices.size());
    palm.hull_vertices.emplace_back(vertex->point[0], vertex->point[1], vertex->point[2]);
  }
  facetT* facet;
  FORALLfacets {
    std::array<int, 3> t{};
    int k = 0;
    vertexT** vertexp;
    FOREACHvertex_(facet->vertices) {
      if (k < 3) t[static_cast<size_t>(k)] = index[static_cast<int>(vertex->id)];
      ++k;
    }
    if (k != 3) continue;
    const Eigen::Vector3d n(facet->normal[0], facet->normal[1], facet->normal[2]);
    const Eigen::Vector3d& a = palm.hull_vertices[static_cast<size_t>(t[0])];
    const Eigen::Vector3d& b = palm.hull_vertices[static_cast<size_t>(t[1])];
    const Eigen::Vector3d& c = palm.hull_vertices[static_cast<size_t>(t[2])];
    if ((b - a).cross(c - a).dot(n) < 0) std::swap(t[1], t[2]);
    palm.hull_triangles.push_back(t);
  }
  // The k-DOP: the six axes, then directions on a Fibonacci sphere.
  std::vector<Eigen::Vector3d> directions;
  for (int a = 0; a < 3; ++a)
    for (const double sign : {1.0, -1.0}) directions.push_back(sign * Eigen::Vector3d::Unit(a));
  const int more = PalmBox::kDopDirections - 6;
  const double golden = M_PI * (3 - std::sqrt(5.0));
  for (int k = 0; k < more; ++k) {
    const double z = 1 - (2 * k + 1.0) / more, r = std::sqrt(1 - z * z);
    directions.emplace_back(r * std::cos(golden * k), r * std::sin(golden * k), z);
  }
  palm.dop_normals.resize(static_cast<Eigen::Index>(directions.size()), 3);
  palm.dop_offsets.resize(static_cast<Eigen::Index>(directions.size()));
  for (size_t k = 0; k < directions.size(); ++k) {
    const Eigen::Vector3d& u = directions[k];
    double h = -std::numeric_limits<double>::infinity();
    for (const auto& v : palm.hull_vertices) h = std::max(h, u.dot(v));
    palm.dop_normals.row(static_cast<Eigen::Index>(k)) = u.transpose();
    palm.dop_offsets[static_cast<Eigen::Index>(k)] = -h;
  }
}

// The capsule of a mesh (its hull's vertices, link frame by T): along the points' principal
// axis, its radius half the larger of their extents across it (in the principal frame, so that
// a curved or slanted link is not fitted by its axis-aligned box).
Capsule FitCapsule(const std::vector<Eigen::Vector3d>& points, const Eigen::Isometry3d& T) {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& p : points) mean += p;
  mean /= static_cast<double>(std::max<size_t>(1, points.size()));
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto& p : points) cov += (p - mean) * (p - mean).transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov);
  const Eigen::Matrix3d E = es.eigenvectors();  // columns: ascending variance
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d hi = -lo;
  for (const auto& p : points) {
    const Eigen::Vector3d x = E.transpose() * (p - mean);
    lo = lo.cwiseMin(x);
    hi = hi.cwiseMax(x);
  }
  if (points.empty()) lo = hi = Eigen::Vector3d::Zero();
  const Eigen::Vector3d size = hi - lo, centre = mean + E * (0.5 * (lo + hi));
  const double r = 0.5 * std::max(size[0], size[1]);
  const Eigen::Vector3d e = E.col(2) * std::max(0.0, 0.5 * size[2] - r);
  return {0, T * (centre - e), T * (centre + e), r};
}

LinkGeometry Geometry(const urdf::LinkConstSharedPtr& link, const std::string& urdf_dir) {
  LinkGeometry g;
  for (const auto& col : link->collision_array) {
    if (!col || !col->geometry) continue;
    const Eigen::Isometry3d T = ToIsometry(col->origin);
    switch (col->geometry->type) {
      case urdf::Geometry::SPHERE: {
        const auto* s = dynamic_cast<const urdf::Sphere*>(col->geometry.get());
        g.capsules.push_back({0, T.translation(), T.translation(), s->radius});
        g.sphere_centres.push_back(T.translation());
        g.sphere_radii.push_back(s->radius);
        g.shapes.push_back(
            {CollisionShape::Kind::kSphere, -1, T, Eigen::Vector3d(s->radius, 0, 0), {}, ""});
        for (int k = 0; k < 8; ++k)
          g.box_corners.push_back(T * BoxCorner(Eigen::Vector3d::Constant(s->radius), k));
        break;
      }
      case urdf::Geometry::CYLINDER: {
        const auto* c = dynamic_cast<const urdf::Cylinder*>(col->geometry.get());
        g.capsules.push_back({0, T * Eigen::Vector3d(0, 0, -c->length / 2),
                              T * Eigen::Vector3d(0, 0, c->length / 2), c->radius});
        g.solid_centres.push_back(T.translation());
        g.solid_radii.push_back(c->radius);
        g.shapes.push_back({CollisionShape::Kind::kCylinder,
                            -1,
                            T,
                            Eigen::Vector3d(c->radius, c->length, 0),
                            {},
                            ""});
        for (int k = 0; k < 8; ++k)
          g.box_corners.push_back(
              T * BoxCorner(Eigen::Vector3d(c->radius, c->radius, c->length / 2), k));
        break;
      }
      case urdf::Geometry::BOX: {
        const auto* b = dynamic_cast<const urdf::Box*>(col->geometry.get());
        Eigen::Vector3d d(b->dim.x, b->dim.y, b->dim.z);
        int axis = 0;
        d.maxCoeff(&axis);
        const double r = 0.5 * std::max(d[(axis + 1) % 3], d[(axis + 2) % 3]);
        const double half = std::max(0.0, 0.5 * d[axis] - r);
        Eigen::Vector3d e = Eigen::Vector3d::Zero();
        e[axis] = half;
        g.capsules.push_back({0, T * (-e), T * e, r});
        g.solid_centres.push_back(T.translation());
        g.solid_radii.push_back(0.5 * d.minCoeff());
        g.shapes.push_back({CollisionShape::Kind::kBox, -1, T, d, {}, ""});
        for (int k = 0; k < 8; ++k) g.box_corners.push_back(T * BoxCorner(d / 2, k));
        break;
      }
      case urdf::Geometry::MESH: {
        const auto* m = dynamic_cast<const urdf::Mesh*>(col->geometry.get());
        const std::string path = ResolveMesh(urdf_dir, m->filename);
        std::error_code ec;
        if (!fs::exists(path, ec)) break;  // geometry we cannot see: a fitted capsule stands in
        try {
          mesh::TriangleMesh tm = mesh::LoadMesh(path);
          for (auto& v : tm.vertices)
            v = v.cwiseProduct(Eigen::Vector3d(m->scale.x, m->scale.y, m->scale.z));
          const mesh::Box box = mesh::BoundingBox(tm);
          const Eigen::Vector3d c = T * box.Centre();
          g.solid_centres.push_back(c);
          const Eigen::Vector3d s = box.Size();
          g.solid_radii.push_back(0.5 * s.minCoeff());
          const std::vector<Eigen::Vector3d> hull = HullVertices(tm.vertices);
          g.capsules.push_back(FitCapsule(hull, T));
          // A round mesh (all sides within 20 %) counts as a sphere for the fingertip point.
          if (s.minCoeff() > 0.8 * s.maxCoeff()) {
            g.sphere_centres.push_back(c);
            g.sphere_radii.push_back(s.sum() / 6);
          }
          g.shapes.push_back({CollisionShape::Kind::kMesh, -1, T, s, hull, path});
          for (int k = 0; k < 8; ++k)
            g.box_corners.push_back(T * Eigen::Vector3d(k & 1 ? box.max.x() : box.min.x(),
                                                        k & 2 ? box.max.y() : box.min.y(),
                                                        k & 4 ? box.max.z() : box.min.z()));
        } catch (const core::Error&) {
          // unreadable collision mesh: the fitted capsule stands in
        }
        break;
      }
      default:
        break;
    }
  }
  return g;
}

// The links from the root down to `link`, root first.
std::vector<urdf::LinkConstSharedPtr> Ancestry(const urdf::LinkConstSharedPtr& link) {
  std::vector<urdf::LinkConstSharedPtr> chain;
  for (auto l = link; l; l = l->getParent()) chain.push_back(l);
  std::reverse(chain.begin(), chain.end());
  return chain;
}

// The deepest link above (or at) every tip. With one tip: the parent of its first movable joint.
urdf::LinkConstSharedPtr DeepestCommonAncestor(const std::vector<urdf::LinkConstSharedPtr>& tips) {
  std::vector<urdf::LinkConstSharedPtr> common = Ancestry(tips.front());
  if (tips.size() == 1) {
    for (const auto& l : common)
      if (Movable(l->parent_joint)) return l->getParent();
    return common.front();
  }
  for (size_t t = 1; t < tips.size(); ++t) {
    const auto chain = Ancestry(tips[t]);
    size_t k = 0;
    while (k < common.size() && k < chain.size() && common[k]->name == chain[k]->name) ++k;
    common.resize(k);
  }
  return common.back();
}

// The top link of the rigid body `link` belongs to: up through fixed joints (the palm's
// geometry may sit on a link above the one the fingers branch from).
urdf::LinkConstSharedPtr RigidTop(urdf::LinkConstSharedPtr link) {
  while (link->getParent() && !Movable(link->parent_joint)) link = link->getParent();
  return link;
}

// Fingertips among the leaves below `palm` (see HandOptions::finger_tips), with a report line
// per leaf, in URDF order.
std::vector<urdf::LinkConstSharedPtr> FindFingertips(const urdf::LinkConstSharedPtr& palm,
                                                     const std::string& urdf_dir,
                                                     std::vector<LeafReport>& report) {
  std::vector<urdf::LinkConstSharedPtr> leaves;
  Leaves(palm, leaves);
  // The last movable joint above each leaf (below the palm), and the movable joints above it.
  struct Leaf {
    urdf::LinkConstSharedPtr link;
    std::string last_joint;                  // empty: none
    std::vector<std::string> movable_above;  // every movable joint on its path
  };
  std::vector<Leaf> info;
  for (const auto& leaf : leaves) {
    Leaf l{leaf, "", {}};
    for (const auto& link : PathFrom(palm, leaf)) {
      if (link->name == palm->name || !Movable(link->parent_joint)) continue;
      l.movable_above.push_back(link->parent_joint->name);
      l.last_joint = link->parent_joint->name;
    }
    info.push_back(l);
  }
  auto moves_others = [&](const Leaf& l) {
    for (const auto& other : info) {
      if (other.last_joint.empty() || other.last_joint == l.last_joint) continue;
      if (std::find(other.movable_above.begin(), other.movable_above.end(), l.last_joint) !=
          other.movable_above.end())
        return other.link->name;
    }
    return std::string();
  };
  // Distance of a leaf's tip point from its last joint's child link (the finger's last link).
  auto reach = [&](const Leaf& l) {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    for (auto link = l.link; link && link->parent_joint && link->parent_joint->name != l.last_joint;
         link = link->getParent())
      T = ToIsometry(link->parent_joint->parent_to_joint_origin_transform) * T;
    return T.translation().norm();
  };
  std::vector<urdf::LinkConstSharedPtr> tips;
  for (size_t i = 0; i < info.size(); ++i) {
    const Leaf& l = info[i];
    if (l.last_joint.empty()) {
      report.push_back({l.link->name, false,
                        "no movable joint between the palm " + palm->name + " and this leaf"});
      continue;
    }
    const std::string other = moves_others(l);
    if (!other.empty()) {
      report.push_back({l.link->name, false,
                        "its last movable joint " + l.last_joint + " also moves " + other +
                            " (a wrist or arm joint, above the palm)"});
      continue;
    }
    // Leaves that end the same chain: the one with a collision sphere, else the farthest.
    size_t best = i;
    for (size_t k = 0; k < info.size(); ++k) {
      if (k == i || info[k].last_joint != l.last_joint) continue;
      const bool sphere_k = !Geometry(info[k].link, urdf_dir).sphere_centres.empty();
      const bool sphere_b = !Geometry(info[best].link, urdf_dir).sphere_centres.empty();
      if ((sphere_k && !sphere_b) ||
          (sphere_k == sphere_b && reach(info[k]) > reach(info[best]) + 1e-9))
        best = k;
    }
    if (best != i) {
      report.push_back({l.link->name, false,
                        "ends the same chain (after " + l.last_joint + ") as the fingertip " +
                            info[best].link->name});
      continue;
    }
    report.push_back({l.link->name, true, "fingertip (last movable joint " + l.last_joint + ")"});
    tips.push_back(l.link);
  }
  return tips;
}

double PalmBoxDistance(const PalmBox& box, const Eigen::Vector3d& p) {
  return ((p - box.centre).cwiseAbs() - box.half_extents).cwiseMax(0.0).norm();
}

// MoveIt's "always in collision" rule for the finger-palm pairs: a capsule within 2 mm of the
// palm box at every sampled configuration of its finger (the corners of its joint box, its
// mid-range and interior points) is part of the palm's structure (a metacarpal, a knuckle in
// the palm), not a collision the barrier could avoid.
// The sampled configurations of a finger: the corners of its joint box (up to 8 joints), and
// two sets of interior points (the diagonal and a shifted one).
std::vector<Eigen::VectorXd> JointSamples(const Finger& f) {
  const int n = f.dofs();
  const Eigen::VectorXd lo = f.Lower(), hi = f.Upper();
  std::vector<Eigen::VectorXd> samples;
  if (n <= 8)
    for (int mask = 0; mask < (1 << n); ++mask) {
      Eigen::VectorXd q = lo;
      for (int k = 0; k < n; ++k)
        if (mask & (1 << k)) q[k] = hi[k];
      samples.push_back(q);
    }
  for (int s = 1; s <= 8; ++s) {
    const double t = s / 9.0;
    Eigen::VectorXd q = lo + t * (hi - lo), r = q;
    for (int k = 0; k < n; ++k) r[k] = lo[k] + std::fmod(t + 0.618 * k, 1.0) * (hi[k] - lo[k]);
    samples.push_back(q);
    samples.push_back(r);
  }
  return samples;
}

void MarkPalmAttachedCapsules(HandModel& model, HandData& data) {
  if (!model.palm.valid) return;
  for (int fi = 0; fi < static_cast<int>(model.fingers.size()); ++fi) {
    Finger& f = model.fingers[static_cast<size_t>(fi)];
    const std::vector<Eigen::VectorXd> samples = JointSamples(f);
    std::vector<bool> always(f.capsules.size(), true);
    for (const auto& q : samples) {
      FingertipPosition(model, data, fi, q);  // fills data.frames
      for (size_t c = 0; c < f.capsules.size(); ++c) {
        if (!always[c]) continue;
        const Capsule& cap = f.capsules[c];
        const Eigen::Isometry3d& T = data.frames[static_cast<size_t>(cap.link)];
        double d = std::numeric_limits<double>::infinity();
        for (int k = 0; k <= 8; ++k)
          d = std::min(d, PalmBoxDistance(model.palm, T * (cap.a + (cap.b - cap.a) * (k / 8.0))));
        if (d - cap.radius > 0.002) always[c] = false;
      }
    }
    for (size_t c = 0; c < f.capsules.size(); ++c) f.capsules[c].palm_attached = always[c];
  }
}

// MoveIt's "always in collision" rule for two fingers: a pair of their capsules that overlaps in
// every pair of the fingers' sampled configurations (two knuckle plates side by side, say) is
// part of the hand's build, not a collision the planner could avoid.
void MarkTouchingCapsulePairs(HandModel& model, HandData& data) {
  model.touching_pairs.clear();
  const int nf = static_cast<int>(model.fingers.size());
  std::vector<std::vector<std::vector<PlacedCapsule>>> placed(static_cast<size_t>(nf));
  for (int fi = 0; fi < nf; ++fi)
    for (const auto& q : JointSamples(model.fingers[static_cast<size_t>(fi)]))
      placed[static_cast<size_t>(fi)].push_back(PlaceCapsules(model, data, fi, q));
  for (int a = 0; a < nf; ++a) {
    for (int b = a + 1; b < nf; ++b) {
      const size_t na = model.fingers[static_cast<size_t>(a)].capsules.size();
      const size_t nb = model.fingers[static_cast<size_t>(b)].capsules.size();
      std::vector<bool> always(na * nb, true);
      size_t left = na * nb;
      for (const auto& ca : placed[static_cast<size_t>(a)]) {
        for (const auto& cb : placed[static_cast<size_t>(b)]) {
          for (size_t i = 0; i < na && left > 0; ++i)
            for (size_t j = 0; j < nb; ++j)
              if (always[i * nb + j] && SegmentDistance(ca[i].a, ca[i].b, cb[j].a, cb[j].b) -
                                                ca[i].radius - cb[j].radius >=
                                            0) {
                always[i * nb + j] = false;
                --left;
              }
        }
      }
      for (size_t i = 0; i < na; ++i)
        for (size_t j = 0; j < nb; ++j)
          if (always[i * nb + j])
            model.touching_pairs.push_back({a, static_cast<int>(i), b, static_cast<int>(j)});
    }
  }
}

// The points of a finger's collision geometry (palm frame) at the configuration of the last
// FingertipPosition call on `data`: the shapes' hull vertices, box corners and the ends of the
// spheres' and capsules' diameters along `e`.
std::vector<Eigen::Vector3d> GeometryPoints(const Finger& f, const HandData& data,
                                            const Eigen::Vector3d& e) {
  std::vector<Eigen::Vector3d> out;
  bool exact = !f.shapes.empty();
  for (const CollisionShape& sh : f.shapes) {
    const Eigen::Isometry3d T = data.frames[static_cast<size_t>(sh.link)] * sh.origin;
    if (sh.kind == CollisionShape::Kind::kMesh) {
      for (const auto& v : sh.hull) out.push_back(T * v);
    } else if (sh.kind == CollisionShape::Kind::kBox) {
      for (int k = 0; k < 8; ++k) out.push_back(T * BoxCorner(sh.size / 2, k));
    } else if (sh.kind == CollisionShape::Kind::kSphere) {
      for (const double s : {-sh.size.x(), sh.size.x()}) out.push_back(T.translation() + s * e);
    } else {
      exact = false;  // a cylinder: its capsule below
    }
  }
  if (exact) return out;
  out.clear();
  for (const Capsule& c : f.capsules) {
    const Eigen::Isometry3d& T = data.frames[static_cast<size_t>(c.link)];
    for (const Eigen::Vector3d& p : {T * c.a, T * c.b})
      for (const double s : {-c.radius, c.radius}) out.push_back(p + s * e);
  }
  return out;
}

// The fingers that never touch (separate_fingers): each turns about one axis only (all its
// joints parallel to within 1 degree), the two axes within 10 degrees of each other, and over
// every sampled configuration (JointSamples) their geometry projected on the mean axis stays in
// two slabs that overlap by at most kSideBySideOverlap. Such fingers move in parallel planes:
// however they flex, their links can come no closer than their slabs allow, so no clearance
// between them can be lost in motion; the Ability hand's adjacent fingers, whose meshes' hulls
// overlap by 0.1-0.4 mm across their common axis (they slide past each other), are such pairs.
constexpr double kSideBySideOverlap = 0.001;
void MarkSeparateFingers(HandModel& model, HandData& data) {
  model.separate_fingers.clear();
  const int nf = static_cast<int>(model.fingers.size());
  std::vector<Eigen::Vector3d> axis(static_cast<size_t>(nf), Eigen::Vector3d::Zero());
  for (int fi = 0; fi < nf; ++fi) {
    const Finger& f = model.fingers[static_cast<size_t>(fi)];
    FingertipPosition(model, data, fi, f.MidRange());
    Eigen::Vector3d e = Eigen::Vector3d::Zero();
    bool parallel = true;
    for (size_t j = 0; j < f.joints.size() && parallel; ++j) {
      const Eigen::Vector3d a = (data.frames[j].linear() * f.joints[j].axis).normalized();
      if (f.joints[j].type == JointType::kPrismatic) parallel = false;
      if (e.isZero()) e = a;
      parallel = parallel && std::abs(a.dot(e)) > std::cos(M_PI / 180);
    }
    if (parallel) axis[static_cast<size_t>(fi)] = e;
  }
  for (int a = 0; a < nf; ++a) {
    for (int b = a + 1; b < nf; ++b) {
      const Eigen::Vector3d& ea = axis[static_cast<size_t>(a)];
      Eigen::Vector3d eb = axis[static_cast<size_t>(b)];
      if (ea.isZero() || eb.isZero() || std::abs(ea.dot(eb)) < std::cos(M_PI / 18)) continue;
      if (ea.dot(eb) < 0) eb = -eb;
      const Eigen::Vector3d e = (ea + eb).normalized();
      auto interval = [&](int fi) {
        double lo = std::numeric_limits<double>::infinity(), hi = -lo;
        const Finger& f = model.fingers[static_cast<size_t>(fi)];
        for (const auto& q : JointSamples(f)) {
          FingertipPosition(model, data, fi, q);
          for (const auto& p : GeometryPoints(f, data, e)) {
            lo = std::min(lo, e.dot(p));
            hi = std::max(hi, e.dot(p));
          }
        }
        return std::pair{lo, hi};
      };
      const auto [lo_a, hi_a] = interval(a);
      const auto [lo_b, hi_b] = interval(b);
      if (hi_a - kSideBySideOverlap <= lo_b || hi_b - kSideBySideOverlap <= lo_a)
        model.separate_fingers.emplace_back(a, b);
    }
  }
}

// ---- Limits of what a hand may be (docs/hands.md, "Limits"): bad numbers and sizes that would
// make a stage crash, hang or return NaN are refused here, with the element and the value.
constexpr int kMaxXmlDepth = 64;         // a URDF nests 4 or 5 deep
constexpr size_t kMaxLinks = 2048;       // the Shadow hand has 30
constexpr size_t kMaxFingerJoints = 32;  // movable joints from the palm to one tip
constexpr double kMaxLength = 10.0;      // m: any offset, size or radius
constexpr double kMaxLimit = 1e3;        // rad or m: joint limits
constexpr double kMaxRate = 1e4;         // rad/s or m/s: velocity limits

// The deepest element nesting of an XML text (comments, CDATA, processing instructions and
// declarations skipped), found before the parser recurses into it.
int XmlDepth(const std::string& xml) {
  int depth = 0, deepest = 0;
  for (size_t i = xml.find('<'); i != std::string::npos; i = xml.find('<', i + 1)) {
    if (xml.compare(i, 4, "<!--") == 0) {
      i = xml.find("-->", i);
      if (i == std::string::npos) break;
      continue;
    }
    if (xml.compare(i, 9, "<![CDATA[") == 0) {
      i = xml.find("]]>", i);
      if (i == std::string::npos) break;
      continue;
    }
    if (i + 1 < xml.size() && (xml[i + 1] == '?' || xml[i + 1] == '!')) continue;
    if (i + 1 < xml.size() && xml[i + 1] == '/') {
      --depth;
      continue;
    }
    const size_t end = xml.find('>', i);
    if (end == std::string::npos) break;
    if (xml[end - 1] != '/') deepest = std::max(deepest, ++depth);
  }
  return deepest;
}

// urdfdom builds the link tree before it checks it: a joint whose parent is its own child, or a
// cycle of joints, links the links to each other by shared pointers (child_links), and when
// urdfdom then gives up (no root link) the model it drops never frees (found by fuzz_urdf:
// LeakSanitizer). So the joint graph is checked first, on the XML as urdfdom's own parser
// (TinyXML 1, lenient where tinyxml2 is not) reads it: no link is its own parent, none has two
// parents, and no chain of parents loops. What is not a joint with a parent and a child link is
// left to urdfdom, which names it.
void CheckJointGraph(const std::string& xml, const std::string& source) {
  TiXmlDocument doc;
  doc.Parse(xml.c_str());
  if (doc.Error()) return;
  const TiXmlElement* robot = doc.FirstChildElement("robot");
  if (robot == nullptr) return;
  struct Parent {
    std::string link, joint;
  };
  std::map<std::string, Parent> parent_of;  // child link -> its parent link and joint
  for (const TiXmlElement* j = robot->FirstChildElement("joint"); j != nullptr;
       j = j->NextSiblingElement("joint")) {
    const TiXmlElement* p = j->FirstChildElement("parent");
    const TiXmlElement* c = j->FirstChildElement("child");
    const char* parent = p != nullptr ? p->Attribute("link") : nullptr;
    const char* child = c != nullptr ? c->Attribute("link") : nullptr;
    if (parent == nullptr || child == nullptr) continue;
    const char* name = j->Attribute("name");
    const std::string at = std::string("joint ") + (name != nullptr ? name : "?");
    if (std::string(parent) == child)
      core::ThrowInvalid(source, at + " child", child,
                         "the joint's parent and child are the same link: a URDF is a tree");
    if (const auto [it, fresh] = parent_of.emplace(child, Parent{parent, at}); !fresh)
      core::ThrowInvalid(
          source, at + " child", child,
          "the link already has a parent (" + it->second.joint + "): a URDF is a tree");
  }
  // One parent each: a cycle is a chain of parents that comes back to a link of its own walk.
  // Each link is walked once (0 not yet, 1 on the current walk, 2 done).
  std::map<std::string, int> state;
  for (const auto& [start, unused] : parent_of) {
    std::vector<std::string> walk;
    std::string at = start;
    while (state[at] == 0) {
      state[at] = 1;
      walk.push_back(at);
      const auto it = parent_of.find(at);
      if (it == parent_of.end()) break;
      at = it->second.link;
      if (state[at] == 1)
        core::ThrowInvalid(source, parent_of.at(at).joint + " child", at,
                           "the joints form a cycle: a URDF is a tree");
    }
    for (const auto& link : walk) state[link] = 2;
  }
}

void CheckLength(const std::string& source, const std::string& field, double v, bool positive) {
  if (!std::isfinite(v) || std::abs(v) > kMaxLength || (positive && !(v > 0)))
    core::ThrowInvalid(source, field, ToText(v),
                       positive ? "must be a finite length in (0, 10] m"
                                : "must be finite and at most 10 m in size");
}

void CheckPose(const std::string& source, const std::string& field, const urdf::Pose& p) {
  CheckLength(source, field + ".xyz", p.position.x, false);
  CheckLength(source, field + ".xyz", p.position.y, false);
  CheckLength(source, field + ".xyz", p.position.z, false);
  double x, y, z, w;
  p.rotation.getQuaternion(x, y, z, w);
  if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z) || !std::isfinite(w) ||
      std::abs(std::sqrt(x * x + y * y + z * z + w * w) - 1) > 1e-6)
    core::ThrowInvalid(source, field + ".rpy", "non-finite", "must be a finite rotation");
}

void CheckGeometry(const std::string& source, const std::string& field,
                   const urdf::GeometrySharedPtr& g) {
  if (!g) return;
  switch (g->type) {
    case urdf::Geometry::SPHERE:
      CheckLength(source, field + " sphere radius",
                  dynamic_cast<const urdf::Sphere*>(g.get())->radius, true);
      break;
    case urdf::Geometry::CYLINDER: {
      const auto* c = dynamic_cast<const urdf::Cylinder*>(g.get());
      CheckLength(source, field + " cylinder radius", c->radius, true);
      CheckLength(source, field + " cylinder length", c->length, true);
      break;
    }
    case urdf::Geometry::BOX: {
      const auto* b = dynamic_cast<const urdf::Box*>(g.get());
      CheckLength(source, field + " box size", b->dim.x, true);
      CheckLength(source, field + " box size", b->dim.y, true);
      CheckLength(source, field + " box size", b->dim.z, true);
      break;
    }
    case urdf::Geometry::MESH: {
      const auto* m = dynamic_cast<const urdf::Mesh*>(g.get());
      for (double v : {m->scale.x, m->scale.y, m->scale.z})
        if (!std::isfinite(v) || !(v > 0) || v > 1e3)
          core::ThrowInvalid(source, field + " mesh scale", ToText(v), "must be in (0, 1000]");
      break;
    }
  }
}

// Every number of a parsed URDF, before it is converted.
void ValidateUrdf(const urdf::ModelInterface& u, const std::string& source) {
  if (u.links_.size() > kMaxLinks)
    core::ThrowInvalid(source, "links", ToText(u.links_.size()),
                       "too many links (at most " + ToText(kMaxLinks) + ")");
  for (const auto& [name, link] : u.links_) {
    if (!link) continue;
    const std::string at = "link " + name;
    for (const auto& c : link->collision_array) {
      if (!c) continue;
      CheckPose(source, at + " collision origin", c->origin);
      CheckGeometry(source, at + " collision", c->geometry);
    }
    for (const auto& v : link->visual_array) {
      if (!v) continue;
      CheckPose(source, at + " visual origin", v->origin);
      CheckGeometry(source, at + " visual", v->geometry);
    }
  }
  // The tree (one parent a link, no cycle) was checked on the XML before urdfdom read it
  // (CheckJointGraph).
  for (const auto& [name, j] : u.joints_) {
    if (!j) continue;
    const std::string at = "joint " + name;
    CheckPose(source, at + " origin", j->parent_to_joint_origin_transform);
    if (!std::isfinite(j->axis.x) || !std::isfinite(j->axis.y) || !std::isfinite(j->axis.z))
      core::ThrowInvalid(source, at + " axis", "non-finite", "must be finite");
    if (j->limits) {
      const auto& l = *j->limits;
      if (j->type == urdf::Joint::REVOLUTE || j->type == urdf::Joint::PRISMATIC) {
        for (double v : {l.lower, l.upper})
          if (!std::isfinite(v) || std::abs(v) > kMaxLimit)
            core::ThrowInvalid(source, at + " limit", ToText(v), "must be finite, at most 1000");
        if (l.lower > l.upper)
          core::ThrowInvalid(source, at + " limit", ToText(l.lower) + " > " + ToText(l.upper),
                             "lower must not exceed upper");
      }
      if (!std::isfinite(l.velocity) || l.velocity < 0 || l.velocity > kMaxRate)
        core::ThrowInvalid(source, at + " limit velocity", ToText(l.velocity),
                           "must be in [0, 10000]");
      if (!std::isfinite(l.effort) || l.effort < 0)
        core::ThrowInvalid(source, at + " limit effort", ToText(l.effort),
                           "must be finite and >= 0");
    }
    if (j->mimic &&
        (!std::isfinite(j->mimic->multiplier) || !std::isfinite(j->mimic->offset) ||
         std::abs(j->mimic->multiplier) > kMaxLimit || std::abs(j->mimic->offset) > kMaxLimit))
      core::ThrowInvalid(source, at + " mimic",
                         ToText(j->mimic->multiplier) + " " + ToText(j->mimic->offset),
                         "multiplier and offset must be finite, at most 1000");
  }
}

}  // namespace

bool HandModel::Separate(int fa, int fb) const {
  if (fa > fb) std::swap(fa, fb);
  for (const auto& [a, b] : separate_fingers)
    if (a == fa && b == fb) return true;
  return false;
}

bool HandModel::Touching(int fa, int ca, int fb, int cb) const {
  if (fa > fb) {
    std::swap(fa, fb);
    std::swap(ca, cb);
  }
  for (const CapsulePair& p : touching_pairs)
    if (p.finger_a == fa && p.capsule_a == ca && p.finger_b == fb && p.capsule_b == cb) return true;
  return false;
}

Eigen::VectorXd Finger::Lower() const {
  Eigen::VectorXd v(dofs());
  for (int i = 0; i < dofs(); ++i) v[i] = joints[independent[i]].lower;
  return v;
}
Eigen::VectorXd Finger::Upper() const {
  Eigen::VectorXd v(dofs());
  for (int i = 0; i < dofs(); ++i) v[i] = joints[independent[i]].upper;
  return v;
}
Eigen::VectorXd Finger::MidRange() const { return 0.5 * (Lower() + Upper()); }

std::vector<std::pair<std::string, Eigen::VectorXd>> Finger::ParkingPostures() const {
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(dofs()).cwiseMax(Lower()).cwiseMin(Upper());
  return {{"zero", zero}, {"lower", Lower()}, {"upper", Upper()}, {"mid", MidRange()}};
}

int Finger::Slot(int j) const {
  for (int i = 0; i < dofs(); ++i)
    if (independent[static_cast<size_t>(i)] == j) return i;
  return -1;
}

double Finger::JointValue(const Eigen::VectorXd& q, int k) const {
  const int s = Slot(k);
  if (s >= 0) return q[s];
  const Joint& jt = joints[static_cast<size_t>(k)];
  return jt.multiplier * q[Slot(jt.mimic_of)] + jt.offset;
}

Eigen::VectorXd Finger::Expand(const Eigen::VectorXd& q) const {
  Eigen::VectorXd full(static_cast<int>(joints.size()));
  for (size_t j = 0; j < joints.size(); ++j)
    full[static_cast<int>(j)] = JointValue(q, static_cast<int>(j));
  return full;
}

double PalmBox::SignedDistance(const Eigen::Vector3d& p) const {
  const Eigen::Vector3d q = (p - centre).cwiseAbs() - half_extents;
  const double box = q.cwiseMax(0.0).norm();
  if (!has_hull()) return box > 0 ? box : q.maxCoeff();
  return std::max((dop_normals * p + dop_offsets).maxCoeff(), box);
}

double PalmBox::HullVolume() const {
  if (!has_hull()) return 0;
  mesh::TriangleMesh m;
  m.vertices = hull_vertices;
  for (const auto& t : hull_triangles) m.triangles.emplace_back(t[0], t[1], t[2]);
  return mesh::Volume(m);
}

std::vector<Eigen::Vector3d> PalmBox::SurfacePoints(double spacing) const {
  if (!has_hull()) {
    std::vector<Eigen::Vector3d> out;
    for (const auto& x : mesh::BoxSurfacePoints(half_extents, spacing)) out.push_back(centre + x);
    return out;
  }
  std::vector<Eigen::Vector3d> out = hull_vertices;
  for (const auto& t : hull_triangles) {
    const Eigen::Vector3d& a = hull_vertices[static_cast<size_t>(t[0])];
    const Eigen::Vector3d& b = hull_vertices[static_cast<size_t>(t[1])];
    const Eigen::Vector3d& c = hull_vertices[static_cast<size_t>(t[2])];
    const double longest = std::max({(b - a).norm(), (c - b).norm(), (a - c).norm()});
    const int n = std::max(1, static_cast<int>(std::ceil(longest / spacing)));
    for (int i = 0; i <= n; ++i)
      for (int j = 0; i + j <= n; ++j)
        if ((i != 0 || j != 0) && i != n && j != n)
          out.push_back(a + (b - a) * (static_cast<double>(i) / n) +
                        (c - a) * (static_cast<double>(j) / n));
  }
  return out;
}

std::vector<Eigen::Vector3d> PalmBox::Corners() const {
  if (has_hull()) return hull_vertices;
  std::vector<Eigen::Vector3d> out;
  for (int k = 0; k < 8; ++k) out.push_back(centre + BoxCorner(half_extents, k));
  return out;
}

HandData::HandData(const HandModel& model) {
  size_t most = 0;
  for (const auto& f : model.fingers) most = std::max(most, f.joints.size());
  frames.resize(most + 1);
  J_full.resize(3, static_cast<int>(most));
  J.resize(3, static_cast<int>(most));
}

HandModel LoadHandFromString(const std::string& xml, const std::string& source,
                             const HandOptions& o) {
  static std::mutex console_mutex;  // console_bridge's handler is global
  urdf::ModelInterfaceSharedPtr urdf;
  std::string reason;
  if (const int depth = XmlDepth(xml); depth > kMaxXmlDepth)
    core::ThrowInvalid(source, "xml", "nesting depth " + ToText(depth),
                       "elements nested too deep (at most " + ToText(kMaxXmlDepth) + ")");
  CheckJointGraph(xml, source);
  {
    std::lock_guard<std::mutex> lock(console_mutex);
    CollectingHandler handler;
    console_bridge::useOutputHandler(&handler);
    try {
      urdf = urdf::parseURDF(xml);
    } catch (const std::exception& e) {
      handler.first_error = e.what();
      urdf.reset();
    }
    console_bridge::restorePreviousOutputHandler();
    reason = handler.first_error;
  }
  // urdfdom links a joint cycle's links to each other by shared pointers (child_links): break
  // every link's children when we are done, whatever happens, or such a model never frees.
  struct ChildLinkBreaker {
    urdf::ModelInterfaceSharedPtr& model;
    ~ChildLinkBreaker() {
      if (!model) return;
      for (auto& [name, link] : model->links_)
        if (link) {
          link->child_links.clear();
          link->child_joints.clear();
        }
    }
  } breaker{urdf};
  // urdfdom drops an element it cannot read (a radius "nan", a malformed origin) with an error
  // and goes on: a hand without that geometry is not the hand the file describes.
  if (!urdf || !reason.empty())
    core::ThrowParse(source, "urdf", "malformed URDF" + (reason.empty() ? "" : ": " + reason));
  ValidateUrdf(*urdf, source);
  HandModel model;
  model.name = urdf->getName();
  model.source = source;
  const std::string urdf_dir = fs::path(source).parent_path().string();
  urdf::LinkConstSharedPtr palm =
      o.palm_link.empty() ? urdf->getRoot() : urdf->getLink(o.palm_link);
  if (!palm) core::ThrowInvalid(source, "palm_link", o.palm_link, "no such link in the URDF");

  std::vector<urdf::LinkConstSharedPtr> tips;
  if (o.finger_tips.empty()) {
    tips = FindFingertips(palm, urdf_dir, model.leaves);
    if (o.palm_link.empty() && !tips.empty()) palm = RigidTop(DeepestCommonAncestor(tips));
  } else {
    for (const auto& name : o.finger_tips) {
      auto link = urdf->getLink(name);
      if (!link) core::ThrowInvalid(source, "fingertip link", name, "no such link in the URDF");
      tips.push_back(link);
      model.leaves.push_back({name, true, "named"});
    }
  }
  model.palm_link = palm->name;
  if (tips.empty()) {
    core::ThrowInvalid(
        source, "fingers", "0",
        "no finger found: no leaf link is reached from " + palm->name + " through a movable joint");
  }
  std::vector<Eigen::Vector3d> palm_corners;
  std::vector<std::string> palm_links_done;
  for (const auto& tip : tips) {
    const auto path = PathFrom(palm, tip);
    if (path.empty())
      core::ThrowInvalid(source, "fingertip link", tip->name,
                         "is not below the palm link " + palm->name);
    const size_t movable = static_cast<size_t>(std::count_if(
        path.begin() + 1, path.end(), [](const auto& l) { return Movable(l->parent_joint); }));
    if (movable > kMaxFingerJoints)
      core::ThrowInvalid(
          source, "finger " + tip->name, ToText(movable) + " movable joints",
          "too many (at most " + ToText(kMaxFingerJoints) + " from the palm to a tip)");
    Finger f;
    f.name = f.tip_link = tip->name;
    Eigen::Isometry3d pending = Eigen::Isometry3d::Identity();  // since the last movable joint
    std::vector<std::pair<int, Eigen::Isometry3d>> link_frame(
        path.size());  // movable index, offset
    link_frame[0] = {-1, Eigen::Isometry3d::Identity()};
    for (size_t k = 1; k < path.size(); ++k) {
      const auto& j = path[k]->parent_joint;
      const Eigen::Isometry3d T = ToIsometry(j->parent_to_joint_origin_transform);
      if (Movable(j)) {
        Joint jt;
        jt.name = j->name;
        jt.type = j->type == urdf::Joint::PRISMATIC    ? JointType::kPrismatic
                  : j->type == urdf::Joint::CONTINUOUS ? JointType::kContinuous
                                                       : JointType::kRevolute;
        jt.origin = pending * T;
        Eigen::Vector3d axis(j->axis.x, j->axis.y, j->axis.z);
        if (axis.norm() < 1e-12)
          core::ThrowInvalid(source, "joint " + j->name + " axis", "0 0 0",
                             "axis must be non-zero");
        jt.axis = axis.normalized();
        if (jt.type == JointType::kContinuous) {
          jt.lower = -M_PI;
          jt.upper = M_PI;
          jt.has_limits = true;
          if (j->limits) jt.velocity = j->limits->velocity;
        } else if (j->limits && j->limits->upper > j->limits->lower) {
          jt.lower = j->limits->lower;
          jt.upper = j->limits->upper;
          jt.velocity = j->limits->velocity;
          jt.has_limits = true;
        } else if (o.require_limits) {
          core::ThrowInvalid(
              source, "joint " + j->name + " limits",
              j->limits ? ToText(j->limits->lower) + " .. " + ToText(j->limits->upper) : "none",
              "a movable joint needs lower < upper limits");
        }
        if (j->mimic) {
          jt.mimic_of = -2;  // resolved below
          jt.multiplier = j->mimic->multiplier;
          jt.offset = j->mimic->offset;
          jt.name += "|" + j->mimic->joint_name;
        }
        f.joints.push_back(jt);
        pending = Eigen::Isometry3d::Identity();
        link_frame[k] = {static_cast<int>(f.joints.size()) - 1, Eigen::Isometry3d::Identity()};
      } else {
        // A fixed joint: the link belongs to the last movable joint's frame (or the palm's).
        pending = pending * T;
        link_frame[k] = {link_frame[k - 1].first, link_frame[k - 1].second * T};
      }
    }
    f.tip_origin = pending;
    // Mimics: their master must be in the same finger.
    for (auto& jt : f.joints) {
      if (jt.mimic_of != -2) continue;
      const std::string master = jt.name.substr(jt.name.find('|') + 1);
      jt.name = jt.name.substr(0, jt.name.find('|'));
      int found = -1;
      for (size_t m = 0; m < f.joints.size(); ++m) {
        if (f.joints[m].name == master) found = static_cast<int>(m);
      }
      if (found < 0 || f.joints[found].mimic_of != -1) {
        core::ThrowInvalid(source, "joint " + jt.name + " mimic", master,
                           "the mimicked joint must be an independent joint of the same finger");
      }
      jt.mimic_of = found;
    }
    for (size_t m = 0; m < f.joints.size(); ++m) {
      if (f.joints[m].mimic_of < 0) f.independent.push_back(static_cast<int>(m));
    }
    // Geometry of every link on the path: capsules on finger links, boxes on the palm.
    for (size_t k = 0; k < path.size(); ++k) {
      const LinkGeometry g = Geometry(path[k], urdf_dir);
      const int idx = link_frame[k].first;
      const Eigen::Isometry3d& off = link_frame[k].second;
      if (idx < 0) {
        if (std::find(palm_links_done.begin(), palm_links_done.end(), path[k]->name) ==
            palm_links_done.end()) {
          palm_links_done.push_back(path[k]->name);
          for (const auto& c : g.box_corners) palm_corners.push_back(off * c);
          for (CollisionShape sh : g.shapes) {
            sh.origin = off * sh.origin;
            model.palm_shapes.push_back(std::move(sh));
          }
        }
        continue;
      }
      for (Capsule c : g.capsules) {
        c.link = idx;
        c.a = off * c.a;
        c.b = off * c.b;
        f.capsules.push_back(c);
      }
      for (CollisionShape sh : g.shapes) {
        sh.link = idx;
        sh.origin = off * sh.origin;
        f.shapes.push_back(std::move(sh));
      }
      if (path[k]->name == tip->name) {
        // Tip point, in the tip link frame.
        if (o.tip_point == TipPoint::kCollisionSphere && g.sphere_centres.empty()) {
          core::ThrowInvalid(source, "fingertip " + tip->name, "no collision sphere",
                             "tip_point = collision sphere needs a sphere on the tip link");
        }
        if (o.tip_point != TipPoint::kLinkOrigin) {
          if (!g.sphere_centres.empty()) {
            f.tip_point = g.sphere_centres.front();
            f.tip_radius = g.sphere_radii.front();
          } else if (o.tip_point == TipPoint::kAuto && !g.solid_centres.empty()) {
            size_t best = 0;
            for (size_t c = 1; c < g.solid_centres.size(); ++c) {
              if (g.solid_centres[c].norm() > g.solid_centres[best].norm()) best = c;
            }
            f.tip_point = g.solid_centres[best];
            f.tip_radius = g.solid_radii[best];
          }
        }
      }
    }
    // Links without geometry get a capsule from their joint to the next joint (or the tip).
    for (size_t m = 0; m < f.joints.size(); ++m) {
      bool has = false;
      for (const auto& c : f.capsules) has = has || c.link == static_cast<int>(m);
      if (has) continue;
      const Eigen::Vector3d end = m + 1 < f.joints.size()
                                      ? f.joints[m + 1].origin.translation()
                                      : Eigen::Vector3d(f.tip_origin * f.tip_point);
      f.capsules.push_back(
          {static_cast<int>(m), Eigen::Vector3d::Zero(), end, o.default_capsule_radius});
    }
    if (f.joints.empty()) continue;
    // A tip link without geometry (a frame at the end of the distal phalanx): the tip's radius
    // is the thickness of the last link's shape nearest to the tip point.
    if (f.tip_radius == 0 && o.tip_point != TipPoint::kLinkOrigin) {
      const int last = static_cast<int>(f.joints.size()) - 1;
      const Eigen::Vector3d tip = f.tip_origin * f.tip_point;
      double best = std::numeric_limits<double>::infinity();
      for (const CollisionShape& sh : f.shapes) {
        if (sh.link != last) continue;
        Eigen::Vector3d centre = sh.origin.translation();
        if (sh.kind == CollisionShape::Kind::kMesh && !sh.hull.empty()) {
          Eigen::Vector3d lo = sh.hull[0], hi = sh.hull[0];
          for (const auto& v : sh.hull) lo = lo.cwiseMin(v), hi = hi.cwiseMax(v);
          centre = sh.origin * (0.5 * (lo + hi));
        }
        const double d = (centre - tip).norm();
        if (d >= best) continue;
        best = d;
        f.tip_radius =
            sh.kind == CollisionShape::Kind::kSphere || sh.kind == CollisionShape::Kind::kCylinder
                ? sh.size.x()
                : 0.5 * sh.size.minCoeff();
      }
    }
    f.base_palm = f.joints.front().origin.translation();
    model.fingers.push_back(std::move(f));
  }
  if (model.fingers.empty()) core::ThrowInvalid(source, "fingers", "0", "no finger found");
  if (!palm_corners.empty()) {
    Eigen::Vector3d lo = palm_corners[0], hi = palm_corners[0];
    for (const auto& c : palm_corners) lo = lo.cwiseMin(c), hi = hi.cwiseMax(c);
    model.palm.centre = 0.5 * (lo + hi);
    model.palm.half_extents = 0.5 * (hi - lo);
    model.palm.valid = true;
  } else {
    // No palm geometry: a thin box spanning the finger bases.
    Eigen::Vector3d lo = model.fingers[0].base_palm, hi = lo;
    for (const auto& f : model.fingers)
      lo = lo.cwiseMin(f.base_palm), hi = hi.cwiseMax(f.base_palm);
    model.palm.centre = 0.5 * (lo + hi);
    model.palm.half_extents = (0.5 * (hi - lo)).cwiseMax(0.005);
    model.palm.valid = true;
  }
  BuildPalmHull(model.palm_shapes, model.palm);
  HandData data(model);
  MarkPalmAttachedCapsules(model, data);
  MarkTouchingCapsulePairs(model, data);
  MarkSeparateFingers(model, data);
  // The palm normal: from the palm centre towards the fingertips at mid-range.
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (int i = 0; i < static_cast<int>(model.fingers.size()); ++i) {
    sum += FingertipPosition(model, data, i, model.fingers[static_cast<size_t>(i)].MidRange()) -
           model.palm.centre;
  }
  if (sum.norm() > 1e-9) model.palm_normal = sum.normalized();
  return model;
}

HandModel LoadHand(const std::string& path, const HandOptions& options) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) core::ThrowIo(path, "no such URDF file");
  std::ifstream in(path);
  if (!in) core::ThrowIo(path, "cannot open for reading");
  std::stringstream s;
  s << in.rdbuf();
  return LoadHandFromString(s.str(), path, options);
}

std::vector<Eigen::Vector3d> ShapeSurfacePoints(const CollisionShape& s, double spacing) {
  using Eigen::Vector3d;
  std::vector<Vector3d> local;
  auto steps = [spacing](double length) {
    return std::max(1, static_cast<int>(std::ceil(length / spacing)));
  };
  switch (s.kind) {
    case CollisionShape::Kind::kMesh:
      local = s.hull;
      break;
    case CollisionShape::Kind::kBox:
      local = mesh::BoxSurfacePoints(0.5 * s.size, spacing);
      break;
    case CollisionShape::Kind::kSphere: {
      const double r = s.size.x();
      const int rings = steps(M_PI * r);
      for (int i = 0; i <= rings; ++i) {
        const double theta = M_PI * i / rings;
        const int around = std::max(1, steps(2 * M_PI * r * std::sin(theta)));
        for (int k = 0; k < around; ++k) {
          const double phi = 2 * M_PI * k / around;
          local.emplace_back(r * std::sin(theta) * std::cos(phi),
                             r * std::sin(theta) * std::sin(phi), r * std::cos(theta));
        }
      }
      break;
    }
    case CollisionShape::Kind::kCylinder: {
      const double r = s.size.x(), l = s.size.y();
      const int around = std::max(8, steps(2 * M_PI * r)), along = steps(l);
      for (int k = 0; k < around; ++k) {
        const double a = 2 * M_PI * k / around;
        for (int i = 0; i <= along; ++i)
          local.emplace_back(r * std::cos(a), r * std::sin(a), -0.5 * l + l * i / along);
      }
      // The caps, ring by ring.
      for (int ring = 0; ring < steps(r); ++ring) {
        const double rr = r * ring / steps(r);
        const int n = std::max(1, steps(2 * M_PI * rr));
        for (int k = 0; k < n; ++k) {
          const double a = 2 * M_PI * k / n;
          for (double z : {-0.5 * l, 0.5 * l})
            local.emplace_back(rr * std::cos(a), rr * std::sin(a), z);
        }
      }
      break;
    }
  }
  for (auto& p : local) p = s.origin * p;
  return local;
}

std::vector<std::string> ShippedHandNames() { return {"radial3", "radial4"}; }

HandModel LoadHandByName(const std::string& name, const HandOptions& options) {
  for (const auto& n : ShippedHandNames()) {
    if (n != name) continue;
    std::vector<fs::path> dirs;
    if (const char* env = std::getenv("VISGRASP_DATA_DIR")) dirs.emplace_back(env);
#ifdef VISGRASP_RELATIVE_DATA_DIR
    // An installed library finds its data beside it, wherever the install was moved.
    Dl_info info;
    if (dladdr(reinterpret_cast<void*>(&ShippedHandNames), &info) != 0 && info.dli_fname) {
      std::error_code ec;
      const fs::path lib = fs::canonical(info.dli_fname, ec);
      if (!ec) dirs.push_back((lib.parent_path() / VISGRASP_RELATIVE_DATA_DIR).lexically_normal());
    }
#endif
#ifdef VISGRASP_DEFAULT_DATA_DIR
    dirs.emplace_back(VISGRASP_DEFAULT_DATA_DIR);
#endif
    for (const auto& d : dirs) {
      const fs::path p = d / "hands" / (name + ".urdf");
      std::error_code ec;
      if (fs::is_regular_file(p, ec)) return LoadHand(p.string(), options);
    }
    core::ThrowIo(name + ".urdf",
                  "shipped hand not found (set VISGRASP_DATA_DIR to the data folder)");
  }
  std::error_code ec;
  if (!fs::exists(name, ec)) {
    core::ThrowIo(name, "no such URDF file, nor a shipped hand (radial3, radial4)");
  }
  return LoadHand(name, options);
}

}  // namespace visgrasp::hand
