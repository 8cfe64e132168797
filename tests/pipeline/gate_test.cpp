// Issue 19's consistency gate: a view set with one wrong silhouette or one wrong camera stops
// after the preshape with "the silhouettes disagree", naming that view; a correct one passes.
#include <gtest/gtest.h>

#include "test_support.hpp"
#include "visgrasp/pipeline/run.hpp"
#include "visgrasp/pipeline/scene_input.hpp"

namespace visgrasp::pipeline {
namespace {

Scene TeddyScene() {
  SceneSource source;
  source.object = "teddy";
  return LoadScene(source);
}

RunOptions PreshapeOnly() {
  RunOptions o;
  o.last_stage = Stage::kPreshape;
  return o;
}

TEST(Gate, CorrectViewsPassWithEveryViewBacked) {
  const RunResult r = pipeline::Run(TeddyScene(), PreshapeOnly());
  ASSERT_EQ(r.status, RunStatus::kOk) << r.message;
  ASSERT_EQ(r.view_support.size(), 13u);
  // Exact masks of one object from exact cameras: every silhouette pixel's ray meets the other
  // views' hull, up to a voxel's blur at the border.
  for (const double s : r.view_support) EXPECT_GT(s, 0.97);
}

TEST(Gate, OneViewsSilhouetteFromAnotherViewIsNamed) {
  Scene scene = TeddyScene();
  scene.views.views[4].mask = scene.views.views[9].mask;  // a mask filed under the wrong view
  const RunResult r = pipeline::Run(scene, PreshapeOnly());
  ASSERT_EQ(r.status, RunStatus::kSilhouettesDisagree);
  EXPECT_EQ(ExitCode(r.status), 1);
  EXPECT_NE(r.message.find("the silhouettes disagree: the other views back only part of view_004"),
            std::string::npos)
      << r.message;
  // A wrong view carves its neighbours' hull too (views 3 and 5 lose as much support as view
  // 4): the gate names first the view without which the others agree best.
  EXPECT_LT(r.view_support[4], 0.9);
  EXPECT_FALSE(r.reconstruction);  // it stopped before
}

TEST(Gate, OneWrongCameraIsNamed) {
  Scene scene = TeddyScene();
  // View 7's camera turned by 8 degrees about its optical axis's normal (a pose from another
  // calibration): its cone misses much of what the others see.
  camera::Camera& c = scene.views.views[7].camera;
  c.T_world_cam.rotation = c.T_world_cam.rotation *
                           Eigen::Quaterniond(Eigen::AngleAxisd(0.14, Eigen::Vector3d::UnitX()));
  const RunResult r = pipeline::Run(scene, PreshapeOnly());
  ASSERT_EQ(r.status, RunStatus::kSilhouettesDisagree) << r.message;
  EXPECT_NE(r.message.find("part of view_007"), std::string::npos) << r.message;
  for (size_t i = 0; i < r.view_support.size(); ++i)
    if (i != 7) EXPECT_LT(r.view_support[7], r.view_support[i]) << i;
}

TEST(Gate, TheGateCanBeTurnedOff) {
  Scene scene = TeddyScene();
  scene.views.views[4].mask = scene.views.views[9].mask;
  RunOptions o = PreshapeOnly();
  o.min_view_support = 0;
  const RunResult r = pipeline::Run(scene, o);
  EXPECT_NE(r.status, RunStatus::kSilhouettesDisagree);
  EXPECT_TRUE(r.view_support.empty());
}

// The dino with the defaults (automatic segmentation): silhouettes near the Middlebury recipe's
// and every view backed by the others.
TEST(Gate, TheMiddleburyDinoWithTheDefaultsPassesTheGate) {
  VISGRASP_REQUIRE_SHARED("views/dinoSparseRing/dinoSR_par.txt");
  SceneSource source;
  source.views_dir = testing::SharedData("views/dinoSparseRing");
  const Scene dino = LoadScene(source);
  RunResult r = pipeline::Run(dino, PreshapeOnly());
  ASSERT_EQ(r.status, RunStatus::kOk) << r.message;
  RunOptions recipe = PreshapeOnly();
  testing::UseMiddleburyRecipe(recipe.silhouettes);
  const RunResult q = pipeline::Run(dino, recipe);
  ASSERT_EQ(q.status, RunStatus::kOk) << q.message;
  for (size_t i = 0; i < r.silhouettes.size(); ++i) {
    const auto& a = r.silhouettes[i].box;
    const auto& b = q.silhouettes[i].box;
    // The recipe dilates by 10 and erodes by 7: 3 px outside the object's edge; ours is on it.
    EXPECT_NEAR(a.u0, b.u0, 8) << i;
    EXPECT_NEAR(a.u1, b.u1, 8) << i;
    EXPECT_NEAR(a.v0, b.v0, 8) << i;
    EXPECT_NEAR(a.v1, b.v1, 8) << i;
    EXPECT_GT(r.silhouettes[i].area_px, 0.9 * q.silhouettes[i].area_px) << i;
    EXPECT_LE(r.silhouettes[i].area_px, q.silhouettes[i].area_px) << i;
    EXPECT_GT(r.view_support[i], 0.95) << i;
  }
}

}  // namespace
}  // namespace visgrasp::pipeline
