// The objects of synthetic scenes: procedural objects shipped by the project (teddy, bottle,
// simple shapes), each one closed surface resting on the table z = 0, and objects from mesh files.
#pragma once

#include <Eigen/Core>
#include <functional>
#include <string>
#include <vector>

#include "visgrasp/mesh/mesh.hpp"

namespace visgrasp::scene {

/// \brief A known object in world coordinates (metres, resting on z = 0).
/// For procedural objects `implicit` is the exact shape (negative inside; a union of parts is the
/// minimum of their functions, so shared volume counts once) and `mesh` its closed boundary.
struct Object {
  std::string name;
  mesh::TriangleMesh mesh;
  std::function<double(const Eigen::Vector3d&)> implicit;  ///< empty for mesh files
  bool procedural = false;

  /// Inside test: the implicit function when there is one, else ray parity on the mesh.
  bool Inside(const Eigen::Vector3d& p_world) const;
};

/// The names of the procedural objects: teddy, bottle, sphere, box, cylinder, ellipsoid, torus.
const std::vector<std::string>& ProceduralObjectNames();

/// Whether `name` is a procedural object: one of ProceduralObjectNames(), or "gen:N" (N >= 0),
/// the generated object N of the development set.
bool IsProceduralObjectName(const std::string& name);

/// The halves of the generated development set: tuning (even N, where defaults are chosen) and
/// held out (odd N, where they are measured).
enum class DevelopmentHalf { kAll, kTuning, kHeldOut };

/// \brief The first `count` names of the generated development set ("gen:N") in `half`: seeded
/// shapes of six kinds in turn (N mod 6: superellipsoids, chains of overlapping ellipsoids,
/// boxes of many aspect ratios and flat ones, open cups, mugs with handles (cups and mugs
/// upright or lying on their side), cylinders from discs to tall cans, upright or lying), each
/// a closed surface on the table. A name means the same object on every platform. The tuning
/// half is N = 0-5, 12-17, 24-29, ... (floor(N / 6) even), the held-out half N = 6-11, 18-23,
/// ...: each holds every kind equally often.
std::vector<std::string> DevelopmentSet(int count, DevelopmentHalf half = DevelopmentHalf::kAll);

/// One-line description of a procedural object (for --help and docs).
std::string DescribeProceduralObject(const std::string& name);

/// \brief A procedural object. `size` > 0 rescales it so its longest side is `size` m (0 keeps
/// the natural size given in docs/objects.md). Throws core::Error for an unknown name. Meshed
/// once per process and size, then copied (meshing the teddy takes about 1 s, BM_MeshTeddy); a mesh
/// made again is the same to the bit (mesh::MeshImplicitSurface does not depend on heap addresses).
Object MakeProceduralObject(const std::string& name, double size = 0);

/// The same, meshed anew on every call (for benchmarking the mesher).
Object BuildProceduralObject(const std::string& name, double size = 0);

/// \brief A procedural object name or a mesh file. A mesh is rescaled so its longest side is
/// `size` m; with size = 0 a mesh whose longest side is between 1 cm and 1 m is taken to be in
/// metres already, any other is rescaled to 0.2 m (with a warning). Either way it is centred on
/// x = y = 0 and placed on the table. `up` names the mesh axis that points up ('x', 'y', 'z', or
/// '-x', ...): many OBJ files are y-up; the mesh is rotated so that axis becomes world z.
Object LoadObject(const std::string& name_or_path, double size = 0, const std::string& up = "z");

/// Ray-parity inside test on a mesh (majority over three ray directions; robust to small holes).
bool InsideMesh(const mesh::TriangleMesh& mesh, const Eigen::Vector3d& p);

}  // namespace visgrasp::scene
