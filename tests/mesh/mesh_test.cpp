#include "visgrasp/mesh/mesh.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <random>

#include "internal/mesh_readers.hpp"
#include "test_support.hpp"
#include "visgrasp/core/error.hpp"
#include "visgrasp/scene/objects.hpp"

namespace visgrasp::mesh {
namespace {

// A closed, outward-oriented axis-aligned box [0,a]x[0,b]x[0,c].
TriangleMesh BoxMesh(double a, double b, double c) {
  TriangleMesh m;
  for (int i = 0; i < 8; ++i) m.vertices.emplace_back(i & 1 ? a : 0, i & 2 ? b : 0, i & 4 ? c : 0);
  const int f[12][3] = {{0, 2, 1}, {1, 2, 3}, {4, 5, 6}, {5, 7, 6}, {0, 1, 4}, {1, 5, 4},
                        {2, 6, 3}, {3, 6, 7}, {0, 4, 2}, {2, 4, 6}, {1, 3, 5}, {3, 7, 5}};
  for (const auto& t : f) m.triangles.emplace_back(t[0], t[1], t[2]);
  return m;
}

TEST(Mesh, BoxVolumeCentreAreaExact) {
  const TriangleMesh m = BoxMesh(0.1, 0.2, 0.3);
  EXPECT_NEAR(Volume(m), 0.006, 1e-15);
  EXPECT_NEAR(SurfaceArea(m), 2 * (0.02 + 0.03 + 0.06), 1e-15);
  EXPECT_LT((SolidCentreOfMass(m) - Eigen::Vector3d(0.05, 0.1, 0.15)).norm(), 1e-15);
  EXPECT_EQ(CountBoundaryOrNonManifoldEdges(m), 0u);
  TriangleMesh flipped = m;
  FlipOrientation(flipped);
  EXPECT_NEAR(Volume(flipped), -0.006, 1e-15);
}

// Inside a closed box, and not outside it or just beyond a face.
// The binned radial caster tests only the triangles binned with the ray's direction: it finds
// the unbinned caster's hit to the bit and that of the test of every triangle (the outermost
// surface point along each ray from the centre, FirstHit from outside inwards), on the teddy bear
// (20 000 triangles, arms and ears in front of the body along many rays) and on a 12-triangle box
// (whose triangles span whole cells), for 4000 random directions, the poles, and directions on the
// grid's seam at longitude pi.
TEST(Mesh, RadialCasterFindsTheHitOfEveryTriangle) {
  for (const TriangleMesh& m : {scene::LoadObject("teddy").mesh, BoxMesh(0.1, 0.06, 0.03)}) {
    const Eigen::Vector3d c = SolidCentreOfMass(m);
    const RadialCaster caster(m, c, /*binned=*/true), every(m, c);
    double reach = 0;
    for (const auto& v : m.vertices) reach = std::max(reach, 1.5 * (v - c).norm());
    std::vector<Eigen::Vector3d> dirs = {Eigen::Vector3d::UnitZ(), -Eigen::Vector3d::UnitZ()};
    for (const double z : {-0.9, -0.3, 0.0, 0.4, 0.95})
      dirs.emplace_back(-std::sqrt(1 - z * z), 0.0, z);  // longitude pi exactly
    std::mt19937 rng(7);
    std::normal_distribution<double> g;
    for (int k = 0; k < 4000; ++k)
      dirs.push_back(Eigen::Vector3d(g(rng), g(rng), g(rng)).normalized());
    int hits = 0;
    for (const Eigen::Vector3d& u : dirs) {
      const RayHit a = caster.Cast(u, reach);
      const RayHit b = FirstHit(m, c + reach * u, -u, reach);
      const RayHit e = every.Cast(u, reach);
      ASSERT_EQ(a.hit, b.hit) << u.transpose();
      ASSERT_EQ(a.hit, e.hit) << u.transpose();
      EXPECT_EQ(a.point, e.point) << u.transpose();  // the same triangles in the same order
      EXPECT_EQ(a.normal, e.normal) << u.transpose();
      if (!a.hit) continue;
      ++hits;
      EXPECT_LT((a.point - b.point).norm(), 1e-12) << u.transpose();
    }
    EXPECT_EQ(hits, static_cast<int>(dirs.size()));  // both are closed around their centres
  }
}

TEST(Mesh, ContainsTellsInsideFromOutside) {
  const TriangleMesh m = BoxMesh(0.1, 0.2, 0.3);
  EXPECT_TRUE(Contains(m, {0.05, 0.1, 0.15}));
  EXPECT_TRUE(Contains(m, {0.001, 0.199, 0.299}));
  EXPECT_FALSE(Contains(m, {0.05, 0.1, 0.301}));
  EXPECT_FALSE(Contains(m, {-0.001, 0.1, 0.15}));
  EXPECT_FALSE(Contains(m, {0.5, 0.5, 0.5}));
}

TEST(Mesh, RescaleOntoTable) {
  TriangleMesh m = BoxMesh(4, 2, 1);
  Translate(m, {10, -3, 5});
  const double s = RescaleOntoTable(m, 0.2);
  EXPECT_DOUBLE_EQ(s, 0.05);
  const Box box = BoundingBox(m);
  EXPECT_NEAR(box.min.z(), 0, 1e-15);
  EXPECT_NEAR(box.max.x(), 0.1, 1e-15);
  EXPECT_NEAR(box.min.x(), -0.1, 1e-15);
  EXPECT_NEAR(box.Centre().y(), 0, 1e-15);
  EXPECT_NEAR(Volume(m), 0.2 * 0.1 * 0.05, 1e-15);
}

TEST(Mesh, PlyAndObjRoundTripThroughOurReader) {
  const std::string dir = testing::TempDir("mesh_io");
  TriangleMesh m = BoxMesh(0.1, 0.2, 0.3);
  ComputeVertexNormals(m);
  for (const std::string ext : {".ply", ".obj"}) {
    const std::string path = dir + "/box" + ext;
    ext == ".ply" ? WritePly(path, m) : WriteObj(path, m);
    const TriangleMesh back = LoadMesh(path);
    EXPECT_EQ(back.vertices.size(), 8u) << ext;
    EXPECT_EQ(back.triangles.size(), 12u) << ext;
    // Read in double precision: the OBJ's 17 digits and the PLY's doubles give the box back to
    // a few units in the last place of 0.006 m^3.
    EXPECT_NEAR(Volume(back), 0.006, 1e-17) << ext;
    EXPECT_EQ(CountBoundaryOrNonManifoldEdges(back), 0u) << ext;
  }
}

TEST(Mesh, DuplicatedVerticesAreMerged) {
  // A soup: every triangle with its own three vertices, as STL files store them.
  const TriangleMesh box = BoxMesh(1, 1, 1);
  TriangleMesh soup;
  for (const auto& t : box.triangles) {
    const int base = static_cast<int>(soup.vertices.size());
    for (int k = 0; k < 3; ++k) soup.vertices.push_back(box.vertices[t[k]]);
    soup.triangles.emplace_back(base, base + 1, base + 2);
  }
  EXPECT_EQ(MergeDuplicateVertices(soup), 36u - 8u);
  EXPECT_EQ(soup.vertices.size(), 8u);
  EXPECT_EQ(CountBoundaryOrNonManifoldEdges(soup), 0u);
}

TEST(Mesh, EmptyOrMissingFilesAreClearErrors) {
  const std::string dir = testing::TempDir("mesh_bad");
  { std::ofstream(dir + "/empty.obj") << "# nothing\nv 0 0 0\nv 1 0 0\n"; }
  VISGRASP_EXPECT_THROW_MESSAGE(LoadMesh(dir + "/empty.obj"), "empty.obj");
  VISGRASP_EXPECT_THROW_MESSAGE(LoadMesh(dir + "/missing.ply"),
                                dir + "/missing.ply: no such mesh file");
  { std::ofstream(dir + "/garbage.ply") << "ply\nformat nonsense\nend_header\n"; }
  VISGRASP_EXPECT_THROW_MESSAGE(LoadMesh(dir + "/garbage.ply"),
                                "garbage.ply: format = nonsense: must be ascii");
}

// Issue 20's mesh classes: assimp trusts the counts a file declares (a PLY without end_header
// hung it, short data ended on its asserts or read past its buffers). Each is one error naming
// the file, the field and the value.
TEST(Mesh, MalformedPlyOffAndObjFilesAreClearErrors) {
  const std::string dir = testing::TempDir("mesh_malformed");
  const std::string tri_header =
      "element vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
      "element face 1\nproperty list uchar int vertex_indices\n";
  auto write = [&](const std::string& name, const std::string& text) {
    std::ofstream(dir + "/" + name, std::ios::binary) << text;
    return dir + "/" + name;
  };
  const std::string body = "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n";
  // The valid ones load: one triangle each.
  EXPECT_EQ(
      LoadMesh(write("ok.ply", "ply\nformat ascii 1.0\n" + tri_header + "end_header\n" + body))
          .triangles.size(),
      1u);
  EXPECT_EQ(LoadMesh(write("ok.off", "OFF\n3 1 0\n" + body)).triangles.size(), 1u);
  EXPECT_EQ(
      LoadMesh(write("ok.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/1 2/2 3/3\n")).triangles.size(), 1u);
  VISGRASP_EXPECT_THROW_MESSAGE(
      LoadMesh(write("noend.ply", "ply\nformat ascii 1.0\n" + tri_header + body)),
      "noend.ply: end_header: the PLY header has no end_header line");
  VISGRASP_EXPECT_THROW_MESSAGE(
      LoadMesh(write("short.ply", "ply\nformat ascii 1.0\n" + tri_header + "end_header\n0 0 0\n")),
      "short.ply: element vertex = 3: declared, but the data end after 1 rows");
  // One row per line, as assimp reads them: a value left over or one missing on a row's line
  // (read across lines, the first kind made assimp's PLY loader leak; found by fuzz_mesh).
  VISGRASP_EXPECT_THROW_MESSAGE(
      LoadMesh(write("extra.ply", "ply\nformat ascii 1.0\n" + tri_header +
                                      "end_header\n0 0 0 7\n1 0 0\n0 1 0\n3 0 1 2\n")),
      "extra.ply: vertex row 0 (line 10) = 4 values: more than the element's properties take (3;");
  VISGRASP_EXPECT_THROW_MESSAGE(
      LoadMesh(write("split.ply", "ply\nformat ascii 1.0\n" + tri_header +
                                      "end_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1\n2\n")),
      "split.ply: face row 0 (line 13) = 3 values: too few for the element's properties");
  // A blank line among the rows: assimp skips one, but reads two, or a line of spaces, as a
  // row (two made it read a face of no corners and abort on its triangulation's assert).
  VISGRASP_EXPECT_THROW_MESSAGE(
      LoadMesh(write("blank.ply", "ply\nformat ascii 1.0\n" + tri_header +
                                      "end_header\n0 0 0\n1 0 0\n\n\n0 1 0\n3 0 1 2\n")),
      "blank.ply: line 12 = a blank line: vertex row 2 expected there (one row per line, no "
      "blank lines)");
  VISGRASP_EXPECT_THROW_MESSAGE(
      LoadMesh(write("spaces.ply", "ply\nformat ascii 1.0\n" + tri_header +
                                       "end_header\n0 0 0\n1 0 0\n0 1 0\n \t\n3 0 1 2\n")),
      "spaces.ply: line 13 = a blank line: face row 0 expected there");
  // CRLF line ends, and blank lines after the last row, are fine.
  EXPECT_EQ(LoadMesh(write("crlf.ply", "ply\r\nformat ascii 1.0\r\n" + tri_header +
                                           "end_header\r\n0 0 0\r\n1 0 0\r\n0 1 0\r\n3 0 1 "
                                           "2\r\n\n\n"))
                .triangles.size(),
            1u);
  VISGRASP_EXPECT_THROW_MESSAGE(
      LoadMesh(write("huge.ply", "ply\nformat ascii 1.0\nelement vertex 1e12\nend_header\n")),
      "huge.ply: element vertex = 1e12: must be a whole number");
  // Binary: 3 vertices of 12 bytes and a face of 1 + 12 bytes are 49 bytes; 40 are given.
  std::string binary = "ply\nformat binary_little_endian 1.0\n" + tri_header + "end_header\n";
  std::string cut(40, '\0');
  cut[36] = 3;  // a triangle, of whose 12 bytes 3 are given
  VISGRASP_EXPECT_THROW_MESSAGE(LoadMesh(write("short_bin.ply", binary + cut)),
                                "short_bin.ply: element face = 1: declared, but the data end");
  VISGRASP_EXPECT_THROW_MESSAGE(LoadMesh(write("empty_face.ply", binary + std::string(49, '\0'))),
                                "empty_face.ply: face 0 = 0 corners: a face needs at least 3");
  std::string list(49, '\0');
  list[36] = static_cast<char>(200);  // a face of 200 corners in 12 bytes
  VISGRASP_EXPECT_THROW_MESSAGE(LoadMesh(write("long_list.ply", binary + list)),
                                "long_list.ply: element face = 1: declared, but the data end");
  VISGRASP_EXPECT_THROW_MESSAGE(
      LoadMesh(write("index.ply", "ply\nformat ascii 1.0\n" + tri_header +
                                      "end_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 9\n")),
      "index.ply: face 0 index = 9: must be a whole number below the vertex count 3");
  VISGRASP_EXPECT_THROW_MESSAGE(LoadMesh(write("counts.off", "OFF\n5 1 0\n" + body)),
                                "counts.off: vertex and face counts = 5 1: declared, but the file "
                                "has 4 vertex and face lines");
  VISGRASP_EXPECT_THROW_MESSAGE(
      LoadMesh(write("index.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n")),
      "index.off: face 0 index = 3: must be below the vertex count 3");
  VISGRASP_EXPECT_THROW_MESSAGE(
      LoadMesh(write("comma.obj", "v 0,5 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")),
      "comma.obj: line 1 = 0,5: is not a number");
  // An OBJ's material library is never opened (visgrasp drops materials): one naming a folder
  // was "File read error" and leaked assimp's stream (found by fuzz_mesh); a missing one, a
  // device or a real one next to the mesh change nothing.
  const std::string tri = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
  write("real.mtl", "newmtl m\nKd 1 0 0\n");
  for (const char* lib : {"./", "/", "/dev/zero", "missing.mtl", "real.mtl"})
    EXPECT_EQ(LoadMesh(write("lib.obj", std::string("mtllib ") + lib + "\nusemtl m\n" + tri))
                  .triangles.size(),
              1u)
        << lib;
  // A statement visgrasp does not know is read past, one beginning with f too (assimp read
  // "fo 1 2 44" as a face, and leaked a mesh on its index naming no vertex: fuzz_mesh).
  EXPECT_EQ(LoadMesh(write("fo.obj", tri + "fo 1 2 44\nf(1 2 3\nvp 0.5\n")).triangles.size(), 1u);
  VISGRASP_EXPECT_THROW_MESSAGE(LoadMesh(write("points.obj", tri + "o b\np 9\n")),
                                "points.obj: line 6 = 9: must name one of the 3 vertices");
  VISGRASP_EXPECT_THROW_MESSAGE(LoadMesh(write("line.obj", tri + "o b\nl 1\n")),
                                "line.obj: line 6 = 1 vertices: a line needs at least 2");
  EXPECT_EQ(LoadMesh(write("lines.obj", tri + "l 1 2 3\np 1\n")).triangles.size(), 1u);
  VISGRASP_EXPECT_THROW_MESSAGE(
      LoadMesh(write("index.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\n")),
      "index.obj: line 4 = 7: must name one of the 3 vertices");
}

// A solid L-shaped prism [L] x [0, 1], L = (0,0) (2,0) (2,1) (1,1) (1,2) (0,2): area 3, so
// volume 3, and surface 2 x 3 + the perimeter 8 x 1 = 14. Its caps are concave hexagons, its
// sides quads: polygons as modellers write them. The caps begin at (2,0), whose fan crosses the
// reflex corner (1,1), so that only a triangulation in the polygon's plane gives the area back.
struct Polygonal {
  std::vector<Eigen::Vector3d> vertices;
  std::vector<std::vector<int>> faces;
};
Polygonal LPrism() {
  const double l[6][2] = {{2, 0}, {2, 1}, {1, 1}, {1, 2}, {0, 2}, {0, 0}};
  Polygonal p;
  for (int z = 0; z < 2; ++z)
    for (const auto& c : l) p.vertices.emplace_back(c[0], c[1], z);
  p.faces.push_back({5, 4, 3, 2, 1, 0});    // the bottom, seen from below
  p.faces.push_back({6, 7, 8, 9, 10, 11});  // the top
  for (int k = 0; k < 6; ++k) p.faces.push_back({k, (k + 1) % 6, (k + 1) % 6 + 6, k + 6});
  return p;
}
Polygonal FromTriangles(const TriangleMesh& m) {
  Polygonal p{m.vertices, {}};
  for (const auto& t : m.triangles) p.faces.push_back({t[0], t[1], t[2]});
  return p;
}

// PLY in each encoding; a binary one with float coordinates and int indices.
void WritePlyAs(const std::string& path, const Polygonal& m, const std::string& format) {
  std::ofstream f(path, std::ios::binary);
  f << "ply\nformat " << format << " 1.0\nelement vertex " << m.vertices.size()
    << "\nproperty float x\nproperty float y\nproperty float z\nelement face " << m.faces.size()
    << "\nproperty list uchar int vertex_indices\nend_header\n";
  const bool big = format == "binary_big_endian";
  auto put = [&](const void* p, size_t n) {
    const char* c = static_cast<const char*>(p);
    for (size_t k = 0; k < n; ++k) f.put(c[big ? n - 1 - k : k]);
  };
  for (const auto& v : m.vertices) {
    if (format == "ascii") {
      f << v.x() << ' ' << v.y() << ' ' << v.z() << '\n';
      continue;
    }
    for (int k = 0; k < 3; ++k) {
      const float x = static_cast<float>(v[k]);
      put(&x, 4);
    }
  }
  for (const auto& face : m.faces) {
    if (format == "ascii") {
      f << face.size();
      for (const int i : face) f << ' ' << i;
      f << '\n';
      continue;
    }
    const auto n = static_cast<unsigned char>(face.size());
    put(&n, 1);
    for (const int i : face) put(&i, 4);
  }
}
void WriteOff(const std::string& path, const Polygonal& m) {
  std::ofstream f(path);
  f << "OFF\n# a comment\n" << m.vertices.size() << ' ' << m.faces.size() << " 0\n";
  for (const auto& v : m.vertices) f << v.x() << ' ' << v.y() << ' ' << v.z() << '\n';
  for (const auto& face : m.faces) {
    f << face.size();
    for (const int i : face) f << ' ' << i;
    f << '\n';
  }
}
// Every other face by negative (relative) indices, with texture and normal parts.
void WriteObjPolygons(const std::string& path, const Polygonal& m) {
  std::ofstream f(path);
  f << "o part\nvt 0 0\nvn 0 0 1\n";
  for (const auto& v : m.vertices) f << "v " << v.x() << ' ' << v.y() << ' ' << v.z() << '\n';
  const int n = static_cast<int>(m.vertices.size());
  for (size_t k = 0; k < m.faces.size(); ++k) {
    f << "f";
    for (const int i : m.faces[k]) f << ' ' << (k % 2 ? i - n : i + 1) << "/1/1";
    f << '\n';
  }
}
void WriteStl(const std::string& path, const TriangleMesh& m, bool binary) {
  std::ofstream f(path, std::ios::binary);
  if (!binary) {
    f << "solid box\n";
    for (const auto& t : m.triangles) {
      f << " facet normal 0 0 0\n  outer loop\n";
      for (int k = 0; k < 3; ++k) {
        const auto& v = m.vertices[static_cast<size_t>(t[k])];
        f << "   vertex " << v.x() << ' ' << v.y() << ' ' << v.z() << '\n';
      }
      f << "  endloop\n endfacet\n";
    }
    f << "endsolid box\n";
    return;
  }
  std::string header = "solid, as many binary STL headers begin";
  header.resize(80, ' ');
  f << header;
  const auto n = static_cast<std::uint32_t>(m.triangles.size());
  f.write(reinterpret_cast<const char*>(&n), 4);
  for (const auto& t : m.triangles) {
    float row[12] = {};
    for (int k = 0; k < 3; ++k)
      for (int a = 0; a < 3; ++a)
        row[3 + 3 * k + a] = static_cast<float>(m.vertices[static_cast<size_t>(t[k])][a]);
    f.write(reinterpret_cast<const char*>(row), sizeof row);
    f.write("\0\0", 2);
  }
}

// Two readings of one file describe one solid: the same triangles and vertices in number, the
// same volume, box and (unless `area` is false) area, within `tol` metres (assimp's coordinates
// are 32-bit floats).
void ExpectSameSolid(const TriangleMesh& ours, const TriangleMesh& theirs, double tol, bool area,
                     const std::string& what) {
  EXPECT_EQ(ours.triangles.size(), theirs.triangles.size()) << what;
  EXPECT_EQ(ours.vertices.size(), theirs.vertices.size()) << what;
  const double size = BoundingBox(ours).Size().maxCoeff(), s = SurfaceArea(ours);
  if (area) {
    EXPECT_NEAR(s, SurfaceArea(theirs), 4 * tol * s / size) << what;
  }
  EXPECT_NEAR(Volume(ours), Volume(theirs), 6 * tol * s) << what;
  EXPECT_LE((BoundingBox(ours).min - BoundingBox(theirs).min).lpNorm<Eigen::Infinity>(), tol)
      << what;
  EXPECT_LE((BoundingBox(ours).max - BoundingBox(theirs).max).lpNorm<Eigen::Infinity>(), tol)
      << what;
}

// visgrasp reads PLY (ascii, both binaries), OFF, OBJ and STL (ascii, binary) itself: on
// polygons, concave ones, relative indices and a binary STL whose header begins with "solid",
// each agrees with assimp, which read them before, and gives the solid's exact measures. But
// on the prism's concave caps: assimp 5.2's triangulation folds them (its area is 15, a fan's
// |areas|; its volume, a signed sum, stays 3), ours keeps the triangles inside (14).
TEST(Mesh, OurReadersAgreeWithAssimpOnEveryFormat) {
  const std::string dir = testing::TempDir("mesh_formats");
  const Polygonal prism = LPrism();
  TriangleMesh box = BoxMesh(0.1, 0.2, 0.3);
  const Polygonal box_faces = FromTriangles(box);
  std::vector<std::string> files;
  for (const auto& [name, solid] :
       {std::pair<std::string, const Polygonal*>{"prism", &prism}, {"box", &box_faces}}) {
    for (const std::string format : {"ascii", "binary_little_endian", "binary_big_endian"}) {
      files.push_back(dir + "/" + name + "_" + format + ".ply");
      WritePlyAs(files.back(), *solid, format);
    }
    files.push_back(dir + "/" + name + ".off");
    WriteOff(files.back(), *solid);
    files.push_back(dir + "/" + name + ".obj");
    WriteObjPolygons(files.back(), *solid);
  }
  const TriangleMesh prism_mesh = LoadMesh(dir + "/prism.off");
  for (const bool binary : {false, true}) {
    for (const auto& [name, m] :
         {std::pair<std::string, const TriangleMesh*>{"prism", &prism_mesh}, {"box", &box}}) {
      files.push_back(dir + "/" + name + (binary ? "_binary" : "_ascii") + ".stl");
      WriteStl(files.back(), *m, binary);
    }
  }
  for (const std::string& file : files) {
    SCOPED_TRACE(file);
    const TriangleMesh ours = LoadMesh(file);
    TriangleMesh theirs = detail::LoadWithAssimp(file);
    MergeDuplicateVertices(theirs);
    const bool polygons =
        file.find("prism") != std::string::npos && file.find(".stl") == std::string::npos;
    ExpectSameSolid(ours, theirs, 1e-7, !polygons, file);
    EXPECT_EQ(CountBoundaryOrNonManifoldEdges(ours), 0u);
    const bool is_prism = file.find("prism") != std::string::npos;
    // The prism's coordinates are small integers and the box's floats of 0.1, 0.2, 0.3: both
    // exact to float rounding (6e-8 relative) in every format.
    EXPECT_NEAR(Volume(ours), is_prism ? 3.0 : 0.006, is_prism ? 1e-12 : 1e-8);
    EXPECT_NEAR(SurfaceArea(ours), is_prism ? 14.0 : 0.22, is_prism ? 1e-12 : 3e-8);
    EXPECT_EQ(ours.vertices.size(), is_prism ? 12u : 8u);
    EXPECT_EQ(ours.triangles.size(), is_prism ? 20u : 12u);  // 2 x 4 + 6 x 2
  }
}

// What the readers read besides: PLY coordinates in any order and triangle strips, STL
// laid out freely after the solid's name; an unused vertex is not kept (it would widen the box);
// and what they refuse.
TEST(Mesh, OurReadersReadStripsAnyPropertyOrderAndRefuseBadStl) {
  const std::string dir = testing::TempDir("mesh_more");
  auto write = [&](const std::string& name, const std::string& text) {
    std::ofstream(dir + "/" + name, std::ios::binary) << text;
    return dir + "/" + name;
  };
  const TriangleMesh strip = LoadMesh(
      write("strip.ply",
            "ply\nformat ascii 1.0\nelement vertex 5\nproperty double z\nproperty double y\n"
            "property double x\nelement tristrips 1\nproperty list int int vertex_indices\n"
            "end_header\n0 0 0\n0 0 1\n0 1 0\n0 1 1\n9 9 9\n5 0 1 2 3 -1\n"));
  ASSERT_EQ(strip.triangles.size(), 2u);
  EXPECT_EQ(strip.vertices.size(), 4u);  // the fifth, unused, is dropped
  EXPECT_NEAR(BoundingBox(strip).max.x(), 1, 0);
  EXPECT_NEAR(BoundingBox(strip).max.z(), 0, 0);
  for (const auto& n : strip.vertex_normals) EXPECT_NEAR(n.z(), 1, 1e-15);  // one orientation
  const TriangleMesh line = LoadMesh(
      write("line.stl",
            "solid t\nfacet normal 0 0 1 outer loop vertex 0 0 0 vertex 1 0 0 vertex 0 1 0 "
            "endloop endfacet endsolid t\nsolid u\nendsolid u\n"));
  EXPECT_EQ(line.triangles.size(), 1u);
  VISGRASP_EXPECT_THROW_MESSAGE(
      LoadMesh(write("none.stl", "nonsense\n")),
      "none.stl: solid: neither a binary STL (84 + 50 bytes a triangle, 9 bytes given) nor an "
      "ASCII one (it begins with 'solid')");
  VISGRASP_EXPECT_THROW_MESSAGE(
      LoadMesh(write("comma.stl", "solid\nfacet normal 0 0 1\nouter loop\nvertex 0,5 0 0\n")),
      "comma.stl: line 4 = 0,5: is not a number (a vertex needs 3 coordinates)");
  VISGRASP_EXPECT_THROW_MESSAGE(
      LoadMesh(write("two.stl",
                     "solid\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 "
                     "0 0\nendloop\nendfacet\n")),
      "two.stl: facet 0 = 2 corners: a face needs at least 3");
  VISGRASP_EXPECT_THROW_MESSAGE(
      LoadMesh(write("open.stl", "solid\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\n")),
      "open.stl: facet 0: the file ends inside it");
  VISGRASP_EXPECT_THROW_MESSAGE(
      LoadMesh(write("noxyz.ply",
                     "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n"
                     "end_header\n0\n")),
      "noxyz.ply: element vertex = no x, y and z: the vertex element needs properties x, y and z");
  VISGRASP_EXPECT_THROW_MESSAGE(LoadMesh(write("key.off", "3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n")),
                                "key.off: keyword = 3: an OFF file begins with OFF");
  VISGRASP_EXPECT_THROW_MESSAGE(LoadMesh(write("rel.obj", "v 0 0 0\nv 1 0 0\nf -1 -2 -3\n")),
                                "rel.obj: line 3 = -3: must name one of the 2 vertices before it");
}

TEST(Mesh, EverySharedObjectLoads) {
  VISGRASP_REQUIRE_SHARED("objects");
  int count = 0;
  for (const auto& entry : std::filesystem::directory_iterator(testing::SharedData("objects"))) {
    if (entry.path().extension() != ".obj") continue;
    const TriangleMesh m = LoadMesh(entry.path().string());
    EXPECT_GT(m.triangles.size(), 1000u) << entry.path();
    EXPECT_EQ(m.vertex_normals.size(), m.vertices.size());
    const std::string name = entry.path().stem().string();
    if (name.rfind("ycb_", 0) == 0) {
      // The YCB meshes are watertight and in metres: a closed surface of plausible volume.
      EXPECT_EQ(CountBoundaryOrNonManifoldEdges(m), 0u) << name;
      EXPECT_GT(std::abs(Volume(m)), 1e-5) << name;
      EXPECT_LT(BoundingBox(m).Size().maxCoeff(), 0.3) << name;
    }
    ++count;
  }
  EXPECT_EQ(count, 6);
}

// The shared data's real OBJ files (YCB scans, the teddy, the hands' link meshes, with their
// materials, groups and normals): visgrasp's reader and assimp's describe the same solids.
TEST(Mesh, OurObjReaderAgreesWithAssimpOnTheSharedMeshes) {
  VISGRASP_REQUIRE_SHARED("objects");
  int count = 0;
  for (const char* sub : {"objects", "hands"}) {
    if (!std::filesystem::exists(testing::SharedData(sub))) continue;
    for (const auto& entry :
         std::filesystem::recursive_directory_iterator(testing::SharedData(sub))) {
      if (entry.path().extension() != ".obj") continue;
      const std::string file = entry.path().string();
      const TriangleMesh ours = LoadMesh(file);
      TriangleMesh theirs = detail::LoadWithAssimp(file);
      MergeDuplicateVertices(theirs);
      // 32-bit floats: 6e-8 of the largest coordinate (a hand's link meshes are in metres or
      // millimetres).
      const Box box = BoundingBox(ours);
      const double extent = std::max(box.min.cwiseAbs().maxCoeff(), box.max.cwiseAbs().maxCoeff());
      ExpectSameSolid(ours, theirs, 1.2e-7 * extent, true, file);
      ++count;
    }
  }
  EXPECT_GE(count, 6);
}

TEST(Mesh, MustardBottleHasItsPublishedSize) {
  VISGRASP_REQUIRE_SHARED("objects/ycb_mustard_bottle.obj");
  const TriangleMesh m = LoadMesh(testing::SharedData("objects/ycb_mustard_bottle.obj"));
  Eigen::Vector3d size = BoundingBox(m).Size();
  std::sort(size.data(), size.data() + 3);
  // SOURCES.md: 9.6 x 5.8 x 19.1 cm.
  EXPECT_NEAR(size[0], 0.058, 0.002);
  EXPECT_NEAR(size[1], 0.096, 0.002);
  EXPECT_NEAR(size[2], 0.191, 0.002);
}

}  // namespace
}  // namespace visgrasp::mesh
