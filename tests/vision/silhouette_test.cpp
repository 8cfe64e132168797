#include "visgrasp/vision/silhouette.hpp"

#include <gtest/gtest.h>

#include <random>

#include "test_support.hpp"
#include "visgrasp/core/error.hpp"
#include "visgrasp/recon/preshape.hpp"
#include "visgrasp/scene/cameras.hpp"
#include "visgrasp/scene/objects.hpp"
#include "visgrasp/scene/render.hpp"

namespace visgrasp::vision {
namespace {

// A 5 cm sphere about 0.5 m from 8 cameras.
camera::ViewSet SphereViews(int n = 8, double jitter = 0.02) {
  const scene::Object sphere = scene::MakeProceduralObject("sphere");
  scene::CameraRigOptions rig;
  rig.views = n;
  rig.distance = 0.5;
  rig.jitter = jitter;
  return scene::RenderViews(sphere.mesh, scene::MakeEyeInHandCameras(sphere.mesh, rig));
}

TEST(Silhouette, MaskStatisticsAndBorderContact) {
  core::Image mask(20, 10, 1, 0);
  for (int v = 2; v <= 4; ++v)
    for (int u = 0; u <= 5; ++u) mask.at(u, v) = 255;
  const Silhouette s = SilhouetteFromMask(mask);
  EXPECT_EQ(s.area_px, 18);
  EXPECT_EQ(s.box.u0, 0);
  EXPECT_EQ(s.box.u1, 5);
  EXPECT_EQ(s.box.v0, 2);
  EXPECT_EQ(s.box.v1, 4);
  EXPECT_DOUBLE_EQ(s.centroid_px.x(), 2.5);
  EXPECT_DOUBLE_EQ(s.centroid_px.y(), 3.0);
  EXPECT_TRUE(s.touches_left);
  EXPECT_FALSE(s.touches_right || s.touches_top || s.touches_bottom);
  EXPECT_EQ(s.border_pixels, 3);
}

TEST(Silhouette, FromShadedImagesMatchesTheExactMask) {
  const camera::ViewSet views = SphereViews(4);
  SilhouetteOptions from_images;
  from_images.prefer_masks = false;
  for (const auto& v : views.views) {
    const Silhouette s = ExtractSilhouette(v, from_images);
    long both = 0, either = 0;
    for (size_t i = 0; i < s.mask.pixels.size(); ++i) {
      const bool a = s.mask.pixels[i] != 0, b = v.mask.pixels[i] != 0;
      both += a && b;
      either += a || b;
    }
    // Otsu + morphology on a Lambert-shaded sphere: the border may move by a pixel.
    EXPECT_GT(static_cast<double>(both) / either, 0.98) << v.name;
  }
}

TEST(Silhouette, EmptyAndFullMasksAreErrorsNamingTheView) {
  camera::View v = SphereViews(1).views[0];
  v.image = core::Image();
  v.mask_file = "masks/view_000.png";
  std::fill(v.mask.pixels.begin(), v.mask.pixels.end(), 0);
  VISGRASP_EXPECT_THROW_MESSAGE(ExtractSilhouette(v),
                                "masks/view_000.png: view view_000 = 0 pixels: empty "
                                "silhouette: no object found (check the mask or the threshold)");
  std::fill(v.mask.pixels.begin(), v.mask.pixels.end(), 255);
  VISGRASP_EXPECT_THROW_MESSAGE(ExtractSilhouette(v), "covers the whole image");
}

// The silhouettes of a view set are the same for any number of worker threads, and a bad view's
// error is the first bad view's (view 2 before view 5), whichever thread met it first.
TEST(Silhouette, AnyThreadCountGivesTheSameSilhouettesAndTheFirstBadViewsError) {
  camera::ViewSet views = SphereViews(7);
  SilhouetteOptions one;
  one.threads = 1;
  const std::vector<Silhouette> serial = ExtractSilhouettes(views, one);
  for (const int threads : {2, 3, 7, 16}) {
    SilhouetteOptions o;
    o.threads = threads;
    const std::vector<Silhouette> par = ExtractSilhouettes(views, o);
    ASSERT_EQ(par.size(), serial.size());
    for (size_t i = 0; i < par.size(); ++i) {
      EXPECT_EQ(par[i].mask.pixels, serial[i].mask.pixels) << threads << " threads, view " << i;
      EXPECT_EQ(par[i].area_px, serial[i].area_px);
      EXPECT_EQ(par[i].centroid_px, serial[i].centroid_px);
    }
  }
  for (const size_t bad : {5, 2}) {
    views.views[bad].image = core::Image();
    std::fill(views.views[bad].mask.pixels.begin(), views.views[bad].mask.pixels.end(), 0);
  }
  for (const int threads : {1, 2, 3, 7}) {
    SilhouetteOptions o;
    o.threads = threads;
    VISGRASP_EXPECT_THROW_MESSAGE(ExtractSilhouettes(views, o),
                                  "view " + views.views[2].name + " = 0 pixels: empty");
  }
  SilhouetteOptions none;
  none.threads = 0;
  VISGRASP_EXPECT_THROW_MESSAGE(ExtractSilhouettes(views, none), "threads = 0");
}

TEST(Silhouette, CentroidOfASphereTriangulatesWithinHalfAMillimetre) {
  const camera::ViewSet views = SphereViews(8);
  const auto sil = ExtractSilhouettes(views);
  const CentroidResult c = TriangulateCentroid(views, sil);
  // The silhouette centroid of a sphere is not exactly the projection of its centre (perspective
  // moves it outward by ~ (r/d)^2 of the offset), hence a sub-millimetre, not exact, bound.
  EXPECT_LT((c.point - Eigen::Vector3d(0, 0, 0.05)).norm(), 0.0005) << c.point.transpose();
  EXPECT_LT(c.residual_m, 0.0005);
  EXPECT_GT(c.condition, 0.1);
}

TEST(Silhouette, SingleViewCannotTriangulate) {
  camera::ViewSet views = SphereViews(1);
  const auto sil = ExtractSilhouettes(views);
  VISGRASP_EXPECT_THROW_MESSAGE(TriangulateCentroid(views, sil), "views = 1: at least 2 views");
}

TEST(SilhouetteLookup, InsideOutsideAndUnknown) {
  const camera::ViewSet views = SphereViews(8);
  const auto sil = ExtractSilhouettes(views);
  const SilhouetteLookup lookup(views, sil);
  EXPECT_TRUE(lookup.InsideHull({0, 0, 0.05}));
  EXPECT_TRUE(lookup.InsideHull({0.045, 0, 0.05}));
  EXPECT_FALSE(lookup.InsideHull({0.07, 0, 0.05}));
  EXPECT_FALSE(lookup.InsideHull({0, 0, 0.11}));
  // Under the table: outside, because the scene's support plane bounds the hull.
  EXPECT_FALSE(lookup.InsideHull({0, 0, -0.001}));
  const SilhouetteLookup no_table(views, sil, true, false);
  EXPECT_TRUE(no_table.InsideHull({0, 0, -0.001}));  // the cameras cannot see under the sphere
  // Far below: outside some images' frames (unknown there), outside the others' silhouettes.
  int unknown = -1;
  EXPECT_FALSE(no_table.InsideHull({0, 0, -2.0}, &unknown));
  EXPECT_GT(unknown, 0);
  // A point no camera sees (outside every frame) is not evidence of the object: outside, even
  // though every single view counts it as inside.
  const Eigen::Vector3d unseen(0, 0, 50.0);
  int all_unknown = 0;
  EXPECT_FALSE(no_table.InsideHull(unseen, &all_unknown));
  EXPECT_EQ(all_unknown, static_cast<int>(views.size()));
  for (size_t i = 0; i < views.size(); ++i)
    EXPECT_EQ(no_table.Test(i, unseen), Membership::kUnknown);
  // With unknown counted as outside, a point that leaves one frame is outside.
  const SilhouetteLookup strict(views, sil, false, false);
  EXPECT_TRUE(strict.InsideHull({0, 0, 0.05}));
}

// Testing a given view first answers as InsideHull, for any first view (out of range too), on
// points inside, outside, under the table and out of frame, with unknown counted either way; a
// rejected point leaves the view that rejected it.
TEST(SilhouetteLookup, InsideHullFirstAnswersAsInsideHull) {
  const camera::ViewSet views = SphereViews(8);
  const auto sil = ExtractSilhouettes(views);
  const SilhouetteLookup table(views, sil), strict(views, sil, false, false);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> c(-0.09, 0.09);
  int inside = 0, outside = 0;
  for (const SilhouetteLookup* lookup : {&table, &strict}) {
    for (int k = 0; k < 3000; ++k) {
      const Eigen::Vector3d p =
          k == 0 ? Eigen::Vector3d(0, 0, 50.0) : Eigen::Vector3d(c(rng), c(rng), 0.05 + c(rng));
      int first = k % 11 - 1;  // -1 and 8, 9: beyond the views
      const bool want = lookup->InsideHull(p);
      ASSERT_EQ(lookup->InsideHullFirst(p, &first), want) << p.transpose();
      if (want) {
        ++inside;
        continue;
      }
      ++outside;
      if (lookup->unknown_is_inside() && p.z() < 0) continue;  // the table rejected it
      if (k == 0) continue;                                    // no view sees it
      ASSERT_GE(first, 0);
      ASSERT_LT(first, static_cast<int>(views.size()));
      const Membership m = lookup->Test(static_cast<size_t>(first), p);
      EXPECT_TRUE(m == Membership::kOutside ||
                  (m == Membership::kUnknown && !lookup->unknown_is_inside()));
    }
  }
  EXPECT_GT(inside, 500);
  EXPECT_GT(outside, 500);
}

// A view's verdict on a whole box holds for every point in it (boxes of 0.5-20 mm, segments
// too, all over the sphere's outline), and InsideHullGiven with those verdicts answers as
// InsideHull; boxes across the outline are left to the points.
TEST(SilhouetteLookup, TestBoxHoldsForEveryPointInTheBox) {
  const camera::ViewSet views = SphereViews(8);
  const auto sil = ExtractSilhouettes(views);
  SilhouetteLookup lookup(views, sil);
  lookup.BuildBoxTables();
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> c(-0.08, 0.08), size(0.0005, 0.02), t(0, 1);
  int decided = 0, undecided = 0;
  std::vector<Membership> given(lookup.size());
  for (int k = 0; k < 4000; ++k) {
    const Eigen::Vector3d lo(c(rng), c(rng), 0.05 + c(rng));
    Eigen::Vector3d hi = lo + Eigen::Vector3d(size(rng), size(rng), size(rng));
    if (k % 3 == 0) hi.y() = lo.y(), hi.z() = lo.z();  // a segment along x
    for (size_t i = 0; i < lookup.size(); ++i) {
      given[i] = lookup.TestBox(i, lo, hi);
      (given[i] == Membership::kUnknown ? undecided : decided) += 1;
    }
    for (int j = 0; j < 20; ++j) {
      const Eigen::Vector3d p =
          lo + (hi - lo).cwiseProduct(Eigen::Vector3d(t(rng), t(rng), t(rng)));
      for (size_t i = 0; i < lookup.size(); ++i) {
        if (given[i] != Membership::kUnknown) {
          ASSERT_EQ(lookup.Test(i, p), given[i]) << p.transpose();
        }
      }
      ASSERT_EQ(lookup.InsideHullGiven(p, given.data()), lookup.InsideHull(p)) << p.transpose();
    }
  }
  EXPECT_GT(decided, 10000);
  EXPECT_GT(undecided, 1000);
}

TEST(Silhouette, MiddleburyDinoWithItsRecipe) {
  VISGRASP_REQUIRE_SHARED("views/dinoSparseRing/dinoSR_par.txt");
  const camera::ViewSet views = camera::ReadViewSet(testing::SharedData("views/dinoSparseRing"));
  SilhouetteOptions o;  // the README's recipe: threshold 0.19, dilate 10, erode 7
  o.threshold = 0.19;
  o.open_px = 0;
  o.close_px = 0;
  o.dilate_px = 10;
  o.erode_px = 7;
  const auto sil = ExtractSilhouettes(views, o);
  ASSERT_EQ(sil.size(), 16u);
  int touching = 0;
  for (const auto& s : sil) {
    EXPECT_GT(s.area_px, 10000);               // the dino fills a good part of the frame
    EXPECT_LT(s.area_px, 640 * 480 * 6 / 10);  // and leaves background
    touching += s.TouchesBorder() ? 1 : 0;
  }
  EXPECT_GT(touching, 0);  // "the object is partially outside the field of view in some images"
  const recon::PreshapeResult pre = recon::Preshape(views, sil);
  EXPECT_GT(pre.vertices.size(), 8u);  // bounded (an unbounded one throws)
  // The triangulated centroid lies inside the published (tight) bounding box.
  const Eigen::Vector3d lo(-0.061897, -0.018874, -0.057845), hi(0.010897, 0.068227, 0.015495);
  const Eigen::Vector3d c = pre.centroid.point;
  EXPECT_TRUE((c.array() >= lo.array()).all() && (c.array() <= hi.array()).all()) << c.transpose();
  EXPECT_LT(pre.ellipsoid.Level(0.5 * (lo + hi)), 1.0);
}

}  // namespace
}  // namespace visgrasp::vision
