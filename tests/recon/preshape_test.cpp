#include "visgrasp/recon/preshape.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <filesystem>

#include "test_support.hpp"
#include "visgrasp/core/error.hpp"
#include "visgrasp/scene/cameras.hpp"
#include "visgrasp/scene/objects.hpp"
#include "visgrasp/scene/render.hpp"

namespace visgrasp::recon {
namespace {

camera::ViewSet Render(const scene::Object& obj, int n, double distance = 0, double jitter = 0.02) {
  scene::CameraRigOptions rig;
  rig.views = n;
  rig.distance = distance;
  rig.jitter = jitter;
  return scene::RenderViews(obj.mesh, scene::MakeEyeInHandCameras(obj.mesh, rig));
}

// Sorts points lexicographically after rounding, so two vertex sets compare as sets.
std::vector<Eigen::Vector3d> Sorted(std::vector<Eigen::Vector3d> v) {
  std::sort(v.begin(), v.end(), [](const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
    for (int k = 0; k < 3; ++k) {
      if (std::abs(a[k] - b[k]) > 1e-7) return a[k] < b[k];
    }
    return false;
  });
  return v;
}

TEST(Preshape, SphereSeenByEightCameras) {
  const scene::Object sphere = scene::MakeProceduralObject("sphere");
  const camera::ViewSet views = Render(sphere, 8, 0.5);
  const auto sil = vision::ExtractSilhouettes(views);
  const PreshapeResult pre = Preshape(views, sil);
  EXPECT_LT((pre.centroid.point - Eigen::Vector3d(0, 0, 0.05)).norm(), 0.0005);
  // 4 planes per view plus the table; none skipped.
  EXPECT_EQ(pre.half_spaces.rows(), 8u * 4 + 1);
  // The polyhedron contains the sphere: every plane is at least r from the centre, outside.
  // The views were rendered from the mesh, inscribed in the true sphere: allow its sagitta.
  const Eigen::Vector3d c(0, 0, 0.05);
  double sagitta = 0;
  for (const auto& t : sphere.mesh.triangles) {
    const Eigen::Vector3d& a = sphere.mesh.vertices[t[0]];
    const Eigen::Vector3d n =
        (sphere.mesh.vertices[t[1]] - a).cross(sphere.mesh.vertices[t[2]] - a).normalized();
    sagitta = std::max(sagitta, 0.05 - std::abs(n.dot(a - c)));
  }
  EXPECT_LT(sagitta, 1e-4);
  for (size_t i = 0; i < pre.half_spaces.rows(); ++i) {
    EXPECT_LE(pre.half_spaces.A.row(i).dot(c) + 0.05, pre.half_spaces.d[i] + sagitta)
        << "plane " << i;
  }
  for (const auto& v : sphere.mesh.vertices) {
    EXPECT_TRUE(((pre.half_spaces.A * v - pre.half_spaces.d).array() <= 0).all());
  }
  // The ellipsoid contains the polyhedron (its vertices; both are convex).
  for (const auto& v : pre.vertices) EXPECT_LT(pre.ellipsoid.Level(v), 1.0 / 1.21 + 1e-9);
  // The initial grasp: 3 points on the ellipsoid, 120 degrees apart about its centre.
  ASSERT_EQ(pre.grasp.contacts.size(), 3u);
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(pre.ellipsoid.Level(pre.grasp.contacts[i]), 1.0, 1e-9);
    const Eigen::Vector3d a = pre.grasp.contacts[i] - pre.ellipsoid.centre;
    const Eigen::Vector3d b = pre.grasp.contacts[(i + 1) % 3] - pre.ellipsoid.centre;
    EXPECT_NEAR(std::acos(a.normalized().dot(b.normalized())), 2 * M_PI / 3, 1e-9);
    EXPECT_NEAR(a.dot(pre.grasp.plane_normal), 0, 1e-12);
  }
}

TEST(Preshape, CddlibVerticesEqualTheBruteForceOracle) {
  const scene::Object sphere = scene::MakeProceduralObject("sphere");
  for (int n : {4, 8, 13}) {
    const camera::ViewSet views = Render(sphere, n, 0.5);
    const HalfSpaces h = BoundingHalfSpaces(views, vision::ExtractSilhouettes(views));
    const auto cdd = Sorted(PolyhedronVertices(h));
    const auto oracle = Sorted(PolyhedronVerticesBruteForce(h, 1e-10));
    ASSERT_EQ(cdd.size(), oracle.size()) << n << " views";
    for (size_t i = 0; i < cdd.size(); ++i) EXPECT_LT((cdd[i] - oracle[i]).norm(), 1e-7) << n;
  }
}

TEST(Preshape, BoxEllipsoidAxesFollowTheBoxAxes) {
  // An analytic box 12 x 6 x 3 cm, rotated: its 6 face planes, vertices by cddlib, the
  // pseudo-inertia ellipsoid of the 8 corners.
  const Eigen::Matrix3d R =
      (Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized())).toRotationMatrix();
  const Eigen::Vector3d half(0.06, 0.03, 0.015), centre(0.01, -0.02, 0.1);
  HalfSpaces h;
  h.A.resize(6, 3);
  h.d.resize(6);
  for (int k = 0; k < 3; ++k) {
    h.A.row(2 * k) = R.col(k).transpose();
    h.d[2 * k] = R.col(k).dot(centre) + half[k];
    h.A.row(2 * k + 1) = -R.col(k).transpose();
    h.d[2 * k + 1] = -R.col(k).dot(centre) + half[k];
  }
  const auto vertices = PolyhedronVertices(h);
  ASSERT_EQ(vertices.size(), 8u);
  const Ellipsoid e = FitPseudoInertiaEllipsoid(vertices, centre, 0.1);
  for (int k = 0; k < 3; ++k) {
    const double angle_deg =
        std::acos(std::min(1.0, std::abs(e.axes.col(k).dot(R.col(k))))) * 180 / M_PI;
    EXPECT_LT(angle_deg, 2.0) << "axis " << k;
  }
  // Semi-axes in the box's proportions, the corners just inside before the 10 % margin.
  EXPECT_NEAR(e.semi_axes[0] / e.semi_axes[1], 2.0, 1e-9);
  EXPECT_NEAR(e.semi_axes[1] / e.semi_axes[2], 2.0, 1e-9);
  for (const auto& v : vertices) EXPECT_NEAR(e.Level(v), 1.0 / 1.21, 1e-9);
}

