// Preshaping (the paper's section III): the half-spaces of the silhouettes' bounding boxes, the
// polyhedron they bound (cddlib), its pseudo-inertia ellipsoid, which becomes the initial
// reconstruction surface, and the initial equilateral grasp on it.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "visgrasp/camera/view_set.hpp"
#include "visgrasp/mesh/mesh.hpp"
#include "visgrasp/vision/silhouette.hpp"

namespace visgrasp::recon {

/// A x <= d, one row per plane; `view` says which view (or -1 for the support plane) gave it.
struct HalfSpaces {
  Eigen::Matrix<double, Eigen::Dynamic, 3> A;
  Eigen::VectorXd d;
  std::vector<int> view;
  int sides_skipped = 0;  ///< bounding-box sides on the image border (they bound nothing)
  size_t rows() const { return static_cast<size_t>(d.size()); }
};

/// \brief Four planes per view through the camera centre and two adjacent corners of the
/// silhouette's bounding box (widened by one pixel, so the box is conservative), normals outward; a
/// side touching the image border gives no plane. Plus the support plane when given.
HalfSpaces BoundingHalfSpaces(const camera::ViewSet& views,
                              const std::vector<vision::Silhouette>& silhouettes,
                              bool use_support_plane = true);

/// \brief The vertices of {x : A x <= d} by cddlib (its basic feasible solutions).
/// Throws core::Error for an empty polyhedron (inconsistent calibration) or an unbounded one
/// (views that do not surround the object).
std::vector<Eigen::Vector3d> PolyhedronVertices(const HalfSpaces& h,
                                                const std::string& source = {});

/// Test oracle: every plane triple solved and kept when feasible (tolerance `tol` metres).
std::vector<Eigen::Vector3d> PolyhedronVerticesBruteForce(const HalfSpaces& h, double tol = 1e-9);

/// The convex hull of points as a closed, outward-oriented triangle mesh (qhull).
mesh::TriangleMesh ConvexHullMesh(const std::vector<Eigen::Vector3d>& points);

/// \brief An ellipsoid {x : sum_k ((axes.col(k) . (x - centre)) / semi_axes[k])^2 <= 1}.
/// Axes are unit columns, sorted by decreasing semi-axis (column 0 is the major axis).
struct Ellipsoid {
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  Eigen::Matrix3d axes = Eigen::Matrix3d::Identity();
  Eigen::Vector3d semi_axes = Eigen::Vector3d::Ones();  ///< m

  /// sum of squared normalised coordinates: < 1 inside, 1 on the surface.
  double Level(const Eigen::Vector3d& p) const;
  /// Outward unit normal at the surface point nearest along the ray from the centre.
  Eigen::Vector3d Normal(const Eigen::Vector3d& p) const;
  /// Point on the surface in direction `dir` (world) from the centre.
  Eigen::Vector3d SurfacePoint(const Eigen::Vector3d& dir) const;
  /// A latitude-longitude mesh of the surface.
  mesh::TriangleMesh Mesh(int parallels = 24, int meridians = 48) const;
};

/// \brief The pseudo-inertia ellipsoid of `vertices` (central moments, eigen-decomposition),
/// centred at `centre`, semi-axes proportional to the square roots of the eigenvalues, scaled so
/// every vertex is inside, then enlarged by `margin` (0.10 = 10 %).
Ellipsoid FitPseudoInertiaEllipsoid(const std::vector<Eigen::Vector3d>& vertices,
                                    const Eigen::Vector3d& centre, double margin);

/// The initial grasp: n_f contacts on the ellipsoid, equally spaced in angle about its centre.
struct InitialGrasp {
  std::vector<Eigen::Vector3d> contacts;  ///< world, on the ellipsoid
  std::vector<Eigen::Vector3d> normals;   ///< outward unit normals there
  int plane =
      0;  ///< 0: perpendicular to the major axis (the paper's), 1: to the middle, 2: to the minor
  Eigen::Vector3d plane_normal = Eigen::Vector3d::UnitZ();
  double phase = 0;        ///< rad, angle of the first contact in the plane
  double offset = 0;       ///< the section's shift along the plane's axis, in semi-axes
  double clearance_m = 0;  ///< smallest height of a contact above the support plane (inf if none)
  bool above_support = true;  ///< every contact at least the required clearance above the support
  std::string reason;         ///< why this plane was chosen
};

struct PreshapeOptions {
  double margin = 0.10;              ///< ellipsoid enlargement
  int fingers = 3;                   ///< n_f
  bool use_support_plane = true;     ///< add the view set's support plane to the half-spaces
  double support_clearance = 0.005;  ///< m, contacts must be this far above the support plane

  void Validate() const;
};

/// \brief The n_f contacts on the ellipse cut by the plane through the centre perpendicular to
/// the major axis (the paper's "plane parallel to the two minor axes"); where the support plane
/// puts a contact too low, the phase is turned and then the other principal planes are tried,
/// in order, and the choice is recorded.
InitialGrasp InitialGraspConfiguration(const Ellipsoid& e, int fingers,
                                       const std::optional<Eigen::Vector4d>& support_plane,
                                       double clearance);

/// "perpendicular to the major axis" (0), "... middle axis" (1), "... minor axis" (2).
const char* PrincipalPlaneName(int plane);

/// The n_f contacts on the ellipse cut by principal plane `plane` (0: perpendicular to the
/// major axis, 1: middle, 2: minor), at the phase that keeps the lowest contact highest above
/// the support plane; `above_support` is left true (the caller judges the clearance).
/// `offset` (in (-1, 1)) moves the section along the plane's axis by that many semi-axes, away
/// from the support plane (a smaller ring nearer the palm; 0: through the centre).
InitialGrasp InitialGraspOnPlane(const Ellipsoid& e, int fingers, int plane,
                                 const std::optional<Eigen::Vector4d>& support_plane,
                                 double offset = 0);

struct PreshapeResult {
  vision::CentroidResult centroid;
  HalfSpaces half_spaces;
  std::vector<Eigen::Vector3d> vertices;  ///< of the bounding polyhedron
  Ellipsoid ellipsoid;
  InitialGrasp grasp;
};

/// The whole preshaping stage. Throws core::Error on degenerate input.
PreshapeResult Preshape(const camera::ViewSet& views,
                        const std::vector<vision::Silhouette>& silhouettes,
                        const PreshapeOptions& options = {});

}  // namespace visgrasp::recon
