// CGAL stays in this one translation unit (it is slow to compile).
#include "visgrasp/mesh/implicit.hpp"

#include <CGAL/Complex_2_in_triangulation_3.h>
#include <CGAL/Delaunay_triangulation_3.h>
#include <CGAL/Delaunay_triangulation_cell_base_with_circumcenter_3.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/IO/facets_in_complex_2_to_triangle_mesh.h>
#include <CGAL/Implicit_surface_3.h>
#include <CGAL/Random.h>
#include <CGAL/Robust_circumcenter_traits_3.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/Surface_mesh_cell_base_3.h>
#include <CGAL/Surface_mesh_vertex_base_3.h>
#include <CGAL/Triangulation_data_structure_3.h>
#include <CGAL/make_surface_mesh.h>

#include <algorithm>
#include <cstdlib>

#include "visgrasp/core/error.hpp"

namespace visgrasp::mesh {
namespace {

// A vertex or cell base with an insertion time stamp (CGAL's Has_timestamp, as Mesh_3's own
// bases have): the triangulation's handles then compare by the order they were made in, not by
// their heap addresses, so the mesher refines in the same order whatever the process allocated
// before (CGAL::Surface_mesh_default_triangulation_3's bases have no stamps).
template <class Base>
class Stamped : public Base {
 public:
  using Base::Base;
  template <class TDS2>
  struct Rebind_TDS {
    using Other = Stamped<typename Base::template Rebind_TDS<TDS2>::Other>;
  };
  using Has_timestamp = CGAL::Tag_true;
  std::size_t time_stamp() const { return stamp_; }
  void set_time_stamp(const std::size_t& stamp) { stamp_ = stamp; }

 private:
  std::size_t stamp_ = std::size_t(-1);
};

// CGAL::Surface_mesh_default_triangulation_3, its bases stamped.
using K = CGAL::Robust_circumcenter_traits_3<CGAL::Exact_predicates_inexact_constructions_kernel>;
using Vb = Stamped<CGAL::Surface_mesh_vertex_base_3<K>>;
using Cb = Stamped<CGAL::Delaunay_triangulation_cell_base_with_circumcenter_3<
    K, CGAL::Surface_mesh_cell_base_3<K>>>;
using Tr = CGAL::Delaunay_triangulation_3<K, CGAL::Triangulation_data_structure_3<Vb, Cb>>;
using C2t3 = CGAL::Complex_2_in_triangulation_3<Tr>;
using GT = Tr::Geom_traits;
using Point_3 = GT::Point_3;
using Sphere_3 = GT::Sphere_3;
using FT = GT::FT;

struct FunctionAdapter {
  const ImplicitFunction* f;
  FT operator()(const Point_3& p) const { return (*f)(Eigen::Vector3d(p.x(), p.y(), p.z())); }
};

}  // namespace

void ImplicitMeshOptions::Validate() const {
  core::Validator v("ImplicitMeshOptions");
  v.Require(bounding_radius > 0, "bounding_radius", bounding_radius, "must be > 0")
      .Require(facet_size > 0, "facet_size", facet_size, "must be > 0")
      .Require(facet_distance > 0, "facet_distance", facet_distance, "must be > 0")
      .Require(facet_angle_deg > 0 && facet_angle_deg <= 30, "facet_angle_deg", facet_angle_deg,
               "must be in (0, 30] (CGAL's guarantee of termination)");
  v.Throw();
}

TriangleMesh MeshImplicitSurface(const ImplicitFunction& f, const ImplicitMeshOptions& options) {
  options.Validate();
  if (!(f(options.inside_point) < 0)) {
    core::ThrowInvalid("", "ImplicitMeshOptions.inside_point", "f >= 0",
                       "the inside point is not inside the surface");
  }
  // The refinement order follows the triangulation's handles, which compare by their time
  // stamps (Stamped above), and the generators are seeded: the same surface gives the same mesh
  // whatever the process meshed or allocated before, under any allocator. (With CGAL's default
  // bases the handles compare by heap address: the same surface meshed twice in one thread gave
  // 10222, then 10341 vertices.)
  CGAL::get_default_random() = CGAL::Random(20090101);
  std::srand(20090101);  // and whatever still draws from the C generator
  CGAL::Surface_mesh<Point_3> sm;
  {
    Tr tr;
    C2t3 c2t3(tr);
    const Eigen::Vector3d& c = options.inside_point;
    FunctionAdapter adapter{&f};
    CGAL::Implicit_surface_3<GT, FunctionAdapter> surface(
        adapter,
        Sphere_3(Point_3(c.x(), c.y(), c.z()), options.bounding_radius * options.bounding_radius),
        1e-7);
    CGAL::Surface_mesh_default_criteria_3<Tr> criteria(options.facet_angle_deg, options.facet_size,
                                                       options.facet_distance);
    CGAL::make_surface_mesh(c2t3, surface, criteria, CGAL::Manifold_tag());
    CGAL::facets_in_complex_2_to_triangle_mesh(c2t3, sm);
  }

  TriangleMesh out;
  out.vertices.reserve(sm.number_of_vertices());
  std::vector<int> index(sm.num_vertices(), -1);
  for (auto v : sm.vertices()) {
    const Point_3& p = sm.point(v);
    index[v.idx()] = static_cast<int>(out.vertices.size());
    out.vertices.emplace_back(p.x(), p.y(), p.z());
  }
  for (auto face : sm.faces()) {
    Eigen::Vector3i t;
    int k = 0;
    for (auto v : CGAL::vertices_around_face(sm.halfedge(face), sm)) {
      if (k < 3) t[k] = index[v.idx()];
      ++k;
    }
    if (k == 3) out.triangles.push_back(t);
  }
  // The faces come out in the order of CGAL's cells in memory: sort them (each rotated to
  // start at its smallest index, orientation kept) so that the mesh is the same in every run.
  for (auto& t : out.triangles) {
    while (t[0] > t[1] || t[0] > t[2]) t = Eigen::Vector3i(t[1], t[2], t[0]);
  }
  std::sort(out.triangles.begin(), out.triangles.end(),
            [](const Eigen::Vector3i& a, const Eigen::Vector3i& b) {
              return std::lexicographical_compare(a.data(), a.data() + 3, b.data(), b.data() + 3);
            });
  if (out.triangles.empty()) {
    core::ThrowInvalid("", "implicit surface", "0 triangles",
                       "the surface mesher found no surface");
  }
  if (Volume(out) < 0) FlipOrientation(out);
  ComputeVertexNormals(out);
  return out;
}

}  // namespace visgrasp::mesh