TEST(Preshape, EllipsoidWrapsEveryProceduralObject) {
  for (const std::string& name : scene::ProceduralObjectNames()) {
    const scene::Object obj = scene::MakeProceduralObject(name);
    const camera::ViewSet views = Render(obj, 13);
    const PreshapeResult pre = Preshape(views, vision::ExtractSilhouettes(views));
    double worst = 0;
    for (const auto& v : obj.mesh.vertices) worst = std::max(worst, pre.ellipsoid.Level(v));
    EXPECT_LT(worst, 1.0) << name;
    // The flat torus (2.4 cm tall, its centroid in the hole) leaves no plane with every contact
    // 5 mm above the table: the choice is then reported, not hidden.
    if (name != "torus") {
      EXPECT_TRUE(pre.grasp.above_support) << name << ": " << pre.grasp.reason;
    } else {
      EXPECT_NE(pre.grasp.reason.find("no principal plane"), std::string::npos) << pre.grasp.reason;
    }
  }
}

TEST(Preshape, EllipsoidWrapsEverySharedMesh) {
  VISGRASP_REQUIRE_SHARED("objects");
  for (const auto& entry : std::filesystem::directory_iterator(testing::SharedData("objects"))) {
    if (entry.path().extension() != ".obj") continue;
    const bool y_up = entry.path().stem() == "teddy";
    const scene::Object obj = scene::LoadObject(entry.path().string(), 0, y_up ? "y" : "z");
    const camera::ViewSet views = Render(obj, 13);
    const PreshapeResult pre = Preshape(views, vision::ExtractSilhouettes(views));
    double worst = 0;
    for (const auto& v : obj.mesh.vertices) worst = std::max(worst, pre.ellipsoid.Level(v));
    EXPECT_LT(worst, 1.0) << entry.path();
  }
}

TEST(Preshape, FlatObjectOnTheTableGetsAHorizontalGraspPlane) {
  // A long ellipsoid lying down: the plane perpendicular to its major axis is vertical and cuts
  // the table, so the planner starts in a plane whose contacts stay above the table.
  const scene::Object obj = scene::MakeProceduralObject("ellipsoid", 0.15);
  const camera::ViewSet views = Render(obj, 13);
  PreshapeOptions o;
  o.fingers = 4;
  const PreshapeResult pre = Preshape(views, vision::ExtractSilhouettes(views), o);
  EXPECT_TRUE(pre.grasp.above_support) << pre.grasp.reason;
  for (const auto& p : pre.grasp.contacts) EXPECT_GE(p.z(), 0.01) << pre.grasp.reason;
}

TEST(Preshape, ViewsThatDoNotSurroundTheObjectAreUnbounded) {
  const scene::Object sphere = scene::MakeProceduralObject("sphere");
  scene::CameraRigOptions rig;
  rig.views = 3;
  rig.distance = 0.5;
  rig.jitter = 0;
  rig.azimuth_range_deg = 2;  // three nearly identical horizontal views
  rig.elevation_min_deg = rig.elevation_max_deg = 0;
  camera::ViewSet views =
      scene::RenderViews(sphere.mesh, scene::MakeEyeInHandCameras(sphere.mesh, rig));
  views.source = "views.yaml";
  VISGRASP_EXPECT_THROW_MESSAGE(Preshape(views, vision::ExtractSilhouettes(views)),
                                "views.yaml: bounding polyhedron = unbounded");
}

