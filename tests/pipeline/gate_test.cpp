// Issue 19's consistency gate: a view set with one wrong silhouette or one wrong camera stops
// after the preshape with "the silhouettes disagree", naming that view; a correct one passes.
#include <gtest/gtest.h>

#include <algorithm>
#include <limits>
#include <opencv2/imgproc.hpp>
#include <utility>
#include <vector>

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
  for (size_t i = 0; i < r.view_support.size(); ++i) {
    if (i != 7) {
      EXPECT_LT(r.view_support[7], r.view_support[i]) << i;
    }
  }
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
// The median distance from each boundary pixel of `a` to the nearest boundary pixel of `b`.
double MedianBoundaryDistance(const core::Image& a, const core::Image& b) {
  auto boundary = [](const core::Image& im) {
    const cv::Mat m(im.height, im.width, CV_8UC1, const_cast<std::uint8_t*>(im.pixels.data()));
    cv::Mat inner;
    cv::erode(m, inner, cv::Mat());
    return cv::Mat(m & ~inner);
  };
  const cv::Mat ea = boundary(a), eb = boundary(b);
  cv::Mat dist;
  cv::distanceTransform(~eb, dist, cv::DIST_L2, cv::DIST_MASK_PRECISE);
  std::vector<float> d;
  for (int v = 0; v < ea.rows; ++v)
    for (int u = 0; u < ea.cols; ++u)
      if (ea.at<std::uint8_t>(v, u)) d.push_back(dist.at<float>(v, u));
  if (d.empty()) return std::numeric_limits<double>::infinity();
  std::nth_element(d.begin(), d.begin() + static_cast<long>(d.size() / 2), d.end());
  return d[d.size() / 2];
}

std::pair<Eigen::Vector3d, Eigen::Vector3d> Box(const RunResult& r) {
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = -lo;
  for (const auto& p : r.reconstruction->surface.positions)
    lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
  return {lo, hi};
}

// Issue 19's real-data acceptance, the dino with the defaults against its recipe (threshold
// 0.19, dilate 10, erode 7). The recipe's boundary lies 3 px outside the object's edge (its net
// dilation); the same threshold closed without it (dilate 7, erode 7) is the recipe's edge.
// Measured: our boundary 0 px (median) from that edge in 15 views and 1 px in one, 2.2-3.2 px
// from the recipe's; every view backed by the others (0.973 at least); the reconstruction's box
// within 1.6 mm of the recipe's on five of its six sides and 5.3 mm on the top (the closing's,
// with the same boundary as ours, is 3.5 mm off there too: the surface's top is not pinned by
// the ring of views); and a grasp the hand reaches.
TEST(Gate, TheMiddleburyDinoWithTheDefaultsMatchesItsRecipe) {
  VISGRASP_REQUIRE_SHARED("views/dinoSparseRing/dinoSR_par.txt");
  const Scene dino = testing::DinoScene();
  const RunResult r = pipeline::Run(dino, RunOptions());
  ASSERT_EQ(r.status, RunStatus::kOk) << r.message;
  RunOptions recipe;
  recipe.last_stage = Stage::kReconstruction;
  testing::UseMiddleburyRecipe(recipe.silhouettes);
  const RunResult q = pipeline::Run(dino, recipe);
  ASSERT_EQ(q.status, RunStatus::kOk) << q.message;
  RunOptions closing = PreshapeOnly();
  testing::UseMiddleburyRecipe(closing.silhouettes);
  closing.silhouettes.dilate_px = closing.silhouettes.erode_px;
  const RunResult c = pipeline::Run(dino, closing);
  ASSERT_EQ(c.status, RunStatus::kOk) << c.message;
  ASSERT_EQ(r.silhouettes.size(), 16u);
  for (size_t i = 0; i < r.silhouettes.size(); ++i) {
    const auto& ours = r.silhouettes[i].mask;
    EXPECT_EQ(r.silhouettes[i].segmentation.method, "auto");
    EXPECT_LE(MedianBoundaryDistance(ours, c.silhouettes[i].mask), 1.0) << i;
    EXPECT_LE(MedianBoundaryDistance(c.silhouettes[i].mask, ours), 1.0) << i;
    EXPECT_NEAR(MedianBoundaryDistance(ours, q.silhouettes[i].mask), 3.0, 1.0) << i;
    EXPECT_NEAR(r.silhouettes[i].area_px, c.silhouettes[i].area_px, 0.03 * c.silhouettes[i].area_px)
        << i;
    EXPECT_GT(r.view_support[i], 0.95) << i;
  }
  const auto [lo, hi] = Box(r);
  const auto [qlo, qhi] = Box(q);
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(lo[k], qlo[k], 0.002) << k;
    EXPECT_NEAR(hi[k], qhi[k], k == 2 ? 0.006 : 0.002) << k;
  }
  ASSERT_TRUE(r.planning && r.planning->hand);
  EXPECT_TRUE(r.planning->hand->reachable);
  ASSERT_TRUE(r.trajectory);
  EXPECT_EQ(r.trajectory->status, traj::TrajectoryStatus::kOk);
}

// The second gate. The dino thresholded at 0.03 takes in the dark cloth behind it in every
// view: the views agree on that volume (the first gate passes, 0.93 at least), but it runs out
// of the frames, and the surface ends with 27 % of its points consistent with the silhouettes
// (measured; good reconstructions give 0.985-1.0 on 13 shipped and generated objects).
TEST(Gate, ABackdropInEveryViewStopsTheRunAfterTheReconstruction) {
  VISGRASP_REQUIRE_SHARED("views/dinoSparseRing/dinoSR_par.txt");
  const Scene dino = testing::DinoScene();
  RunOptions o;
  o.silhouettes.mode = vision::ThresholdMode::kFixed;
  o.silhouettes.threshold = 0.03;
  const RunResult r = pipeline::Run(dino, o);
  ASSERT_EQ(r.status, RunStatus::kSilhouettesDisagree) << r.message;
  EXPECT_EQ(r.ExitCode(), 1);
  for (const double s : r.view_support) EXPECT_GE(s, o.min_view_support);  // the first passed
  ASSERT_TRUE(r.consistent_fraction);
  EXPECT_LT(*r.consistent_fraction, 0.5);
  EXPECT_NE(r.message.find("of the reconstruction's points are consistent"), std::string::npos)
      << r.message;
  EXPECT_NE(r.message.find("outside dinoSR"), std::string::npos) << r.message;
  EXPECT_FALSE(r.trajectory);  // no grasp is presented
  EXPECT_FALSE(r.moveit_grasp);
}

TEST(Gate, AGoodReconstructionPassesTheSecondGate) {
  RunOptions o;
  o.last_stage = Stage::kReconstruction;
  const RunResult r = pipeline::Run(TeddyScene(), o);
  ASSERT_EQ(r.status, RunStatus::kOk) << r.message;
  ASSERT_TRUE(r.consistent_fraction);
  // At equilibrium the points sit on the hull's border, within the accuracy's tolerances.
  EXPECT_GE(*r.consistent_fraction, 0.98);
  o.min_consistent_fraction = 0;
  EXPECT_FALSE(pipeline::Run(TeddyScene(), o).consistent_fraction);  // off
}

}  // namespace
}  // namespace visgrasp::pipeline
