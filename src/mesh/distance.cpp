#include "visgrasp/mesh/distance.hpp"

#include <CGAL/AABB_traits.h>
#include <CGAL/AABB_tree.h>
#include <CGAL/AABB_triangle_primitive.h>
#include <CGAL/Simple_cartesian.h>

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

}  // namespace visgrasp::mesh
