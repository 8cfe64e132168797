// Closest-point and distance queries against a triangle mesh (CGAL's AABB tree behind a pimpl).
#pragma once

#include <Eigen/Core>
#include <memory>

#include "visgrasp/mesh/mesh.hpp"

namespace visgrasp::mesh {

/// \brief Distance queries to a fixed mesh; build once, query from any number of threads.
class MeshDistance {
 public:
  /// `distance_queries = false` skips the distance acceleration (enough for FirstHit).
  explicit MeshDistance(const TriangleMesh& mesh, bool distance_queries = true);
  ~MeshDistance();
  MeshDistance(const MeshDistance&) = delete;
  MeshDistance& operator=(const MeshDistance&) = delete;

  /// Unsigned distance from `p` to the surface, m.
  double Distance(const Eigen::Vector3d& p) const;
  /// The surface point nearest to `p`.
  Eigen::Vector3d Closest(const Eigen::Vector3d& p) const;

  /// The first surface point on the ray from `origin` along `direction` within `max_distance`,
  /// with the hit triangle's unit normal (its winding's, i.e. outward on a closed mesh).
  struct Hit {
    bool hit = false;
    double distance = 0;
    Eigen::Vector3d point = Eigen::Vector3d::Zero(), normal = Eigen::Vector3d::Zero();
  };
  Hit FirstHit(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction,
               double max_distance) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace visgrasp::mesh
