// Triangle meshes: loading (OBJ, PLY, STL and OFF by visgrasp's own readers, other formats
// through assimp), binary PLY and OBJ writing, and the solid properties the pipeline and the
// evaluation need (volume, centre of mass, bounding box).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <string>
#include <utility>
#include <vector>

namespace visgrasp::mesh {

/// \brief An indexed triangle mesh. Triangles are counter-clockwise seen from outside for a
/// closed, outward-oriented surface. Units are whatever the file had until rescaled (metres
/// everywhere in the pipeline).
struct TriangleMesh {
  std::vector<Eigen::Vector3d> vertices;
  std::vector<Eigen::Vector3i> triangles;
  std::vector<Eigen::Vector3d> vertex_normals;  ///< empty, or one unit normal per vertex

  bool empty() const { return vertices.empty() || triangles.empty(); }
};

/// Axis-aligned bounding box.
struct Box {
  Eigen::Vector3d min = Eigen::Vector3d::Constant(0.0);
  Eigen::Vector3d max = Eigen::Vector3d::Constant(0.0);
  Eigen::Vector3d Size() const { return max - min; }
  Eigen::Vector3d Centre() const { return 0.5 * (min + max); }
};

/// \brief Loads OBJ, PLY, STL or OFF (read by visgrasp, in double precision) or any other
/// format assimp reads, all parts merged into one mesh, triangulated, only the vertices the
/// triangles use kept, vertices at identical positions merged and degenerate triangles dropped.
/// Throws core::Error: kIo for a missing file, kParse for an unreadable one, kInvalidInput for a
/// file with no triangles.
TriangleMesh LoadMesh(const std::string& path);

/// Writes binary little-endian PLY (vertices, normals when present, faces).
void WritePly(const std::string& path, const TriangleMesh& mesh);
/// Writes Wavefront OBJ (v, vn when present, f).
void WriteObj(const std::string& path, const TriangleMesh& mesh);

/// Merges vertices closer than `tolerance` (0 = identical positions) and drops triangles that
/// become degenerate. Returns the number of vertices removed.
size_t MergeDuplicateVertices(TriangleMesh& mesh, double tolerance = 0.0);

/// Area-weighted vertex normals (unit length).
void ComputeVertexNormals(TriangleMesh& mesh);

/// The three skew unit rays whose majority vote of crossing parity decides Contains.
inline const Eigen::Vector3d kInsideRays[3] = {
    Eigen::Vector3d(0.3137, 0.1741, 0.9334).normalized(),
    Eigen::Vector3d(-0.6411, 0.4423, 0.6271).normalized(),
    Eigen::Vector3d(0.2213, -0.8519, -0.4747).normalized()};

Box BoundingBox(const TriangleMesh& mesh);
/// Points on the surface of a box centred at the origin with these half extents, on a grid of
/// about `spacing` along each side (corners and edges included).
std::vector<Eigen::Vector3d> BoxSurfacePoints(const Eigen::Vector3d& half_extents, double spacing);
/// Total triangle area, m².
double SurfaceArea(const TriangleMesh& mesh);
/// \brief Signed enclosed volume by the divergence theorem (positive for an outward-oriented
/// closed surface), m³. Meaningful for closed surfaces only.
double Volume(const TriangleMesh& mesh);
/// Whether `p` is inside a closed mesh: the parity of its crossings along three fixed skew rays,
/// by majority (brute force over the triangles).
bool Contains(const TriangleMesh& mesh, const Eigen::Vector3d& p);
/// Centre of mass of the enclosed solid of uniform density (closed surfaces only).
Eigen::Vector3d SolidCentreOfMass(const TriangleMesh& mesh);

/// The first point of `mesh` on the ray from `origin` along `direction` within `max_distance`
/// (Moller-Trumbore over every triangle: for a few rays, cheaper than building a tree), with the
/// hit triangle's unit normal by its winding (outward on a closed, outward-oriented mesh).
struct RayHit {
  bool hit = false;
  double distance = 0;
  Eigen::Vector3d point = Eigen::Vector3d::Zero(), normal = Eigen::Vector3d::Zero();
};
/// Moller-Trumbore: the distance along the unit direction `u` from `o` to the triangle (a, b, c),
/// or -1 when the ray misses it (parallel, outside, or behind the origin).
inline double RayTriangleDistance(const Eigen::Vector3d& o, const Eigen::Vector3d& u,
                                  const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                  const Eigen::Vector3d& c) {
  const Eigen::Vector3d e1 = b - a, e2 = c - a;
  const Eigen::Vector3d p = u.cross(e2);
  const double det = e1.dot(p);
  if (std::abs(det) < 1e-18) return -1;  // parallel to the triangle
  const double inv = 1 / det;
  const Eigen::Vector3d s = o - a;
  const double bu = s.dot(p) * inv;
  if (bu < 0 || bu > 1) return -1;
  const Eigen::Vector3d q = s.cross(e1);
  const double bv = u.dot(q) * inv;
  if (bv < 0 || bu + bv > 1) return -1;
  const double dist = e2.dot(q) * inv;
  return dist < 0 ? -1 : dist;
}

RayHit FirstHit(const TriangleMesh& mesh, const Eigen::Vector3d& origin,
                const Eigen::Vector3d& direction, double max_distance);
/// An orthonormal basis (u, v) of the plane with unit normal n.
inline void PlaneBasis(const Eigen::Vector3d& n, Eigen::Vector3d* u, Eigen::Vector3d* v) {
  const Eigen::Vector3d ref =
      std::abs(n.z()) < 0.9 ? Eigen::Vector3d::UnitZ() : Eigen::Vector3d::UnitX();
  *u = n.cross(ref).normalized();
  *v = n.cross(*u);
}

/// \brief Rays from outside towards a centre: each triangle's directions from the centre lie in
/// a spherical cap, so a ray tests only the triangles whose cap holds its direction (about 1 %
/// of a 20k-triangle mesh). The mesh must outlive the caster.
class RadialCaster {
 public:
  /// `binned`: the triangles binned by their directions from the centre (a latitude-longitude
  /// grid), so that a cast tests about a hundredth of them; it costs a few hundred casts to
  /// build, so it pays for many casts (the oracle's thousands, not the search's tens). The
  /// hits are the same either way.
  RadialCaster(const TriangleMesh& mesh, const Eigen::Vector3d& centre, bool binned = false);
  /// The outermost surface point on the half-line centre + s u, 0 < s < reach (u unit): where a
  /// fingertip closing from outside along -u meets the surface; its normal by the winding.
  RayHit Cast(const Eigen::Vector3d& u, double reach) const;
  /// The mean distance from the centre of the hits of `rays` rays in the plane spanned by the
  /// unit vectors u and v (a section's mean radius), and how many hit.
  std::pair<double, int> MeanRadius(const Eigen::Vector3d& u, const Eigen::Vector3d& v,
                                    double reach, int rays = 8) const;
  const Eigen::Vector3d& centre() const { return c_; }

