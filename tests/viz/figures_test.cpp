#include "visgrasp/viz/figures.hpp"

#include <gtest/gtest.h>

#include "test_support.hpp"

#include "visgrasp/core/error.hpp"
#include "visgrasp/recon/preshape.hpp"
#include "visgrasp/scene/objects.hpp"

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
