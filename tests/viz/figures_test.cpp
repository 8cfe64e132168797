#include "visgrasp/viz/figures.hpp"

#include <gtest/gtest.h>

#include "test_support.hpp"

#include "visgrasp/core/error.hpp"
#include "visgrasp/hand/kinematics.hpp"
#include "visgrasp/recon/preshape.hpp"
#include "visgrasp/scene/objects.hpp"
#include "visgrasp/viz/hand_mesh.hpp"

namespace visgrasp::viz {
namespace {

using Eigen::Vector3d;

TEST(Figures, TheGraspFigureDrawsTheContactsWhereTheyProject) {
  const scene::Object sphere = scene::MakeProceduralObject("sphere");
  const Vector3d c = mesh::SolidCentreOfMass(sphere.mesh);
  const camera::Camera cam = FigureCamera(c, Vector3d(1, -1, 0.8), 0.06);
  GraspDrawing g;
  for (int i = 0; i < 3; ++i) {
    const double a = 2 * M_PI * i / 3;
    const Vector3d n(std::cos(a), std::sin(a), 0);
    g.contacts.push_back(c + 0.04 * n);
    g.normals.push_back(n);
    g.floating_paths.push_back({c + 0.07 * n, c + 0.06 * n});
  }
  g.centre_of_mass = c;
  g.caption = "test; second line";
  const core::Image img = GraspFigure(cam, sphere.mesh, nullptr, g);
  ASSERT_EQ(img.width, 800);
  ASSERT_EQ(img.height, 600);
  ASSERT_EQ(img.channels, 3);
  // Each contact is a filled red disc of radius 6 px centred on its projection.
  for (const auto& p : g.contacts) {
    Eigen::Vector2d uv;
    ASSERT_TRUE(cam.Project(p, &uv));
    const int u = static_cast<int>(std::lround(uv.x())), v = static_cast<int>(std::lround(uv.y()));
    EXPECT_GT(img.at(u, v, 0), 180);
    EXPECT_LT(img.at(u, v, 1), 80);
    EXPECT_LT(img.at(u, v, 2), 80);
  }
  // The object is framed: its centre projects to the image centre.
  Eigen::Vector2d uv;
  ASSERT_TRUE(cam.Project(c, &uv));
  EXPECT_NEAR(uv.x(), 400, 1e-6);
  EXPECT_NEAR(uv.y(), 300, 1e-6);
}

// The hand's surface: every vertex of a tip sphere's piece lies one tip radius from the finger's
// fingertip point (forward kinematics through PieceFrames); the grasp figure draws it in tan where
// it projects and leaves those pixels alone without it.
TEST(Figures, TheHandSurfaceFollowsTheKinematicsAndTheGraspFigureDrawsIt) {
  const hand::HandModel hand = hand::LoadHandByName("radial3");
  const std::vector<HandPiece> pieces = HandPieces(hand);
  ASSERT_EQ(pieces.size(), 13u);  // the palm, 3 fingers x (3 links + the tip sphere)
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(0.4, Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  T.translation() = Vector3d(0.3, -0.1, 0.2);
  std::vector<Eigen::VectorXd> q;
  for (const auto& f : hand.fingers) q.push_back(0.3 * f.Lower() + 0.7 * f.Upper());
  const std::vector<Eigen::Isometry3d> frames = PieceFrames(hand, pieces, T, q);
  hand::HandData data(hand);
  for (int f = 0; f < static_cast<int>(hand.size()); ++f) {
    const Vector3d tip = T * hand::FingertipPosition(hand, data, f, q[static_cast<size_t>(f)]);
    double nearest = 1e9, farthest = 0;
    for (size_t k = 0; k < pieces.size(); ++k) {
      if (pieces[k].finger != f) continue;
      // The piece whose vertices are closest to the tip point: its sphere.
      double lo = 1e9, hi = 0;
      for (const auto& v : pieces[k].mesh.vertices) {
        const double d = (frames[k] * v - tip).norm();
        lo = std::min(lo, d);
        hi = std::max(hi, d);
      }
      if (hi < farthest || farthest == 0) {
        nearest = lo;
        farthest = hi;
      }
    }
    const double r = hand.fingers[static_cast<size_t>(f)].tip_radius;
    EXPECT_NEAR(nearest, r, 1e-9) << "finger " << f;
    EXPECT_NEAR(farthest, r, 1e-9) << "finger " << f;
  }
  // The figure, the hand beside a sphere.
  const scene::Object sphere = scene::MakeProceduralObject("sphere");
  const Vector3d c = mesh::SolidCentreOfMass(sphere.mesh);
  T = Eigen::Isometry3d::Identity();
  T.translation() = c + Vector3d(0, 0.2, 0.05);
  GraspDrawing g;
  g.centre_of_mass = c;
  g.hand = HandSurface(hand, pieces, T, {});
  const camera::Camera cam = FigureCamera(c + Vector3d(0, 0.1, 0), Vector3d(1, 0, 0.3), 0.2);
  const core::Image with = GraspFigure(cam, sphere.mesh, nullptr, g);
  g.hand = {};
  const core::Image without = GraspFigure(cam, sphere.mesh, nullptr, g);
  const std::vector<Eigen::Isometry3d> placed = PieceFrames(hand, pieces, T, {});
  int tan = 0, checked = 0;
  for (size_t k = 0; k < pieces.size(); ++k) {
    Vector3d centroid = Vector3d::Zero();
    for (const auto& v : pieces[k].mesh.vertices) centroid += v;
    centroid = placed[k] * (centroid / static_cast<double>(pieces[k].mesh.vertices.size()));
    Eigen::Vector2d uv;
    if (!cam.Project(centroid, &uv)) continue;
    const int u = static_cast<int>(std::lround(uv.x())), v = static_cast<int>(std::lround(uv.y()));
    if (u < 0 || v < 0 || u >= cam.width || v >= cam.height) continue;
    ++checked;
    // Half-transparent tan (0.85, 0.65, 0.45) over the background, at the ambient light 0.35 at
    // least: red over blue by 0.6 * 0.35 * 0.4 * 255 = 21 levels or more; without it, background.
    tan += with.at(u, v, 0) > with.at(u, v, 2) + 10 ? 1 : 0;
    EXPECT_EQ(without.at(u, v, 0), 250) << "piece " << k;
  }
  EXPECT_EQ(checked, 13);
  EXPECT_EQ(tan, checked);
}

TEST(Figures, SheetsAndBadInput) {
  std::vector<core::Image> tiles(5, core::Image(64, 48, 1, 200));
  const core::Image sheet = ContactSheet(tiles, 4, 32);
  EXPECT_EQ(sheet.width, 4 * 32);
  EXPECT_EQ(sheet.height, 2 * 24);
  EXPECT_EQ(sheet.at(0, 0, 0), 200);    // a tile
  EXPECT_EQ(sheet.at(40, 30, 0), 255);  // the empty sixth place
  VISGRASP_EXPECT_THROW_MESSAGE(ContactSheet({}), "tiles = 0: a contact sheet needs images");
  const camera::Camera cam = FigureCamera(Vector3d::Zero(), Vector3d::UnitX(), 0.1);
  VISGRASP_EXPECT_THROW_MESSAGE(EvolutionFigure(cam, {}, nullptr), "snapshots = 0");
}

}  // namespace
}  // namespace visgrasp::viz