TEST(Preshape, InconsistentCalibrationGivesAnEmptyPolyhedron) {
  const scene::Object sphere = scene::MakeProceduralObject("sphere");
  camera::ViewSet views = Render(sphere, 8, 0.5);
  // One camera's pose is off by 30 cm: its viewing cone misses the others' intersection.
  views.views[3].camera.T_world_cam.translation += Eigen::Vector3d(0.0, 0.0, 0.3);
  views.source = "views.yaml";
  VISGRASP_EXPECT_THROW_MESSAGE(Preshape(views, vision::ExtractSilhouettes(views)),
                                "views.yaml: bounding polyhedron = empty");
}

TEST(Preshape, CamerasAtOnePositionAreNamedAsSuch) {
  // Each camera keeps its orientation and its silhouette, but all stand where the first one
  // does: the cones meet only in that point (before, this was "SilhouetteSupport.box = 0").
  const scene::Object sphere = scene::MakeProceduralObject("sphere");
  camera::ViewSet views = Render(sphere, 8, 0.5);
  const auto sil = vision::ExtractSilhouettes(views);
  for (auto& v : views.views)
    v.camera.T_world_cam.translation = views.views[0].camera.T_world_cam.translation;
  views.source = "views.yaml";
  VISGRASP_EXPECT_THROW_MESSAGE(Preshape(views, sil), "views.yaml: views = 8 cameras at (");
  VISGRASP_EXPECT_THROW_MESSAGE(Preshape(views, sil), "the cameras are at one position");
}

// An offset section: every contact on the ellipsoid, in the plane `offset` semi-axes along
// the plane's axis on the side away from the support, equally spaced in angle about the
// section's centre; offset 0 is the central section.
TEST(Preshape, OffsetSectionsLieOnTheEllipsoidAwayFromTheSupport) {
  Ellipsoid e;
  e.centre = Eigen::Vector3d(0.01, -0.02, 0.08);
  e.axes = Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitX()).toRotationMatrix();
  e.semi_axes = Eigen::Vector3d(0.09, 0.05, 0.03);
  const Eigen::Vector4d table(0, 0, 1, 0);  // z = 0, normal up
  for (int plane = 0; plane < 3; ++plane) {
    const InitialGrasp central = InitialGraspOnPlane(e, 3, plane, table);
    const InitialGrasp zero = InitialGraspOnPlane(e, 3, plane, table, 0.0);
    for (size_t f = 0; f < 3; ++f)
      EXPECT_LT((central.contacts[f] - zero.contacts[f]).norm(), 1e-12);
    Eigen::Vector3d axis = e.axes.col(plane);
    if (axis.z() < 0) axis = -axis;
    for (const double offset : {0.4, 0.7}) {
      const InitialGrasp g = InitialGraspOnPlane(e, 4, plane, table, offset);
      ASSERT_EQ(g.contacts.size(), 4u);
      EXPECT_EQ(g.offset, offset);
      const Eigen::Vector3d c = e.centre + offset * e.semi_axes[plane] * axis;
      for (size_t f = 0; f < 4; ++f) {
        EXPECT_NEAR(e.Level(g.contacts[f]), 1.0, 1e-9) << plane << " " << offset;
        EXPECT_NEAR(axis.dot(g.contacts[f] - c), 0.0, 1e-12);  // in the section's plane
        // Equally spaced: 90 degrees between consecutive directions from the section's centre.
        const Eigen::Vector3d a = (g.contacts[f] - c).normalized();
        const Eigen::Vector3d b = (g.contacts[(f + 1) % 4] - c).normalized();
        EXPECT_NEAR(std::acos(std::clamp(a.dot(b), -1.0, 1.0)), M_PI / 2, 1e-9);
      }
    }
  }
}

TEST(Preshape, BadOptionsAreNamed) {
  PreshapeOptions o;
  o.fingers = 1;
  VISGRASP_EXPECT_THROW_MESSAGE(o.Validate(), "PreshapeOptions.fingers = 1: must be in [2, 8]");
}

TEST(Preshape, ConvexHullOfACubeIsClosed) {
  std::vector<Eigen::Vector3d> pts;
  for (int i = 0; i < 8; ++i) pts.emplace_back(i & 1, (i >> 1) & 1, (i >> 2) & 1);
  pts.emplace_back(0.5, 0.5, 0.5);  // an interior point is dropped
  const mesh::TriangleMesh hull = ConvexHullMesh(pts);
  EXPECT_EQ(hull.vertices.size(), 8u);
  EXPECT_EQ(hull.triangles.size(), 12u);
  EXPECT_NEAR(mesh::Volume(hull), 1.0, 1e-12);
  EXPECT_EQ(mesh::CountBoundaryOrNonManifoldEdges(hull), 0u);
}

}  // namespace
}  // namespace visgrasp::recon
