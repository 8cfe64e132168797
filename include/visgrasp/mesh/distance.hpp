// Closest-point and distance queries against a triangle mesh (CGAL's AABB tree behind a pimpl).
#pragma once

#include <Eigen/Core>
#include <memory>

#include "visgrasp/mesh/mesh.hpp"

namespace visgrasp::mesh {

/// \brief Distance queries to a fixed mesh; build once, query from any number of threads.
class MeshDistance {
 public:
  explicit MeshDistance(const TriangleMesh& mesh);
  ~MeshDistance();
  MeshDistance(const MeshDistance&) = delete;
  MeshDistance& operator=(const MeshDistance&) = delete;

  /// Unsigned distance from `p` to the surface, m.
  double Distance(const Eigen::Vector3d& p) const;
  /// The surface point nearest to `p`.
  Eigen::Vector3d Closest(const Eigen::Vector3d& p) const;
  /// `p` lies inside the (closed) mesh: mesh::Contains's three skew rays, through the tree.
  bool Contains(const Eigen::Vector3d& p) const;
  /// The first surface point on the segment from `a` to `b` (through the tree), with the hit
  /// triangle's unit normal by its winding; `distance` is from `a`.
  RayHit FirstHit(const Eigen::Vector3d& a, const Eigen::Vector3d& b) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace visgrasp::mesh