 private:
  const TriangleMesh* m_;
  Eigen::Vector3d c_;
  std::vector<Eigen::Vector3d> axes_;
  std::vector<double> cos_;
  // Directions from the centre binned on a latitude-longitude grid (lat_ x 2 lat_ cells): each
  // cell lists, in increasing order, the triangles whose cone of directions can reach into it
  // (CSR: cell_start_, cell_items_), so a cast tests those alone, in the same order as all.
  int lat_ = 0;  // 0: not binned
  std::vector<int> cell_start_, cell_items_;
  int Cell(const Eigen::Vector3d& u) const;
};

/// Flips every triangle (turns an inward-oriented surface outward).
void FlipOrientation(TriangleMesh& mesh);
/// Number of edges used by other than exactly two triangles (0 for a closed manifold surface).
size_t CountBoundaryOrNonManifoldEdges(const TriangleMesh& mesh);

/// Scales about the origin by `factor`.
void Scale(TriangleMesh& mesh, double factor);
void Translate(TriangleMesh& mesh, const Eigen::Vector3d& offset);
/// \brief Scales so that the longest side of the bounding box is `size` metres, then translates
/// so the box is centred on x = y = 0 and rests on the table z = 0. Returns the scale factor.
double RescaleOntoTable(TriangleMesh& mesh, double size);

}  // namespace visgrasp::mesh
