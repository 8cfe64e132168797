#include "visgrasp/pipeline/result.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "internal/parallel.hpp"
#include "visgrasp/camera/view_set.hpp"
#include "visgrasp/core/error.hpp"
#include "visgrasp/mesh/mesh.hpp"
#include "visgrasp/pipeline/run.hpp"

namespace visgrasp::pipeline {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// A distance to nothing (no table in the scene: views without a support plane; no other finger
// or no palm to keep clear of) is infinite in the planner: null in result.json, as
// docs/results.md says. A NaN stays a number, for RequireFinite to refuse.
json Unbounded(double d) {
  return d == std::numeric_limits<double>::infinity() ? json(nullptr) : json(d);
}

json Vec(const Eigen::Vector3d& v) { return json::array({v.x(), v.y(), v.z()}); }

json Closing(const grasp::FingerClosing& c) {
  json path = json::array();
  for (const auto& p : c.path) path.push_back(Vec(p));
  return {{"contact_reached", c.contact_reached},
          {"contact_residual_m", c.contact_residual_m},
          {"approach_m", c.approach_m},
          {"overshoot_m", c.overshoot_m},
          {"approach_angle_deg", c.approach_angle_deg},
          {"path", path},
          {"contact_index", c.contact_index},
          {"q_contact",
           std::vector<double>(c.q_contact.data(), c.q_contact.data() + c.q_contact.size())}};
}

// The role -> file name table of a run folder: what WriteRunDirectory writes.
std::map<std::string, std::string> RunFiles(const RunResult& r) {
  std::map<std::string, std::string> files;
  if (r.preshape) {
    files["polyhedron"] = "polyhedron.ply";
    files["ellipsoid"] = "ellipsoid.ply";
  }
  if (!r.overlays.empty()) files["silhouettes"] = "silhouettes/";
  if (r.object) files["object"] = "object.ply";
  if (r.reconstruction) {
    files["reconstruction"] = "reconstruction.ply";
    if (!r.reconstruction->history.empty()) files["snapshots"] = "snapshots/";
  }
  if (r.trajectory && !r.trajectory->points.empty()) {
    files["trajectory"] = "trajectory.json";
    files["trajectory_csv"] = "trajectory.csv";
    files["trajectory_ros2"] = "trajectory_ros2.yaml";
  }
  if (r.moveit_grasp) files["grasp_moveit"] = "grasp_moveit.yaml";
  for (const auto& [name, image] : r.figures) {
    const std::string stem = fs::path(name).stem().string();  // fig_grasp -> figure_grasp
    files["figure" + stem.substr(stem.find('_'))] = name;
  }
  return files;
}

json ResultToJson(const RunResult& r, const std::map<std::string, std::string>& files_written) {
  json j;
  j["format"] = kResultFormat;
  j["status"] = r.StatusLine();
  j["stage"] = ToString(r.stage);
  j["source"] = r.source;
  j["truth_known"] = r.truth_known;
  // The keys of the stages that ran (result.json's contract).
  const RunTimings& t = r.timing;
  json timing = {
      {"silhouettes", t.silhouettes_ms}, {"preshape", t.preshape_ms}, {"total", t.total_ms}};
  if (r.reconstruction) timing["reconstruction"] = t.reconstruction_ms;
  if (r.planning) {
    timing["reconstruction_and_planning_wall"] = t.reconstruction_and_planning_wall_ms;
    timing["planning"] = t.planning_ms;
    timing["planning_search_starts"] = r.planning->search_ms;
  }
  if (r.trajectory) timing["trajectory"] = t.trajectory_ms;
  if (r.reconstruction_accuracy || r.true_grasp) {
    timing["evaluation"] = t.evaluation_ms;
    timing["evaluation_reconstruction"] = t.evaluation_reconstruction_ms;
    if (r.oracle) timing["evaluation_oracle"] = t.evaluation_oracle_ms;
  }
  if (r.physics) timing["physics"] = t.physics_ms;
  j["timing_ms"] = timing;
  json files = json::object();
  for (const auto& [k, v] : files_written) files[k] = v;
  j["files"] = files;
  json sil = json::array();
  for (size_t i = 0; i < r.silhouettes.size(); ++i) {
    const auto& s = r.silhouettes[i];
    sil.push_back({{"view", i < r.view_names.size() ? r.view_names[i] : std::to_string(i)},
                   {"area_px", s.area_px},
                   {"box_px", {s.box.u0, s.box.v0, s.box.u1, s.box.v1}},
                   {"centroid_px", {s.centroid_px.x(), s.centroid_px.y()}},
                   {"touches_border", s.TouchesBorder()},
                   {"border_pixels", s.border_pixels},
                   {"method", s.segmentation.method}});
    if (s.segmentation.method == "auto") {
      sil.back()["initial_px"] = s.segmentation.initial_px;
      sil.back()["rejected_px"] = s.segmentation.rejected_px;
      sil.back()["confidence"] = s.segmentation.support;
    }
    if (i < r.view_support.size()) sil.back()["support"] = r.view_support[i];
  }
  j["silhouettes"] = sil;
  if (!r.view_support.empty()) {
    // The gate: the views, least backed first.
    std::vector<size_t> order(r.view_support.size());
    for (size_t i = 0; i < order.size(); ++i) order[i] = i;
    std::stable_sort(order.begin(), order.end(),
                     [&](size_t a, size_t b) { return r.view_support[a] < r.view_support[b]; });
    json least = json::array();
    for (size_t k = 0; k < order.size() && k < 3; ++k)
      least.push_back({{"view", order[k] < r.view_names.size() ? r.view_names[order[k]]
                                                               : std::to_string(order[k])},
                       {"support", r.view_support[order[k]]}});
    j["consistency"] = {{"min_support", r.options.min_view_support},
                        {"passed", r.view_support[order[0]] >= r.options.min_view_support},
                        {"least_supported", least}};
  }
  if (r.consistent_fraction) {
    // The second gate, after the reconstruction.
    j["consistency"]["reconstruction"] = {
        {"consistent_fraction", *r.consistent_fraction},
        {"min_consistent_fraction", r.options.min_consistent_fraction},
        {"passed", *r.consistent_fraction >= r.options.min_consistent_fraction}};
  }
  json cams = json::array();
  for (size_t i = 0; i < r.cameras.size(); ++i) {
    const camera::Camera& c = r.cameras[i];
    json K = json::array(), d = json::array();
    for (int row = 0; row < 3; ++row)
      for (int col = 0; col < 3; ++col) K.push_back(c.K(row, col));
    for (int k = 0; k < 5; ++k) d.push_back(c.distortion[k]);
    const Eigen::Quaterniond& q = c.T_world_cam.rotation;
    cams.push_back({{"view", i < r.view_names.size() ? r.view_names[i] : std::to_string(i)},
                    {"width", c.width},
                    {"height", c.height},
                    {"K", K},
                    {"distortion", d},
                    {"T_world_cam",
                     {{"translation", Vec(c.T_world_cam.translation)},
                      {"rotation_xyzw", {q.x(), q.y(), q.z(), q.w()}}}}});
  }
  j["cameras"] = cams;
  j["support_plane"] = nullptr;
  if (r.support_plane) {
    const Eigen::Vector4d& sp = *r.support_plane;
    j["support_plane"] = {sp[0], sp[1], sp[2], sp[3]};
  }
  if (r.preshape) {
    const auto& p = *r.preshape;
    json axes = json::array();
    for (int k = 0; k < 3; ++k) axes.push_back(Vec(p.ellipsoid.axes.col(k)));
    json contacts = json::array();
    for (size_t i = 0; i < p.grasp.contacts.size(); ++i) {
      contacts.push_back(
          {{"position", Vec(p.grasp.contacts[i])}, {"normal", Vec(p.grasp.normals[i])}});
    }
    j["preshape"] = {
        {"centroid", Vec(p.centroid.point)},
        {"centroid_residual_m", p.centroid.residual_m},
        {"polyhedron",
         {{"planes", p.half_spaces.rows()},
          {"sides_skipped_at_border", p.half_spaces.sides_skipped},
          {"vertices", p.vertices.size()}}},
        {"ellipsoid",
         {{"centre", Vec(p.ellipsoid.centre)},
          {"axes", axes},
          {"semi_axes_m", Vec(p.ellipsoid.semi_axes)}}},
        {"initial_grasp",
         {{"fingers", p.grasp.contacts.size()},
          {"plane", p.grasp.plane},
          {"plane_normal", Vec(p.grasp.plane_normal)},
          {"plane_choice", p.grasp.reason},
          {"support_clearance_m",
           std::isfinite(p.grasp.clearance_m) ? json(p.grasp.clearance_m) : json(nullptr)},
          {"contacts", contacts}}}};
  }
  if (r.reconstruction) {
    const auto& rec = *r.reconstruction;
    const auto& st = rec.stats;
    j["reconstruction"] = {
        {"points", rec.surface.positions.size()},
        {"grid",
         {{"parallels", rec.surface.grid.parallels}, {"meridians", rec.surface.grid.meridians}}},
        {"steps", st.steps},
        {"converged", rec.status == recon::ReconstructionStatus::kConverged},
        {"status", recon::ToString(rec.status)},
        {"message", rec.message},
        {"mesh", files_written.count("reconstruction") ? files_written.at("reconstruction") : ""},
        {"centre_of_mass", Vec(rec.surface.centre_of_mass)},
        {"volume_m3", rec.surface.volume_m3},
        {"statistics",
         {{"crossings", st.crossings},
          {"max_crossings", st.max_crossings},
          {"points_redirected", st.points_redirected},
          {"points_never_inside", st.points_never_inside},
          {"max_residual_force_n", st.max_residual_force},
          {"max_speed_m_s", st.max_speed},
          {"max_settle_motion_m", st.max_settle_motion},
          {"points_with_unknown_views", st.unknown_tests}}}};
  }
  if (r.reconstruction_accuracy) {
    const auto& a = *r.reconstruction_accuracy;
    json acc = {
        {"consistent_fraction", a.consistent_fraction}, {"consistent_points", a.consistent_points},
        {"mean_outside_px", a.mean_outside_px},         {"max_outside_px", a.max_outside_px},
        {"mean_border_px", a.mean_border_px},           {"metres_per_pixel", a.metres_per_pixel}};
    if (a.hull_voxels > 0) {  // not carved with accuracy.carve_hull = false (--no-dense-hull)
      acc["dense_hull"] = {{"voxel_mm", a.hull_voxel_mm},
                           {"voxels", a.hull_voxels},
                           {"mean_mm", a.to_hull_mean_mm},
                           {"max_mm", a.to_hull_max_mm},
                           {"mean_px", a.to_hull_mean_px}};
    }
    if (a.truth_known) {
      acc["true_surface"] = {
          {"mean_mm", a.to_truth_mean_mm}, {"max_mm", a.to_truth_max_mm}, {"coverage", a.coverage}};
    }
    j["evaluation"]["reconstruction"] = acc;
  }
  if (r.planning) {
    const auto& pl = *r.planning;
    const auto& m = pl.final_plan.metrics;
    json contacts = json::array();
    for (size_t i = 0; i < pl.final_plan.positions.size(); ++i) {
      contacts.push_back({{"position", Vec(pl.final_plan.positions[i])},
                          {"normal", Vec(pl.final_plan.normals[i])}});
    }
    json trace = json::array();
    for (const auto& t : pl.state.trace) {
      json line = json::array();
      for (const auto& p : t) line.push_back(Vec(p));
      trace.push_back(line);
    }
    json g = {{"fingers", pl.final_plan.positions.size()},
              {"converged", pl.final_plan.converged},
              {"contacts", contacts},
              {"equilateral_error_deg", m.equilateral_error_deg},
              {"polygon_area_m2", m.polygon_area_m2},
              {"com_plane_distance_m", m.com_plane_distance_m},
              {"coplanarity_m", m.coplanarity_m},
              {"plane_normal", Vec(m.plane_normal)},
              {"max_projected_force", pl.final_plan.max_force},
              {"iterations_per_snapshot", pl.iterations_per_snapshot},
              {"snapshots_planned", pl.iterations_per_snapshot.size()},
              {"floating_points", trace}};
    g["status"] = grasp::ToString(pl.status);
    g["planner_mode"] = grasp::ToString(r.options.planning.planner.mode);
    g["initial_plane"] = recon::PrincipalPlaneName(pl.initial_plane);
    json attempts = json::array();
    for (size_t k = 0; k < pl.attempts.size(); ++k) {
      const PlanningAttempt& a = pl.attempts[k];
      attempts.push_back({{"initial_plane", recon::PrincipalPlaneName(a.plane)},
                          {"section_offset", a.offset},
                          {"k_n", a.k_n},
                          {"resumed", a.resumed},
                          {"polished", a.polished},
                          {"closed", a.closed},
                          {"fingers", a.fingers},
                          {"status", grasp::ToString(a.status)},
                          {"executable", a.executable},
                          {"hand_shortfall", a.hand_shortfall},
                          {"force_closure_on_reconstruction", a.quality.force_closure},
                          {"epsilon_on_reconstruction", a.quality.epsilon},
                          {"equilateral_error_deg", a.equilateral_error_deg},
                          {"iterations", a.iterations},
                          {"start_plane_normal", Vec(a.plane_normal)},
                          {"start_rotation_deg", a.rotation_rad * 180 / M_PI},
                          {"robust",
                           {{"force_closure", a.robust.force_closure},
                            {"epsilon", a.robust.epsilon},
                            {"marginal", a.robust.marginal()},
                            {"rim_support", a.robust.rim_support},
                            {"value", a.robust.value()},
                            {"mu", a.robust.mu},
                            {"normal_spread_deg", a.robust.normal_spread_deg},
                            {"tangent_segment_m", a.robust.tangent_segment_m}}},
                          {"kept", static_cast<int>(k) == pl.chosen_attempt}});
    }
    g["attempts"] = attempts;
    if (pl.hand) {
      const auto& h = *pl.hand;
      const Eigen::Quaterniond q(h.T_world_palm.linear());
      g["wrist_pose"] = {{"translation", Vec(h.T_world_palm.translation())},
                         {"rotation_xyzw", {q.x(), q.y(), q.z(), q.w()}}};
      json fingers = json::array();
      for (size_t i = 0; i < h.margins.size(); ++i) {
        const auto& m = h.margins[i];
        fingers.push_back(
            {{"finger", h.fingers[i]},
             {"tip_radius_m", i < h.tip_radii.size() ? h.tip_radii[i] : 0.0},
             {"joint_positions", std::vector<double>(h.q[i].data(), h.q[i].data() + h.q[i].size())},
             {"ik_converged", m.ik_converged},
             {"ik_residual_m", m.ik_residual_m},
             {"joint_limit_margin", m.joint},
             {"inverse_condition", m.inverse_condition},
             {"palm_distance_m", Unbounded(m.palm_distance_m)},
             {"finger_distance_m", Unbounded(m.finger_distance_m)},
             {"table_clearance_m", Unbounded(m.table_clearance_m)},
             {"margin", m.margin},
             {"closing", i < h.closing.size() ? Closing(h.closing[i]) : json(nullptr)}});
      }
      json parked = json::array();
      for (const auto& p : h.parked)
        parked.push_back(
            {{"finger", p.finger},
             {"posture", p.posture},
             {"joint_positions", std::vector<double>(p.q.data(), p.q.data() + p.q.size())},
             {"clearance_m", Unbounded(p.clearance_m)},
             {"object_clearance_m", Unbounded(p.object_clearance_m)},
             {"table_clearance_m", Unbounded(p.table_clearance_m)},
             {"palm_distance_m", Unbounded(p.palm_distance_m)},
             {"finger_distance_m", Unbounded(p.finger_distance_m)}});
      // The hand as given (a shipped name, or the URDF's absolute path): visgrasp simulate
      // --hand-model full loads it again.
      std::error_code ec;
      const std::string urdf = fs::is_regular_file(r.options.hand, ec)
                                   ? fs::absolute(r.options.hand, ec).lexically_normal().string()
                                   : r.options.hand;
      g["hand"] = {{"name", h.hand},
                   {"urdf", urdf},
                   {"standoff_m", h.standoff_m},
                   {"fingers", fingers},
                   {"parked", parked},
                   {"min_finger_distance_m", Unbounded(h.min_finger_distance_m)},
                   {"min_palm_distance_m", Unbounded(h.min_palm_distance_m)},
                   {"min_table_clearance_m", Unbounded(h.min_table_clearance_m)},
                   {"reachable", h.reachable},
                   {"within_limits", h.within_limits},
                   {"object_penetration_m", h.object_penetration_m},
                   {"object_penetration_part", h.object_penetration_part},
                   {"collision_free", h.collision_free},
                   {"closes", h.closes},
                   {"shortfall", h.shortfall},
                   {"ik_solves", pl.ik_solves}};
    }
    j["grasp"] = g;
  }
  if (r.true_grasp) {
    const auto& g = *r.true_grasp;
    json contacts = json::array();
    for (size_t i = 0; i < g.positions.size(); ++i)
      contacts.push_back(
          {{"position", Vec(g.positions[i])}, {"normal", Vec(g.normals[i])}, {"hit", g.hit[i]}});
    j["evaluation"]["true_object"] = {{"force_closure", g.quality.force_closure},
                                      {"epsilon", g.quality.epsilon},
                                      {"mu", g.options.mu},
                                      {"cone_edges", g.options.cone_edges},
                                      {"rho_m", g.rho_m},
                                      {"wrench_space", "L1 (convex hull of the edge wrenches)"},
                                      {"centre_of_mass", Vec(g.centre_of_mass)},
                                      {"all_fingers_hit", g.all_hit},
                                      {"contacts", contacts}};
  }
  if (r.oracle) {
    const auto& o = *r.oracle;
    json contacts = json::array();
    for (size_t i = 0; i < o.grasp.positions.size(); ++i)
      contacts.push_back(
          {{"position", Vec(o.grasp.positions[i])}, {"normal", Vec(o.grasp.normals[i])}});
    const double eps = r.true_grasp ? r.true_grasp->quality.epsilon : 0.0;
    const double star = o.grasp.quality.epsilon;
    j["evaluation"]["oracle"] = {
        {"found", o.found},
        {"force_closure", o.grasp.quality.force_closure},
        {"epsilon", star},
        {"epsilon_ratio", star > 0 ? json(eps / star) : json(nullptr)},
        {"family", "equilateral, plane through the true centre of mass, radial closing"},
        {"plane_normal", Vec(o.plane_normal)},
        {"candidates", o.candidates},
        {"contacts", contacts}};
  }
  if (r.physics) j["physics"] = json::parse(PhysicsJson(*r.physics, r.physics_object));
  if (r.trajectory) {
    const auto& t = *r.trajectory;
    json tracking = json::array();
    for (const auto& tr : t.tracking)
      tracking.push_back({{"rms_error_m", tr.rms_error_m},
                          {"max_error_m", tr.max_error_m},
                          {"final_error_m", tr.final_error_m},
                          {"final_to_contact_m", tr.final_to_contact_m},
                          {"approach_angle_deg", tr.approach_angle_deg},
                          {"overshoot_m", tr.overshoot_m}});
    json tj = {{"status", traj::ToString(t.status)},
               {"message", t.message},
               {"max_tracking_error_m", t.max_tracking_error_m},
               {"duration_s", t.duration_s},
               {"approach_start_s", t.approach_start_s},
               {"guarded_close_start_s", t.guarded_close_start_s},
               {"via_points", t.via_points},
               {"skipped_via_points", t.skipped_via_points},
               {"points", t.points.size()},
               {"joint_names", t.joint_names},
               {"fingers", tracking}};
    if (files_written.count("trajectory")) tj["file"] = files_written.at("trajectory");
    if (files_written.count("trajectory_csv")) tj["csv"] = files_written.at("trajectory_csv");
    if (files_written.count("trajectory_ros2")) tj["ros2"] = files_written.at("trajectory_ros2");
    j["trajectory"] = tj;
  }
  return j;
}

void CreateFolder(const fs::path& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) core::ThrowIo(dir.string(), "cannot create folder: " + ec.message());
}

}  // namespace

