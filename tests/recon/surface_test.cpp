#include "visgrasp/recon/surface.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <random>
#include <thread>

#include "test_support.hpp"
#include "visgrasp/core/error.hpp"
#include "visgrasp/eval/reconstruction.hpp"
#include "visgrasp/scene/cameras.hpp"
#include "visgrasp/scene/objects.hpp"
#include "visgrasp/scene/render.hpp"

namespace visgrasp::recon {
namespace {

struct Scene {
  scene::Object object;
  camera::ViewSet views;
  std::vector<vision::Silhouette> silhouettes;
  PreshapeResult pre;
};

Scene MakeScene(scene::Object obj, int views = 13) {
  Scene s{std::move(obj), {}, {}, {}};
  scene::CameraRigOptions rig;
  rig.views = views;
  s.views = scene::RenderViews(s.object.mesh, scene::MakeEyeInHandCameras(s.object.mesh, rig));
  s.silhouettes = vision::ExtractSilhouettes(s.views);
  s.pre = Preshape(s.views, s.silhouettes);
  return s;
}

ReconstructionResult RunSurface(const Scene& s, const ReconstructionOptions& o = {}) {
  const vision::SilhouetteLookup hull(s.views, s.silhouettes);
  return Reconstruct(s.pre.ellipsoid, s.pre.centroid.point, hull, o);
}

TEST(Grid, FromPointsAndEqualAreaParallels) {
  const Grid g = Grid::FromPoints(1500);
  EXPECT_EQ(g.parallels, 38);
  EXPECT_EQ(g.meridians, 38);
  EXPECT_EQ(g.size(), 1446);
  Ellipsoid e;
  e.centre = {0.01, 0.02, 0.1};
  e.axes = Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitY()).toRotationMatrix();
  e.semi_axes = {0.1, 0.06, 0.04};
  const auto p = GridOnEllipsoid(g, e);
  for (const auto& x : p) EXPECT_NEAR(e.Level(x), 1.0, 1e-12);
  // Poles on the major axis; parallels equally spaced along it (equal-area bands of a sphere).
  EXPECT_LT((p[g.North()] - (e.centre + 0.1 * e.axes.col(0))).norm(), 1e-12);
  for (int j = 0; j < g.parallels; ++j) {
    const double along = e.axes.col(0).dot(p[g.Index(j, 5)] - e.centre) / 0.1;
    EXPECT_NEAR(along, 1.0 - 2.0 * (j + 1) / (g.parallels + 1), 1e-12);
  }
  // Meridians wrap.
  EXPECT_EQ(g.Index(3, -1), g.Index(3, g.meridians - 1));
  EXPECT_EQ(g.Index(3, g.meridians), g.Index(3, 0));
  // The triangulated grid is closed, outward, and its volume that of the ellipsoid (inscribed).
  const mesh::TriangleMesh m = GridMesh(g, p);
  EXPECT_EQ(mesh::CountBoundaryOrNonManifoldEdges(m), 0u);
  const double v = 4.0 / 3.0 * M_PI * 0.1 * 0.06 * 0.04;
  EXPECT_GT(mesh::Volume(m), 0.98 * v);
  EXPECT_LT(mesh::Volume(m), v);
  // Normals point away from the centre.
  const auto n = GridNormals(g, p, e.centre);
  for (size_t i = 0; i < p.size(); ++i) EXPECT_GT(n[i].dot(p[i] - e.centre), 0);
}

TEST(Reconstruction, SphereEndsOnTheVisualHull) {
  const Scene s = MakeScene(scene::MakeProceduralObject("sphere"));
  const ReconstructionResult r = RunSurface(s);
  ASSERT_EQ(r.status, ReconstructionStatus::kConverged) << r.message;
  // Every final point inside every silhouette within 1 px, on the border of one within 1 px
  // (or on the table, which bounds the hull from below).
  const eval::SilhouetteDistances sd(s.views, s.silhouettes);
  int on_table = 0;
  for (const auto& p : r.surface.positions) {
    double worst = -1e9, border = 1e9;
    for (size_t i = 0; i < sd.size(); ++i) {
      const auto d = sd.Signed(i, p);
      ASSERT_TRUE(d.has_value());
      worst = std::max(worst, *d);
      border = std::min(border, std::abs(*d));
    }
    EXPECT_LE(worst, 1.0);
    // Cameras above the table cannot see under the sphere: there the hull is bounded by the
    // table, and points rest on it.
    if (std::abs(p.z()) < 1e-4) {
      ++on_table;
    } else {
      EXPECT_LE(border, 1.0) << p.transpose();
    }
  }
  EXPECT_LT(on_table, static_cast<int>(r.surface.positions.size()) / 10);
  eval::AccuracyOptions ao;
  const auto acc = eval::EvaluateReconstruction(s.views, s.silhouettes, r.surface.positions,
                                                r.Mesh(), &s.object.mesh, ao);
  EXPECT_EQ(acc.consistent_fraction, 1.0);
  EXPECT_LT(acc.to_hull_mean_px, 0.5);
  // The hull of 13 views is a little larger than the sphere: the distance to the true sphere.
  EXPECT_LT(acc.to_truth_mean_mm, 1.5);
}

// The signed distances looked up among the silhouettes' edge pixels are exactly the distance
// maps' values: at the reconstruction's points, far off the object, and under the table; and
// for a view whose silhouette is empty (no edge: the maps).
TEST(Reconstruction, SilhouetteDistancesFromTheEdgeEqualTheDistanceMaps) {
  const Scene s = MakeScene(scene::MakeProceduralObject("sphere"));
  const ReconstructionResult r = RunSurface(s);
  std::vector<vision::Silhouette> sil = s.silhouettes;
  std::fill(sil[3].mask.pixels.begin(), sil[3].mask.pixels.end(), 0);
  const eval::SilhouetteDistances maps(s.views, sil);
  const eval::SilhouetteDistances edge(s.views, sil,
                                       eval::SilhouetteDistances::Lookup::kNearestEdge);
  std::vector<Eigen::Vector3d> points = r.surface.positions;
  points.emplace_back(0.3, 0.1, 0.05);
  points.emplace_back(-0.4, 0.25, 0.0);
  points.emplace_back(0.05, -0.3, -0.02);
  int compared = 0;
  for (const auto& p : points) {
    for (size_t i = 0; i < maps.size(); ++i) {
      const auto a = maps.Signed(i, p), b = edge.Signed(i, p);
      ASSERT_EQ(a.has_value(), b.has_value());
      if (!a) continue;
      EXPECT_EQ(*a, *b) << "view " << i << " at " << p.transpose();
      ++compared;
    }
  }
  EXPECT_GT(compared, static_cast<int>(points.size()) * 10);
}

// The gate's measure counts exactly what the full evaluation counts: on the reconstruction's
// points, on a cloud of points from well inside to well outside the hull (every distance to the
// outline the window test must settle), with one view's silhouette shifted (points outside it),
// at tolerances on both sides of a pixel, and with a view whose silhouette is empty (the full
// evaluation then).
TEST(Reconstruction, SilhouetteConsistencyCountsAsTheFullEvaluation) {
  const Scene s = MakeScene(scene::MakeProceduralObject("teddy"));
  const ReconstructionResult r = RunSurface(s);
  std::vector<Eigen::Vector3d> cloud = r.surface.positions;
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> jitter(-0.012, 0.012);
  for (const auto& p : r.surface.positions)
    cloud.push_back(p + Eigen::Vector3d(jitter(rng), jitter(rng), jitter(rng)));
  cloud.emplace_back(0.3, 0.1, 0.05);
  cloud.emplace_back(5.0, 5.0, 0.05);  // outside every frame
  std::vector<vision::Silhouette> shifted = s.silhouettes;
  {
    core::Image& m = shifted[5].mask;
    std::vector<std::uint8_t> moved(m.pixels.size(), 0);
    for (int v = 0; v < m.height; ++v)
      for (int u = 7; u < m.width; ++u)
        moved[static_cast<size_t>(v) * m.width + u] =
            m.pixels[static_cast<size_t>(v) * m.width + u - 7];
    m.pixels = moved;
  }
  std::vector<vision::Silhouette> empty = s.silhouettes;
  std::fill(empty[2].mask.pixels.begin(), empty[2].mask.pixels.end(), 0);
  int outside_total = 0;
  const std::vector<vision::Silhouette>* kinds[] = {&s.silhouettes, &shifted, &empty};
  for (const auto* sil : kinds) {
    for (const double tol : {0.0, 0.5, 1.0, 1.5, 3.0}) {
      eval::AccuracyOptions o;
      o.inside_tolerance_px = tol;
      o.border_tolerance_px = std::max(tol, 1.5);
      o.carve_hull = false;
      const std::vector<Eigen::Vector3d>* sets[] = {&r.surface.positions, &cloud};
      for (const auto* points : sets) {
        const auto full =
            eval::EvaluateReconstruction(s.views, *sil, *points, mesh::TriangleMesh(), nullptr, o);
        const auto fast = eval::SilhouetteConsistency(s.views, *sil, *points, o);
        EXPECT_EQ(fast.points, full.points);
        EXPECT_EQ(fast.consistent_points, full.consistent_points) << "tolerance " << tol;
        EXPECT_EQ(fast.consistent_fraction, full.consistent_fraction);
        EXPECT_EQ(fast.outside_points, full.outside_points) << "tolerance " << tol;
        EXPECT_EQ(fast.metres_per_pixel, full.metres_per_pixel);
        for (const int k : full.outside_points) outside_total += k;
      }
    }
  }
  // The cloud and the shifted view put points outside (the test sees both answers), and the
  // surface itself is consistent.
  EXPECT_GT(outside_total, 1000);
  EXPECT_GT(
      eval::SilhouetteConsistency(s.views, s.silhouettes, r.surface.positions).consistent_fraction,
      0.95);
}

void ExpectGoodReconstruction(const Scene& s, const std::string& name) {
  const ReconstructionResult r = RunSurface(s);
  EXPECT_EQ(r.status, ReconstructionStatus::kConverged) << name << ": " << r.message;
  const auto acc =
      eval::EvaluateReconstruction(s.views, s.silhouettes, r.surface.positions, r.Mesh(),
                                   s.object.mesh.empty() ? nullptr : &s.object.mesh);
  EXPECT_GE(acc.consistent_fraction, 0.98) << name;
  EXPECT_LE(acc.to_hull_mean_px, 1.5) << name;
}

TEST(Reconstruction, EveryProceduralObjectReachesEquilibriumOnItsHull) {
  for (const std::string name : {"teddy", "bottle", "sphere", "box", "cylinder", "ellipsoid"}) {
    ExpectGoodReconstruction(MakeScene(scene::MakeProceduralObject(name)), name);
  }
}

TEST(Reconstruction, EverySharedMeshReachesEquilibriumOnItsHull) {
  VISGRASP_REQUIRE_SHARED("objects");
  for (const auto& entry : std::filesystem::directory_iterator(testing::SharedData("objects"))) {
    if (entry.path().extension() != ".obj") continue;
    const bool y_up = entry.path().stem() == "teddy";
    ExpectGoodReconstruction(
        MakeScene(scene::LoadObject(entry.path().string(), 0, y_up ? "y" : "z")),
        entry.path().stem().string());
  }
}

TEST(Reconstruction, MiddleburyDinoReachesEquilibrium) {
  VISGRASP_REQUIRE_SHARED("views/dinoSparseRing/dinoSR_par.txt");
  Scene s;
  s.views = camera::ReadViewSet(testing::SharedData("views/dinoSparseRing"));
  vision::SilhouetteOptions so;
  so.mode = vision::ThresholdMode::kFixed;
  so.threshold = 0.19;
  so.open_px = so.close_px = 0;
  so.dilate_px = 10;
  so.erode_px = 7;
  s.silhouettes = vision::ExtractSilhouettes(s.views, so);
  s.pre = Preshape(s.views, s.silhouettes);
  ExpectGoodReconstruction(s, "middlebury dino");
}

TEST(Reconstruction, LiteralModeDivergesOurRuleConverges) {
  const Scene s = MakeScene(scene::MakeProceduralObject("sphere"));
  ReconstructionOptions literal;
  literal.reset_velocity_on_crossing = false;
  literal.max_steps = 3000;
  const ReconstructionResult lit = RunSurface(s, literal);
  const ReconstructionResult ours = RunSurface(s);
  EXPECT_EQ(ours.status, ReconstructionStatus::kConverged);
  EXPECT_EQ(lit.status, ReconstructionStatus::kStepCap);
  // Each crossing sends a literal point out again faster against a force shrunk by epsilon: its
  // excursions beyond the first crossing grow to many centimetres; ours stay at millimetres.
  EXPECT_GT(lit.stats.max_excursion, 0.05) << lit.stats.max_excursion;
  EXPECT_LT(ours.stats.max_excursion, 0.005) << ours.stats.max_excursion;
  EXPECT_GT(lit.stats.max_speed, 100 * std::max(ours.stats.max_speed, 1e-3));
}

TEST(Reconstruction, TorusPointsWithoutHullOnTheirRayAreRedirected) {
  // A flat torus: the centroid is in the hole, outside the hull, so some points' rays never meet
  // the hull. Taken literally they fly through the centroid (a probe: 825 of 1446 at 15 m/s);
  // ours are redirected to the hull, or carried by their neighbours.
  const Scene s = MakeScene(scene::MakeProceduralObject("torus"));
  const ReconstructionResult r = RunSurface(s);
  EXPECT_EQ(r.status, ReconstructionStatus::kConverged) << r.message;
  EXPECT_GT(r.stats.points_redirected, 50);
  EXPECT_LT(r.stats.points_never_inside, r.stats.points_redirected);
  EXPECT_LT(r.stats.max_speed, 0.1);  // nothing flies (the probe saw 15 m/s)
  const mesh::Box box = mesh::BoundingBox(s.object.mesh);
  for (const auto& p : r.surface.positions) {
    EXPECT_LT((p - box.Centre()).norm(), 0.1) << p.transpose();
    EXPECT_GE(p.z(), -1e-6);
  }
}

TEST(Reconstruction, StepCapAndCancellationAreStatuses) {
  const Scene s = MakeScene(scene::MakeProceduralObject("ellipsoid"), 8);
  ReconstructionOptions o;
  o.max_steps = 5;
  const ReconstructionResult capped = RunSurface(s, o);
  EXPECT_EQ(capped.status, ReconstructionStatus::kStepCap);
  EXPECT_EQ(capped.stats.steps, 5);
  EXPECT_NE(capped.message.find("step cap of 5 reached"), std::string::npos) << capped.message;
  const vision::SilhouetteLookup hull(s.views, s.silhouettes);
  const ReconstructionResult cancelled =
      Reconstruct(s.pre.ellipsoid, s.pre.centroid.point, hull, {}, nullptr, false,
                  [](std::string_view, double) { return false; });
  EXPECT_EQ(cancelled.status, ReconstructionStatus::kCancelled);
}

TEST(Reconstruction, DegenerateOptionsAreNamed) {
  auto message = [](ReconstructionOptions o) {
    try {
      o.Validate();
    } catch (const core::Error& e) {
      return std::string(e.what());
    }
    return std::string("valid");
  };
  ReconstructionOptions o;
  o.mass = 0;
  EXPECT_EQ(message(o), "ReconstructionOptions.mass = 0: must be > 0 kg");
  o = {};
  o.dt = -1e-4;
  EXPECT_EQ(message(o), "ReconstructionOptions.dt = -1e-04: must be in (0, 0.01] s");
  o = {};
  o.epsilon = 1;
  EXPECT_EQ(message(o), "ReconstructionOptions.epsilon = 1: must be in (0, 1)");
  o = {};
  o.grid = Grid::FromPoints(10);
  EXPECT_EQ(message(o), "Grid.parallels = 2: must be >= 3 (n_s too small for a grid)");
  // Bounded work: at most a million steps, and points times steps at most 1e9.
  o = {};
  o.max_steps = kMaxSteps + 1;
  EXPECT_EQ(message(o), "ReconstructionOptions.max_steps = 1000001: must be in [1, 1000000]");
  o = {};
  o.grid = Grid::FromPoints(1000 * 1000 + 2);  // 1e6 points
  EXPECT_EQ(o.grid.size(), 1000002);
  o.max_steps = 1000;  // 1e9 point-steps and a little: refused
  EXPECT_NE(message(o).find("ReconstructionOptions.max_steps = 1000: times the 1000002 surface "
                            "points must be at most 1e+09"),
            std::string::npos)
      << message(o);
  o.max_steps = 999;
  EXPECT_EQ(message(o), "valid");
}

TEST(Reconstruction, AnUnstableStepIsRefusedAndAStableOneJustBelowTheBoundSettles) {
  // The semi-implicit step on the spring network is stable iff dt^2 k lambda / m + 2 dt b / m < 4
  // (lambda <= meridians + 4 on our grid); with the velocity reset, half of that is the limit.
  // Just above it Validate refuses; at 90 % of it the surface settles onto the sphere's hull.
  const Scene s = MakeScene(scene::MakeProceduralObject("sphere"));
  ReconstructionOptions o;
  o.grid = Grid::FromPoints(500);
  o.damping = 0;
  const double lambda = o.grid.meridians + 4.0;
  const double k_bound = 2 * o.mass / (o.dt * o.dt * lambda);
  o.stiffness = 1.01 * k_bound;
  try {
    o.Validate();
    ADD_FAILURE() << "k " << o.stiffness << " above the bound " << k_bound << " was accepted";
  } catch (const core::Error& e) {
    EXPECT_EQ(e.field(), "ReconstructionOptions.stiffness");
    EXPECT_NE(std::string(e.what()).find("must be < 2"), std::string::npos) << e.what();
  }
  o.stiffness = 0.9 * k_bound;
  o.damping = 0.05 * o.mass / o.dt;  // 2 dt b / m = 0.1: with 1.8, under 2
  const ReconstructionResult r = RunSurface(s, o);
  EXPECT_EQ(r.status, ReconstructionStatus::kConverged) << r.message;
  for (const auto& p : r.surface.positions) ASSERT_TRUE(p.allFinite());
  EXPECT_LT(r.stats.max_excursion, 0.01) << r.message;  // measured 4 mm (1 cm from 0.6 on)
  // A force whose first step from rest crosses the whole preshape is refused by name.
  ReconstructionOptions f;
  f.force = 1e6;
  try {
    RunSurface(s, f);
    ADD_FAILURE() << "F_a 1e6 was accepted";
  } catch (const core::Error& e) {
    EXPECT_EQ(e.field(), "ReconstructionOptions.force");
  }
}

TEST(ReconstructionThreads, ASecondThreadFollowsTheShrinkingSurface) {
  const Scene s = MakeScene(scene::MakeProceduralObject("bottle"), 8);
  const vision::SilhouetteLookup hull(s.views, s.silhouettes);
  SnapshotBuffer buffer;
  std::atomic<bool> done{false};
  int seen = 0, last_step = -1;
  bool monotonic = true, sizes_ok = true;
  double first_volume = -1, last_volume = -1;
  std::thread reader([&] {
    // Reads until the writer is done, then once more: under load the reader may first run
    // after the reconstruction has finished, and must still see the final snapshot.
    for (bool last = false; !last;) {
      last = done.load();
      auto snap = buffer.Latest();
      if (snap) {
        if (snap->step < last_step) monotonic = false;
        if (snap->step != last_step) ++seen;
        last_step = snap->step;
        sizes_ok = sizes_ok && snap->positions.size() == snap->normals.size() &&
                   static_cast<int>(snap->positions.size()) == snap->grid.size();
        if (first_volume < 0) first_volume = snap->volume_m3;
        last_volume = snap->volume_m3;
      }
      std::this_thread::yield();
    }
  });
  ReconstructionOptions o;
  o.snapshot_every = 5;
  const ReconstructionResult r =
      Reconstruct(s.pre.ellipsoid, s.pre.centroid.point, hull, o, &buffer);
  done = true;
  reader.join();
  EXPECT_TRUE(monotonic);
  EXPECT_TRUE(sizes_ok);
  EXPECT_GE(seen, 1);
  EXPECT_EQ(buffer.Count(), r.stats.steps / 5 + 2);  // initial, every 5 steps, final
  const auto final = buffer.Latest();
  ASSERT_TRUE(final);
  EXPECT_TRUE(final->final);
  EXPECT_EQ(final->step, r.stats.steps);
  // The reader's last look was at the final surface (it reads once more after the writer is
  // done), and the surface shrank from the preshape's ellipsoid. Not the reader's first against
  // its last snapshot: under load its first may come late, near equilibrium, where the surface
  // still breathes by a fraction of a percent.
  EXPECT_EQ(last_step, r.stats.steps);
  EXPECT_EQ(last_volume, final->volume_m3);
  const Eigen::Vector3d& e = s.pre.ellipsoid.semi_axes;
  EXPECT_LT(final->volume_m3, 4.0 / 3.0 * M_PI * e.x() * e.y() * e.z());
  EXPECT_GT(first_volume, 0.0);
  // The snapshot's centre of mass is that of the enclosed volume, near the bottle's.
  EXPECT_LT((final->centre_of_mass - mesh::SolidCentreOfMass(s.object.mesh)).norm(), 0.005);
}

// The every-snapshot hand-over: a slow reader still sees every snapshot, in order, because the
// writer waits for it; Close() releases a writer whose reader has stopped.
TEST(ReconstructionThreads, EverySnapshotHandOverDeliversEachSnapshotInOrder) {
  const Scene s = MakeScene(scene::MakeProceduralObject("sphere"), 8);
  const vision::SilhouetteLookup hull(s.views, s.silhouettes);
  SnapshotBuffer buffer(SnapshotBuffer::Handover::kEverySnapshot);
  std::vector<int> steps;
  bool saw_final = false;
  std::thread reader([&] {
    while (const auto snap = buffer.Next()) {
      steps.push_back(snap->step);
      std::this_thread::sleep_for(std::chrono::milliseconds(2));  // slower than the writer
      if (snap->final) {
        saw_final = true;
        break;
      }
    }
  });
  ReconstructionOptions o;
  o.snapshot_every = 5;
  const ReconstructionResult r =
      Reconstruct(s.pre.ellipsoid, s.pre.centroid.point, hull, o, &buffer);
  buffer.Close();
  reader.join();
  ASSERT_TRUE(saw_final);
  // Initial, every 5 steps, final: all of them, none skipped.
  ASSERT_EQ(static_cast<int>(steps.size()), buffer.Count());
  EXPECT_EQ(buffer.Count(), r.stats.steps / 5 + 2);
  for (size_t k = 0; k + 2 < steps.size(); ++k) EXPECT_EQ(steps[k], static_cast<int>(5 * k));
  EXPECT_EQ(steps.back(), r.stats.steps);

  // The writer waits: a second snapshot is not published until the first has been taken.
  SnapshotBuffer handover(SnapshotBuffer::Handover::kEverySnapshot);
  auto first = std::make_shared<Snapshot>(), second = std::make_shared<Snapshot>();
  second->step = 1;
  handover.Publish(first);
  std::atomic<bool> published{false};
  std::thread writer([&] {
    handover.Publish(second);
    published = true;
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  EXPECT_FALSE(published.load());
  EXPECT_EQ(handover.Next(), first);
  writer.join();
  EXPECT_TRUE(published.load());
  EXPECT_EQ(handover.Next(), second);

  // A reader that stops: Close() lets the writer publish without waiting.
  SnapshotBuffer stopped(SnapshotBuffer::Handover::kEverySnapshot);
  stopped.Publish(std::make_shared<Snapshot>());
  stopped.Close();
  stopped.Publish(std::make_shared<Snapshot>());  // would block forever without Close()
  EXPECT_EQ(stopped.Count(), 2);
  EXPECT_TRUE(stopped.Next());  // both are still there to take, in order
  EXPECT_TRUE(stopped.Next());
  EXPECT_FALSE(stopped.Next());  // then nothing: closed
}

}  // namespace
}  // namespace visgrasp::recon
