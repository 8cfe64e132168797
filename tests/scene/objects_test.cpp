#include "visgrasp/scene/objects.hpp"

#include <gtest/gtest.h>

#include <memory>

#include <algorithm>

#include <cmath>

#include "test_support.hpp"
#include "visgrasp/core/error.hpp"

namespace visgrasp::scene {
namespace {

// Voxel estimate of volume and centre of mass from the inside test (voxel centres).
struct VoxelEstimate {
  double volume = 0;
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
};
VoxelEstimate Voxelise(const Object& obj, double h) {
  const mesh::Box box = mesh::BoundingBox(obj.mesh);
  VoxelEstimate e;
  long n = 0;
  for (double x = box.min.x() + h / 2; x < box.max.x(); x += h)
    for (double y = box.min.y() + h / 2; y < box.max.y(); y += h)
      for (double z = box.min.z() + h / 2; z < box.max.z(); z += h)
        if (obj.Inside({x, y, z})) {
          ++n;
          e.centre += Eigen::Vector3d(x, y, z);
        }
  e.volume = n * h * h * h;
  e.centre /= static_cast<double>(n);
  return e;
}

TEST(Objects, EveryProceduralObjectIsOneClosedSurfaceOnTheTable) {
  for (const std::string& name : ProceduralObjectNames()) {
    const Object obj = MakeProceduralObject(name);
    EXPECT_TRUE(obj.procedural);
    EXPECT_EQ(mesh::CountBoundaryOrNonManifoldEdges(obj.mesh), 0u) << name;
    EXPECT_GT(mesh::Volume(obj.mesh), 0) << name;
    const mesh::Box box = mesh::BoundingBox(obj.mesh);
    EXPECT_NEAR(box.min.z(), 0, 1e-12) << name;
    EXPECT_GT(box.Size().maxCoeff(), 0.05) << name;
    EXPECT_LT(box.Size().maxCoeff(), 0.25) << name;
    // Mesh vertices lie on the implicit surface (the mesher's bisection precision).
    double worst = 0;
    for (const auto& v : obj.mesh.vertices) worst = std::max(worst, std::abs(obj.implicit(v)));
    EXPECT_LT(worst, 1e-5) << name;
    EXPECT_FALSE(DescribeProceduralObject(name).empty());
  }
}

TEST(Objects, RepeatedCallsGiveTheSameMesh) {
  const Object a = MakeProceduralObject("teddy");
  const Object b = MakeProceduralObject("teddy");
  ASSERT_EQ(a.mesh.vertices.size(), b.mesh.vertices.size());
  EXPECT_EQ(a.mesh.triangles, b.mesh.triangles);
  EXPECT_EQ(a.mesh.vertices, b.mesh.vertices);
  // Without the cache, and with another object meshed in between: the same mesh, under any
  // allocator (AddressSanitizer's too). CGAL's handles compare by insertion stamps, not by heap
  // address (mesh/implicit.cpp); with its default bases the second bottle once came out with
  // 2741 vertices instead of 2745 (the teddy 10365 instead of 10222), so results depended on
  // what a process had meshed before.
  const Object c = BuildProceduralObject("bottle", 0);
  BuildProceduralObject("sphere", 0);
  std::vector<std::unique_ptr<double[]>> clutter;  // the heap moved on before the next mesh
  for (int k = 1; k < 200; ++k) clutter.emplace_back(new double[static_cast<size_t>(k) * 37]);
  const Object d = BuildProceduralObject("bottle", 0);
  ASSERT_EQ(c.mesh.vertices.size(), d.mesh.vertices.size());
  EXPECT_EQ(c.mesh.triangles, d.mesh.triangles);
  EXPECT_EQ(c.mesh.vertices, d.mesh.vertices);
}

TEST(Objects, SphereVolumeWithinHalfAPercentOfAnalytic) {
  const Object sphere = MakeProceduralObject("sphere");
  const double r = 0.05;
  const double analytic = 4.0 / 3.0 * M_PI * r * r * r;
  EXPECT_NEAR(mesh::Volume(sphere.mesh) / analytic, 1.0, 0.005);
  EXPECT_LT((mesh::SolidCentreOfMass(sphere.mesh) - Eigen::Vector3d(0, 0, r)).norm(), 1e-4);
}

TEST(Objects, TeddySizeAndUnionCentreOfMassMatchAVoxelEstimate) {
  const Object teddy = MakeProceduralObject("teddy");
  const mesh::Box box = mesh::BoundingBox(teddy.mesh);
  EXPECT_NEAR(box.Size().z(), 0.20, 0.01);  // "about 20 cm tall"
  const VoxelEstimate vox = Voxelise(teddy, 0.001);
  const Eigen::Vector3d com = mesh::SolidCentreOfMass(teddy.mesh);
  EXPECT_LT((com - vox.centre).norm(), 0.002)
      << "mesh " << com.transpose() << " voxels " << vox.centre.transpose();
  // Overlapping parts count once: the mesh of the union and the voxels agree on the volume
  // (a sum over the nine parts would be far larger).
  EXPECT_NEAR(mesh::Volume(teddy.mesh) / vox.volume, 1.0, 0.02);
}

TEST(Objects, SizeRescalesMeshAndImplicitTogether) {
  const Object bottle = MakeProceduralObject("bottle", 0.30);
  const mesh::Box box = mesh::BoundingBox(bottle.mesh);
  EXPECT_NEAR(box.Size().maxCoeff(), 0.30, 1e-12);
  EXPECT_NEAR(box.min.z(), 0, 1e-12);
  EXPECT_TRUE(bottle.Inside({0, 0, 0.1}));
  EXPECT_FALSE(bottle.Inside({0, 0, 0.31}));
  for (size_t i = 0; i < bottle.mesh.vertices.size(); i += 97) {
    EXPECT_LT(std::abs(bottle.implicit(bottle.mesh.vertices[i])), 2e-5);
  }
}

// The generated development set: one object of each of the six kinds is one closed surface on
// the table, a few centimetres to 20 cm, and a name means the same object again.
TEST(Objects, GeneratedObjectsAreClosedSurfacesOnTheTable) {
  for (int n = 0; n < 6; ++n) {
    const std::string name = "gen:" + std::to_string(n);
    ASSERT_TRUE(IsProceduralObjectName(name));
    const Object o = MakeProceduralObject(name);
    EXPECT_EQ(mesh::CountBoundaryOrNonManifoldEdges(o.mesh), 0u) << name;
    const mesh::Box b = mesh::BoundingBox(o.mesh);
    EXPECT_NEAR(b.min.z(), 0.0, 1e-12) << name;
    EXPECT_GT(b.Size().minCoeff(), 0.005) << name;
    EXPECT_LT(b.Size().maxCoeff(), 0.25) << name;
    EXPECT_GT(mesh::Volume(o.mesh), 5e-6) << name;  // 5 cm^3: not a degenerate sliver
    // The mesh and the exact function agree: vertices on the zero level set (to the mesher's
    // facet distance, extent / 2000, and the function's scale).
    double worst = 0;
    for (const auto& v : o.mesh.vertices) worst = std::max(worst, std::abs(o.implicit(v)));
    EXPECT_LT(worst, 0.002) << name;
    EXPECT_EQ(DescribeProceduralObject(name), DescribeProceduralObject(name));
  }
  EXPECT_NE(DescribeProceduralObject("gen:3").find("cup"), std::string::npos);
  EXPECT_NE(DescribeProceduralObject("gen:4").find("mug"), std::string::npos);
  EXPECT_FALSE(IsProceduralObjectName("gen:"));
  EXPECT_FALSE(IsProceduralObjectName("gen:1x"));
}

TEST(Objects, TheDevelopmentSetHasATuningAndAHeldOutHalf) {
  const auto all = DevelopmentSet(40);
  const auto tuning = DevelopmentSet(20, DevelopmentHalf::kTuning);
  const auto held_out = DevelopmentSet(20, DevelopmentHalf::kHeldOut);
  ASSERT_EQ(all.size(), 40u);
  EXPECT_EQ(all.front(), "gen:0");
  // Runs of six: 0-5 tuning, 6-11 held out, 12-17 tuning, ...
  EXPECT_EQ(tuning[5], "gen:5");
  EXPECT_EQ(tuning[6], "gen:12");
  EXPECT_EQ(held_out[0], "gen:6");
  EXPECT_EQ(held_out[6], "gen:18");
  for (const auto& t : tuning)
    EXPECT_EQ(std::find(held_out.begin(), held_out.end(), t), held_out.end()) << t;
  // Each half holds every kind (N mod 6) equally often.
  for (const auto* half : {&tuning, &held_out}) {
    std::vector<int> kinds(6, 0);
    for (size_t k = 0; k < 18; ++k)
      ++kinds[static_cast<size_t>(std::stoi((*half)[k].substr(4)) % 6)];
    for (const int c : kinds) EXPECT_EQ(c, 3);
  }
}

TEST(Objects, UnknownNameAndMissingFileAreErrors) {
  VISGRASP_EXPECT_THROW_MESSAGE(LoadObject("dragon"),
                                "dragon: no such mesh file, nor a procedural object");
  VISGRASP_EXPECT_THROW_MESSAGE(MakeProceduralObject("dragon"),
                                "object = dragon: unknown procedural object");
  VISGRASP_EXPECT_THROW_MESSAGE(LoadObject("teddy", 0, "w"), "up = w: must be one of x, y, z");
}

TEST(Objects, MeshFilesAreRescaledAndPlacedOnTheTable) {
  VISGRASP_REQUIRE_SHARED("objects/teddy.obj");
  // The Bullet teddy is about 42 units tall, y up.
  const Object teddy = LoadObject(testing::SharedData("objects/teddy.obj"), 0.2, "y");
  const mesh::Box box = mesh::BoundingBox(teddy.mesh);
  EXPECT_NEAR(box.Size().maxCoeff(), 0.2, 1e-12);
  EXPECT_NEAR(box.Size().z(), 0.2, 1e-12);  // its tallest side is now up
  EXPECT_NEAR(box.min.z(), 0, 1e-12);
  EXPECT_NEAR(box.Centre().x(), 0, 1e-12);
  const Object mustard = LoadObject(testing::SharedData("objects/ycb_mustard_bottle.obj"));
  EXPECT_NEAR(mesh::BoundingBox(mustard.mesh).Size().z(), 0.191, 0.002);  // metres kept
  EXPECT_TRUE(mustard.Inside(mesh::SolidCentreOfMass(mustard.mesh)));
  EXPECT_FALSE(mustard.Inside({0.3, 0, 0.1}));
}

}  // namespace
}  // namespace visgrasp::scene