std::string PhysicsJson(const physics::PhysicsResult& p, const std::string& object) {
  json directions = json::array();
  for (const auto& d : p.directions)
    directions.push_back({{"axis", d.axis},
                          {"translation_m", d.translation_m},
                          {"rotation_deg", d.rotation_deg},
                          {"held", d.held}});
  json j = {{"success", p.success()},
            {"verdict", physics::ToString(p.verdict)},
            {"reason", p.reason},
            {"object", object},
            {"model", physics::ToString(p.model)},
            {"mu", p.mu},
            {"mass_kg", p.mass_kg},
            {"directions", directions},
            {"initial_penetration_m", p.initial_penetration_m},
            {"squeeze_translation_m", p.squeeze_translation_m},
            {"squeeze", p.squeeze},
            {"hulls", p.hulls},
            {"hull_mean_distance_m", p.hull_mean_distance_m},
            {"sim_time_ms", p.sim_time_ms},
            {"decomposition_ms", p.decomposition_ms}};
  if (p.model == physics::HandModelKind::kFingertips) j["tip_radii_m"] = p.tip_radii_m;
  j["shake"] = p.shake ? json{{"held", p.shake->held},
                              {"translation_m", p.shake->translation_m},
                              {"rotation_deg", p.shake->rotation_deg},
                              {"failed_in", p.shake->failed_in}}
                       : json(nullptr);
  if (p.model == physics::HandModelKind::kFull) {
    j["touched"] = p.touched_links;
    j["unused_fingers"] = p.unused_fingers;
  }
  return j.dump();
}

