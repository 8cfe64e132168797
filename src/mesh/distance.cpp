#include "visgrasp/mesh/distance.hpp"

#include <CGAL/AABB_traits.h>
#include <CGAL/AABB_tree.h>
#include <CGAL/AABB_triangle_primitive.h>
#include <CGAL/Simple_cartesian.h>

#include <iterator>
#include <limits>
#include <vector>

#include "visgrasp/core/error.hpp"

namespace visgrasp::mesh {

namespace {
using K = CGAL::Simple_cartesian<double>;
using Triangles = std::vector<K::Triangle_3>;
using Primitive = CGAL::AABB_triangle_primitive<K, Triangles::const_iterator>;
using Tree = CGAL::AABB_tree<CGAL::AABB_traits<K, Primitive>>;
}  // namespace

struct MeshDistance::Impl {
  Triangles triangles;
  Tree tree;
};

MeshDistance::MeshDistance(const TriangleMesh& mesh) : impl_(std::make_unique<Impl>()) {
  if (mesh.empty()) core::ThrowInvalid("", "mesh", "empty", "distance queries need triangles");
  auto P = [&](int i) {
    const auto& v = mesh.vertices[static_cast<size_t>(i)];
    return K::Point_3(v.x(), v.y(), v.z());
  };
  for (const auto& t : mesh.triangles) {
    K::Triangle_3 tri(P(t[0]), P(t[1]), P(t[2]));
    if (!tri.is_degenerate()) impl_->triangles.push_back(tri);
  }
  if (impl_->triangles.empty())
    core::ThrowInvalid("", "mesh", "degenerate", "every triangle is degenerate");
  impl_->tree.insert(impl_->triangles.cbegin(), impl_->triangles.cend());
  impl_->tree.build();
  impl_->tree.accelerate_distance_queries();
}

MeshDistance::~MeshDistance() = default;

double MeshDistance::Distance(const Eigen::Vector3d& p) const {
  return std::sqrt(impl_->tree.squared_distance(K::Point_3(p.x(), p.y(), p.z())));
}

Eigen::Vector3d MeshDistance::Closest(const Eigen::Vector3d& p) const {
  const K::Point_3 q = impl_->tree.closest_point(K::Point_3(p.x(), p.y(), p.z()));
  return {q.x(), q.y(), q.z()};
}

bool MeshDistance::Contains(const Eigen::Vector3d& p) const {
  const CGAL::Bbox_3 box = impl_->tree.bbox();
  if (p.x() < box.xmin() || p.x() > box.xmax() || p.y() < box.ymin() || p.y() > box.ymax() ||
      p.z() < box.zmin() || p.z() > box.zmax())
    return false;
  int votes = 0;
  const K::Point_3 o(p.x(), p.y(), p.z());
  for (const Eigen::Vector3d& d : kInsideRays) {
    const K::Ray_3 ray(o, K::Vector_3(d.x(), d.y(), d.z()));
    votes += static_cast<int>(impl_->tree.number_of_intersected_primitives(ray) % 2);
  }
  return votes >= 2;
}

RayHit MeshDistance::FirstHit(const Eigen::Vector3d& a, const Eigen::Vector3d& b) const {
  RayHit out;
  const Eigen::Vector3d d = b - a;
  const double length = d.norm();
  if (!(length > 0)) return out;
  const K::Segment_3 segment(K::Point_3(a.x(), a.y(), a.z()), K::Point_3(b.x(), b.y(), b.z()));
  // The tree has no first intersection for segments: every triangle the segment crosses, the
  // nearest kept (a fingertip's step crosses one or two).
  std::vector<Tree::Intersection_and_primitive_id<K::Segment_3>::Type> hits;
  impl_->tree.all_intersections(segment, std::back_inserter(hits));
  double best = std::numeric_limits<double>::infinity();
  for (const auto& [object, id] : hits) {
    const K::Point_3* p = boost::get<K::Point_3>(&object);
    if (!p) continue;  // the segment lies in the triangle's plane: grazing, not crossing
    const Eigen::Vector3d x(p->x(), p->y(), p->z());
    const double t = (x - a).dot(d) / length;
    if (t >= best) continue;
    best = t;
    const K::Triangle_3& tri = *id;
    const K::Vector_3 n = CGAL::cross_product(tri[1] - tri[0], tri[2] - tri[0]);
    out.hit = true;
    out.distance = t;
    out.point = x;
    out.normal = Eigen::Vector3d(n.x(), n.y(), n.z()).normalized();
  }
  return out;
}

}  // namespace visgrasp::mesh
