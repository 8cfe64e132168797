// Meshing of implicit surfaces {x : f(x) = 0} (f < 0 inside) with CGAL's surface mesher: how the
// project turns procedural objects made of overlapping parts into one closed surface.
#pragma once

#include <Eigen/Core>
#include <functional>

#include "visgrasp/mesh/mesh.hpp"

namespace visgrasp::mesh {

/// Signed implicit function: negative inside, positive outside, zero on the surface (metres).
using ImplicitFunction = std::function<double(const Eigen::Vector3d&)>;

struct ImplicitMeshOptions {
  Eigen::Vector3d inside_point = Eigen::Vector3d::Zero();  ///< f(inside_point) < 0
  double bounding_radius = 0.1;  ///< m; the surface lies inside this sphere about inside_point
  double facet_size = 0.004;     ///< m, upper bound on the triangles' circumradius
  double facet_distance = 1e-4;  ///< m, upper bound on the triangles' distance to the surface
  double facet_angle_deg = 25;   ///< lower bound on the triangles' smallest angle

  void Validate() const;
};

/// \brief A closed, manifold, outward-oriented triangle mesh of the surface f = 0 (vertices lie
/// on the surface to 1e-7 of the bounding radius). Deterministic for the same inputs.
TriangleMesh MeshImplicitSurface(const ImplicitFunction& f, const ImplicitMeshOptions& options);

}  // namespace visgrasp::mesh