namespace {

// No NaN or infinity ever reaches result.json (nlohmann writes them as null, which a reader
// takes for "not computed"): a non-finite number here is a bug upstream, named by its path.
void RequireFinite(const json& j, const std::string& path) {
  if (j.is_number_float()) {
    if (!std::isfinite(j.get<double>()))
      throw std::logic_error("result.json " + (path.empty() ? "/" : path) + " = " + j.dump() +
                             " is not a finite number (a bug: please report it)");
  } else if (j.is_object()) {
    for (const auto& [k, v] : j.items()) RequireFinite(v, path + "/" + k);
  } else if (j.is_array()) {
    for (size_t i = 0; i < j.size(); ++i) RequireFinite(j[i], path + "/" + std::to_string(i));
  }
}

json CheckedResultJson(const RunResult& r, const std::map<std::string, std::string>& files) {
  json j = ResultToJson(r, files);
  RequireFinite(j, "");
  return j;
}

}  // namespace

std::string ResultJson(const RunResult& r) {
  return CheckedResultJson(r, RunFiles(r)).dump(2) + "\n";
}

void WriteRunDirectory(const std::string& dir_name, const RunResult& r) {
  const fs::path dir(dir_name);
  CreateFolder(dir);
  const auto files = RunFiles(r);
  if (r.preshape) {
    mesh::WritePly((dir / "polyhedron.ply").string(), recon::ConvexHullMesh(r.preshape->vertices));
    mesh::WritePly((dir / "ellipsoid.ply").string(), r.preshape->ellipsoid.Mesh());
  }
  if (!r.overlays.empty()) {
    CreateFolder(dir / "silhouettes");
    // PNG encoding is most of the writing: two threads (the first failure in order is thrown).
    internal::ParallelFor(r.overlays.size(), 2, [&](size_t i) {
      const std::string name = i < r.view_names.size() ? r.view_names[i] : std::to_string(i);
      core::WriteImage((dir / "silhouettes" / (name + ".png")).string(), r.overlays[i]);
    });
  }
  if (r.object) mesh::WritePly((dir / "object.ply").string(), *r.object);
  if (r.reconstruction) {
    const auto& rec = *r.reconstruction;
    mesh::WritePly((dir / "reconstruction.ply").string(), rec.Mesh());
    if (!rec.history.empty()) {
      CreateFolder(dir / "snapshots");
      for (const auto& s : rec.history) {
        char name[64];
        std::snprintf(name, sizeof name, "step_%05d.ply", s->step);
        mesh::WritePly((dir / "snapshots" / name).string(), recon::GridMesh(s->grid, s->positions));
      }
    }
  }
  if (files.count("trajectory")) {
    traj::WriteTrajectoryJson((dir / "trajectory.json").string(), *r.trajectory);
    traj::WriteTrajectoryCsv((dir / "trajectory.csv").string(), *r.trajectory);
    traj::WriteJointTrajectoryYaml((dir / "trajectory_ros2.yaml").string(), *r.trajectory);
  }
  if (files.count("grasp_moveit"))
    traj::WriteMoveItGraspYaml((dir / "grasp_moveit.yaml").string(), *r.moveit_grasp);
  {
    std::vector<const std::pair<const std::string, core::Image>*> figures;
    for (const auto& f : r.figures) figures.push_back(&f);
    internal::ParallelFor(figures.size(), 2, [&](size_t i) {
      core::WriteImage((dir / figures[i]->first).string(), figures[i]->second);
    });
  }
  // Last: result.json names only files that exist.
  const std::string path = (dir / "result.json").string();
  const json result = CheckedResultJson(r, files);
  std::ofstream f(path);
  if (!f) core::ThrowIo(path, "cannot open for writing");
  f << result.dump(2) << "\n";
  if (!f) core::ThrowIo(path, "write failed");
}

void WriteScene(const std::string& dir, const Scene& scene) {
  camera::WriteViewSet(dir, scene.views);
  if (scene.truth) mesh::WritePly((fs::path(dir) / "object.ply").string(), scene.truth->mesh);
}

}  // namespace visgrasp::pipeline
