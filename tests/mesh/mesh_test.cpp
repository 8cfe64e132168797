#include "visgrasp/mesh/mesh.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "test_support.hpp"
#include "visgrasp/core/error.hpp"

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
    // assimp reads coordinates as float: relative precision 6e-8 of 0.3 m.
    EXPECT_NEAR(Volume(back), 0.006, 1e-8) << ext;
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
      "index.ply: cannot read mesh: Validation failed");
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
  // Assimp reads every line that begins with f, l or p as a face, a line or points: an index
  // on one naming no vertex made it throw after building a mesh, which leaked (fuzz_mesh).
  VISGRASP_EXPECT_THROW_MESSAGE(LoadMesh(write("fo.obj", tri + "fo 1 2 44\n")),
                                "fo.obj: line 5: 'fo': not an OBJ statement, and assimp would "
                                "read it as a face, a line or points (f, l, p)");
  VISGRASP_EXPECT_THROW_MESSAGE(LoadMesh(write("points.obj", tri + "o b\np 9\n")),
                                "points.obj: line 6 = 9: must name one of the 3 vertices");
  VISGRASP_EXPECT_THROW_MESSAGE(LoadMesh(write("line.obj", tri + "o b\nl 1\n")),
                                "line.obj: line 6 = 1 vertices: a line needs at least 2");
  EXPECT_EQ(LoadMesh(write("lines.obj", tri + "l 1 2 3\np 1\n")).triangles.size(), 1u);
  VISGRASP_EXPECT_THROW_MESSAGE(
      LoadMesh(write("index.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\n")),
      "index.obj: line 4 = 7: must name one of the 3 vertices");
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
