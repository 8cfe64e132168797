#include "report.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>

#include "visgrasp/mesh/mesh.hpp"

namespace visgrasp::cli {
namespace {

void PrintPreshape(const std::string& dir, const pipeline::RunResult& r) {
  const auto& pre = *r.preshape;
  std::printf("%zu views, centroid (%.4f, %.4f, %.4f) m, residual %.2f mm\n", r.view_names.size(),
              pre.centroid.point.x(), pre.centroid.point.y(), pre.centroid.point.z(),
              1e3 * pre.centroid.residual_m);
  std::printf("polyhedron: %zu planes (%d box sides on the border skipped), %zu vertices\n",
              pre.half_spaces.rows(), pre.half_spaces.sides_skipped, pre.vertices.size());
  std::printf("ellipsoid: semi-axes %.1f, %.1f, %.1f mm\n", 1e3 * pre.ellipsoid.semi_axes[0],
              1e3 * pre.ellipsoid.semi_axes[1], 1e3 * pre.ellipsoid.semi_axes[2]);
  std::printf("initial grasp: %zu contacts, plane %s\n", pre.grasp.contacts.size(),
              pre.grasp.reason.c_str());
  std::printf("silhouettes %.2f ms, preshape %.2f ms; wrote %s/result.json\n",
              r.timing.silhouettes_ms, r.timing.preshape_ms, dir.c_str());
}

void PrintReconstruct(const pipeline::RunResult& r) {
  const auto& rec = *r.reconstruction;
  std::printf("reconstruction: %s, %d steps, %zu points, %.2f ms\n", recon::ToString(rec.status),
              rec.stats.steps, rec.surface.positions.size(), r.timing.reconstruction_ms);
  if (r.reconstruction_accuracy) {
    const auto& a = *r.reconstruction_accuracy;
    std::printf("  image-consistent %.1f %% of points", 100 * a.consistent_fraction);
    if (a.hull_voxels > 0) {  // not carved with --no-dense-hull
      std::printf("; dense visual hull %.3f mm mean (%.2f px)", a.to_hull_mean_mm,
                  a.to_hull_mean_px);
    }
    if (a.truth_known)
      std::printf("; true surface %.2f mm mean, %.2f mm max", a.to_truth_mean_mm,
                  a.to_truth_max_mm);
    std::printf("\n");
  }
  if (rec.status != recon::ReconstructionStatus::kConverged) {
    std::fprintf(stderr, "visgrasp: warning: %s\n", rec.message.c_str());
  }
}

void PrintPlan(const pipeline::RunResult& r) {
  const auto& pl = *r.planning;
  const auto& m = pl.final_plan.metrics;
  std::printf(
      "grasp (%s planner): %s after %zu snapshots; equilateral error %.2f deg, centre of mass "
      "%.2f mm from the plane, polygon %.1f cm^2\n",
      grasp::ToString(r.options.planning.planner.mode), grasp::ToString(pl.status),
      pl.iterations_per_snapshot.size(), m.equilateral_error_deg, 1e3 * m.com_plane_distance_m,
      1e4 * m.polygon_area_m2);
  if (pl.hand) {
    const auto& h = *pl.hand;
    double worst = 0;
    for (const auto& f : h.margins) worst = std::max(worst, f.ik_residual_m);
    char table[64] = "no table";
    if (std::isfinite(h.min_table_clearance_m)) {
      std::snprintf(table, sizeof table, "links %.1f mm above the table",
                    1e3 * h.min_table_clearance_m);
    }
    char palm[48] = "no palm box";  // a URDF whose palm link has no geometry
    if (std::isfinite(h.min_palm_distance_m))
      std::snprintf(palm, sizeof palm, "palm %.1f mm", 1e3 * h.min_palm_distance_m);
    char object[96] = "clear of the object at the approach";
    if (h.object_penetration_m > 0) {
      // %.2g: a few hundredths of a millimetre are not "0.0 mm" (the check is > 0).
      std::snprintf(object, sizeof object, "%s %.2g mm inside the object at the approach",
                    h.object_penetration_part.c_str(), 1e3 * h.object_penetration_m);
    }
    std::printf(
        "hand %s: %s (worst IK residual %.2f mm), %s, fingers apart %.1f mm, %s, %s, "
        "%s; %d IK solves\n",
        h.hand.c_str(), h.reachable ? "every floating contact reachable" : "NOT reachable",
        1e3 * worst, h.within_limits ? "inside the joint limits" : "OUTSIDE the joint limits",
        1e3 * h.min_finger_distance_m, palm, table, object, pl.ik_solves);
  }
  if (!pl.attempts.empty()) {
    const pipeline::PlanningAttempt& kept = pl.attempts[static_cast<size_t>(pl.chosen_attempt)];
    const eval::QualityOptions& q = r.options.planning.quality;
    std::printf(
        "planner check on the reconstruction (mu %.2f, %d-edge cones): %s (epsilon %.4f), %s; "
        "%zu attempt%s, kept the one from %s%s, section offset %.2f, k_n %.3f%s; robust: %s, "
        "epsilon %.4f with narrowed cones, rim support %.2f\n",
        q.mu, q.cone_edges, kept.quality.force_closure ? "force closure" : "NOT force closure",
        kept.quality.epsilon, kept.executable ? "executable" : "NOT executable", pl.attempts.size(),
        pl.attempts.size() == 1 ? "" : "s", kept.plane >= 0 ? "the plane " : "",
        recon::PrincipalPlaneName(kept.plane), kept.offset, kept.k_n,
        kept.polished  ? " (slid into the hand's reach)"
        : kept.resumed ? " (continued from the first)"
                       : "",
        kept.robust.sure()       ? "sure"
        : kept.robust.marginal() ? "marginal"
                                 : "not sure (a contact on possibly hull-only volume)",
        kept.robust.epsilon, kept.robust.rim_support);
  }
  std::printf(
      "reconstruction + planning: %.1f ms wall (reconstruction %.1f ms, planning %.1f ms)\n",
      r.timing.reconstruction_and_planning_wall_ms, pl.reconstruction_ms, pl.planning_ms);
  if (r.true_grasp) {
    const auto& g = *r.true_grasp;
    std::string hits = "every fingertip meets the surface";
    if (!g.all_hit) {
      hits = "contact";
      for (size_t i = 0; i < g.hit.size(); ++i)
        if (!g.hit[i]) hits.append(" ").append(std::to_string(i));
      hits += " CLOSES ON NOTHING (to the end of its guarded close)";
    }
    std::printf(
        "true object: %s, %s (epsilon %.4f; mu %.2f, %d-edge cones, torque scale 1/rho, rho "
        "%.1f mm, L1 wrench space)\n",
        hits.c_str(), g.quality.force_closure ? "force closure" : "NO force closure",
        g.quality.epsilon, g.options.mu, g.options.cone_edges, 1e3 * g.rho_m);
  }
  if (r.physics) {
    const physics::PhysicsResult& p = *r.physics;
    double worst_mm = 0, worst_deg = 0;
    for (const auto& d : p.directions) {
      worst_mm = std::max(worst_mm, 1e3 * d.translation_m);
      worst_deg = std::max(worst_deg, d.rotation_deg);
    }
    std::printf(
        "physics (%s, %s, mu %.2g, %.3g kg, %d hulls): %s%s%s; worst of the six disturbances "
        "%.1f mm, %.1f deg; %.0f ms\n",
        physics::ToString(p.model), r.physics_object.c_str(), p.mu, p.mass_kg, p.hulls,
        physics::ToString(p.verdict), p.reason.empty() ? "" : ": ", p.reason.c_str(), worst_mm,
        worst_deg, p.sim_time_ms + p.decomposition_ms);
  }
}

void PrintTrajectory(const pipeline::RunResult& r) {
  const auto& t = *r.trajectory;
  if (t.status != traj::TrajectoryStatus::kOk) {
    std::printf("trajectory: %s: %s\n", traj::ToString(t.status), t.message.c_str());
    return;
  }
  double rms = 0, fin = 0, angle = 0, over = std::numeric_limits<double>::infinity();
  for (const auto& tr : t.tracking) {
    rms = std::max(rms, tr.rms_error_m);
    fin = std::max(fin, tr.final_to_contact_m);
    angle = std::max(angle, tr.approach_angle_deg);
    over = std::min(over, tr.overshoot_m);
  }
  std::printf(
      "trajectory: %.2f s (approach from %.2f s, guarded close from %.2f s, at least %.1f mm past "
      "the contacts), %d via points, %zu points; CLIK tracking RMS %.3f mm, max %.3f mm; "
      "fingertips %.3f mm from the contacts, approach %.2f deg off the normal; %.2f ms\n",
      t.duration_s, t.approach_start_s, t.guarded_close_start_s, 1e3 * over, t.via_points,
      t.points.size(), 1e3 * rms, 1e3 * t.max_tracking_error_m, 1e3 * fin, angle,
      r.timing.trajectory_ms);
}

}  // namespace

void PrintViews(const camera::ViewSet& set) {
  std::printf("%zu views from %s\n", set.size(), set.source.c_str());
  if (set.support_plane) {
    const auto& p = *set.support_plane;
    std::printf("support plane: %.6g x + %.6g y + %.6g z + %.6g >= 0\n", p[0], p[1], p[2], p[3]);
  } else {
    std::printf("support plane: none\n");
  }
  std::printf("%-16s %9s %10s %10s %8s %8s %6s %29s %s\n", "name", "size", "fx", "fy", "cx", "cy",
              "dist", "centre (m)", "data");
  for (const auto& v : set.views) {
    const auto& c = v.camera;
    const Eigen::Vector3d o = c.Centre();
    std::string data;
    if (!v.image.empty()) data += "image";
    if (!v.mask.empty()) data += data.empty() ? "mask" : "+mask";
    std::printf("%-16s %4dx%-4d %10.3f %10.3f %8.2f %8.2f %6s %9.4f %9.4f %9.4f %s\n",
                v.name.c_str(), c.width, c.height, c.K(0, 0), c.K(1, 1), c.K(0, 2), c.K(1, 2),
                c.HasDistortion() ? "yes" : "no", o.x(), o.y(), o.z(), data.c_str());
  }
}

void PrintSceneSummary(const std::string& dir, const pipeline::Scene& scene) {
  const scene::Object& object = *scene.truth;
  const mesh::Box box = mesh::BoundingBox(object.mesh);
  std::printf("object %s: %zu triangles, %.1f x %.1f x %.1f cm, volume %.1f cm^3\n",
              object.name.c_str(), object.mesh.triangles.size(), 100 * box.Size().x(),
              100 * box.Size().y(), 100 * box.Size().z(), 1e6 * mesh::Volume(object.mesh));
  std::printf("wrote %zu views (images, masks, views.yaml) and object.ply to %s\n",
              scene.views.size(), dir.c_str());
}

void PrintRun(const std::string& dir, const pipeline::RunResult& r) {
  if (r.preshape) PrintPreshape(dir, r);
  if (r.reconstruction) PrintReconstruct(r);
  if (r.planning) PrintPlan(r);
  if (r.trajectory) PrintTrajectory(r);
}

}  // namespace visgrasp::cli
