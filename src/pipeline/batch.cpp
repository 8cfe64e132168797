// Batches over objects x hands x finger counts (visgrasp eval, and any program that links the
// library): hands loaded once, in order; one scene per object, then the cases, made and run in
// worker threads; one row per case in case order, so the tables do not depend on the number of
// threads.
#include <algorithm>
#include <atomic>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <map>
#include <mutex>
#include <optional>
#include <thread>
#include <vector>

#include "internal/parallel.hpp"
#include "visgrasp/core/error.hpp"
#include "visgrasp/pipeline/run.hpp"

namespace visgrasp::pipeline {
namespace {

namespace fs = std::filesystem;

BatchRow RowOf(const BatchCase& c, const RunResult& r) {
  BatchRow row;
  row.c = c;
  row.status = r.StatusLine();
  row.timing = r.timing;
  if (r.reconstruction) row.reconstruction_steps = r.reconstruction->stats.steps;
  if (r.planning) {
    const auto& m = r.planning->final_plan.metrics;
    row.equilateral_error_deg = m.equilateral_error_deg;
    row.com_plane_distance_m = m.com_plane_distance_m;
    row.polygon_area_m2 = m.polygon_area_m2;
    row.fingers_used = static_cast<int>(r.planning->final_plan.positions.size());
  }
  if (r.true_grasp) {
    row.force_closure = r.true_grasp->quality.force_closure;
    row.epsilon = r.true_grasp->quality.epsilon;
    for (const bool hit : r.true_grasp->hit) row.closes_on_nothing += hit ? 0 : 1;
  }
  if (r.oracle) {
    row.oracle = true;
    row.epsilon_star = r.oracle->grasp.quality.epsilon;
    row.epsilon_ratio = row.epsilon_star > 0 ? row.epsilon / row.epsilon_star : 0.0;
  }
  if (r.physics) {
    row.physics = true;
    row.physics_held = r.physics->success();
    row.physics_verdict = physics::ToString(r.physics->verdict);
    row.physics_model = physics::ToString(r.physics->model);
  }
  row.mu = r.options.planning.quality.mu;
  row.cone_edges = r.options.planning.quality.cone_edges;
  if (r.reconstruction_accuracy) {
    row.hull = r.reconstruction_accuracy->hull_voxels > 0;
    row.hull_mean_px = r.reconstruction_accuracy->to_hull_mean_px;
    row.true_surface_mean_mm = r.reconstruction_accuracy->to_truth_mean_mm;
  }
  return row;
}

std::string Format(const char* format, auto... args) {
  char buf[1024];
  std::snprintf(buf, sizeof buf, format, args...);
  return buf;
}

}  // namespace

std::string BatchCase::Name() const {
  return fs::path(object).filename().string() + "-" + fs::path(hand).stem().string() + "-" +
         std::to_string(fingers);
}

std::vector<BatchRow> RunBatch(const std::vector<BatchCase>& cases, const RunOptions& options,
                               const BatchOptions& batch) {
  options.Validate();
  core::Validator("BatchOptions")
      .Require(batch.threads >= 0, "threads", batch.threads, "must be >= 0 (0: every core)")
      .Throw();
  // Bad input fails before any work: every hand loads, every object exists.
  std::map<std::string, hand::HandModel> hands;
  for (const auto& c : cases) {
    if (!hands.count(c.hand))
      hands.emplace(c.hand, hand::LoadHandByName(c.hand, options.hand_options));
    if (c.fingers < 2) core::ThrowInvalid("", "fingers", std::to_string(c.fingers), "must be >= 2");
  }
  for (const auto& c : cases) {
    if (!scene::IsProceduralObjectName(c.object) && !fs::exists(c.object))
      core::ThrowIo(c.object, "no such procedural object or mesh file");
  }
  const int threads = batch.threads > 0
                          ? batch.threads
                          : std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
  // One scene per object, made in the workers (each is a function of its object and the
  // batch's scene options alone, so the scenes do not depend on the number of threads).
  std::vector<std::string> objects;
  std::map<std::string, size_t> object_index;
  for (const auto& c : cases)
    if (object_index.emplace(c.object, objects.size()).second) objects.push_back(c.object);
  std::vector<std::optional<Scene>> made(objects.size());
  std::vector<std::string> scene_errors(objects.size());
  internal::ParallelFor(objects.size(), threads, [&](size_t i) {
    SceneSource source = batch.scene;
    source.object = objects[i];
    source.views_dir.clear();
    try {
      made[i] = LoadScene(source);
    } catch (const core::Error& e) {
      scene_errors[i] = std::string("error: ") + e.what();
    }
  });
  std::map<std::string, Scene> scenes;
  std::vector<BatchRow> rows(cases.size());
  std::vector<bool> ready(cases.size(), false);
  for (size_t i = 0; i < objects.size(); ++i)
    if (made[i]) scenes.emplace(objects[i], std::move(*made[i]));
  for (size_t k = 0; k < cases.size(); ++k) {
    const size_t i = object_index.at(cases[k].object);
    if (scene_errors[i].empty()) continue;
    rows[k].c = cases[k];
    rows[k].error = true;
    rows[k].status = scene_errors[i];
    ready[k] = true;
  }
  std::mutex lock;
  std::atomic<size_t> next{0};
  std::exception_ptr failure;
  auto work = [&] {
    for (size_t k = next++; k < cases.size(); k = next++) {
      if (ready[k]) continue;
      const BatchCase& c = cases[k];
      if (batch.on_start) {
        std::lock_guard<std::mutex> guard(lock);
        batch.on_start(k, c);
      }
      RunOptions o = options;
      o.hand = c.hand;
      o.preshape.fingers = c.fingers;
      BatchRow row;
      try {
        RunResult r = Run(scenes.at(c.object), &hands.at(c.hand), o);
        row = RowOf(c, r);
        if (batch.on_result) {
          std::lock_guard<std::mutex> guard(lock);
          batch.on_result(k, c, r);
        }
      } catch (const core::Error& e) {
        // One case's bad input (e.g. views that do not surround a flat object) does not stop
        // the batch: it is a row with its reason.
        row.c = c;
        row.error = true;
        row.status = std::string("error: ") + e.what();
      } catch (...) {
        // Anything else is a bug: the first one is rethrown once every worker has stopped.
        std::lock_guard<std::mutex> guard(lock);
        if (!failure) failure = std::current_exception();
        next = cases.size();
        return;
      }
      rows[k] = std::move(row);
    }
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < std::min<int>(threads, static_cast<int>(cases.size())); ++t)
    pool.emplace_back(work);
  work();
  for (auto& t : pool) t.join();
  if (failure) std::rethrow_exception(failure);
  return rows;
}

std::string BatchCsv(const std::vector<BatchRow>& rows) {
  std::string csv =
      "object,hand,fingers,status,reconstruction_steps,reconstruction_ms,plan_wall_ms,"
      "trajectory_ms,equilateral_error_deg,com_plane_distance_mm,polygon_cm2,force_closure,"
      "epsilon,hull_mean_px,true_surface_mean_mm,epsilon_star,epsilon_ratio,closes_on_nothing,"
      "physics,fingers_used\n";
  for (const BatchRow& r : rows) {
    if (r.error) {
      csv += r.c.object + "," + r.c.hand + "," + std::to_string(r.c.fingers) + ",\"" + r.status +
             "\",,,,,,,,0,,,,,,,,\n";
      continue;
    }
    csv += Format(
        "%s,%s,%d,\"%s\",%d,%.1f,%.1f,%.1f,%.2f,%.2f,%.1f,%d,%.4f,%s,%.2f,%s,%s,%d,%s,%d\n",
        r.c.object.c_str(), r.c.hand.c_str(), r.c.fingers, r.status.c_str(), r.reconstruction_steps,
        r.timing.reconstruction_ms, r.timing.reconstruction_and_planning_wall_ms,
        r.timing.trajectory_ms, r.equilateral_error_deg, 1e3 * r.com_plane_distance_m,
        1e4 * r.polygon_area_m2, r.force_closure ? 1 : 0, r.epsilon,
        r.hull ? Format("%.2f", r.hull_mean_px).c_str() : "", r.true_surface_mean_mm,
        r.oracle ? Format("%.4f", r.epsilon_star).c_str() : "",
        r.oracle ? Format("%.3f", r.epsilon_ratio).c_str() : "", r.closes_on_nothing,
        r.physics_verdict.c_str(), r.fingers_used);
  }
  return csv;
}

std::string BatchMarkdown(const std::vector<BatchRow>& rows) {
  bool oracle = false, physics = false;
  for (const BatchRow& r : rows) {
    oracle = oracle || r.oracle;
    physics = physics || r.physics;
  }
  std::string md =
      "| object | hand | n_f | status | steps | reconstruction (ms) | plan wall (ms) | "
      "trajectory (ms) | equilateral (deg) | com to plane (mm) | force closure | epsilon | hull "
      "(px) | true surface (mm) |";
  md += oracle ? " epsilon* | epsilon / epsilon* |" : "";
  md += physics ? " physics |\n" : "\n";
  md += "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|";
  md += oracle ? "---|---|" : "";
  md += physics ? "---|\n" : "\n";
  const std::string empty_oracle = oracle ? " | |" : "";
  const std::string empty_physics = physics ? " |" : "";
  int simulated = 0, held = 0, sure = 0, sure_held = 0;
  std::string model = "fingertip spheres";
  int closures = 0, executable_closures = 0, marginal = 0, half = 0, compared = 0, nothing = 0;
  std::vector<double> ratios;
  double mu = 0;
  int edges = 0;
  for (const BatchRow& r : rows) {
    const std::string object = fs::path(r.c.object).filename().string();
    if (r.error) {
      md += "| " + object + " | " + r.c.hand + " | " + std::to_string(r.c.fingers) + " | " +
            r.status + " | | | | | | | no | | | |" + empty_oracle + empty_physics + "\n";
      if (oracle) ratios.push_back(0.0), ++compared;
      continue;
    }
    closures += r.force_closure;
    executable_closures += r.force_closure && r.status == "ok";
    marginal += r.force_closure && r.epsilon < 0.01;
    nothing += r.closes_on_nothing > 0;
    mu = r.mu;
    edges = r.cone_edges;
    const std::string n_f = r.fingers_used > 0 && r.fingers_used != r.c.fingers
                                ? Format("%d (%d used)", r.c.fingers, r.fingers_used)
                                : std::to_string(r.c.fingers);
    md += Format(
        "| %s | %s | %s | %s | %d | %.1f | %.1f | %.1f | %.2f | %.2f | %s | %.4f | %s | %.2f |",
        object.c_str(), r.c.hand.c_str(), n_f.c_str(), r.status.c_str(), r.reconstruction_steps,
        r.timing.reconstruction_ms, r.timing.reconstruction_and_planning_wall_ms,
        r.timing.trajectory_ms, r.equilateral_error_deg, 1e3 * r.com_plane_distance_m,
        r.force_closure ? "yes" : "no", r.epsilon,
        r.hull ? Format("%.2f", r.hull_mean_px).c_str() : "", r.true_surface_mean_mm);
    if (r.oracle) {
      md += Format(" %.4f | %.2f |", r.epsilon_star, r.epsilon_ratio);
      ratios.push_back(r.epsilon_ratio);
      half += r.epsilon_ratio >= 0.5;
      ++compared;
    } else {
      md += empty_oracle;
    }
    if (r.physics) {
      md += " " + r.physics_verdict + " |";
      ++simulated;
      if (r.physics_model == "full") model = "the whole URDF hand";
      held += r.physics_held;
      const bool firm = r.force_closure && r.epsilon >= 0.02;
      sure += firm;
      sure_held += firm && r.physics_held;
    } else {
      md += empty_physics;
    }
    md += "\n";
  }
  const double n = std::max<double>(1.0, static_cast<double>(rows.size()));
  md += Format(
      "\nForce closure on the true object (mu %.2g, %d-edge cones, L1): %d of %zu cases (%.0f %%); "
      "executable end to end (status ok) and force closure: %d of %zu (%.0f %%); force closure "
      "with epsilon < 0.01: %d; a finger closing on nothing (to the end of its guarded close): "
      "%d.\n",
      mu, edges, closures, rows.size(), 100.0 * closures / n, executable_closures, rows.size(),
      100.0 * executable_closures / n, marginal, nothing);
  if (simulated > 0) {
    md += Format(
        "Physics (MuJoCo, %s, docs/physics.md): held in %d of %d cases (%.0f %%); "
        "of the force-closure cases with epsilon >= 0.02, %d of %d (%.0f %%).\n",
        model.c_str(), held, simulated, 100.0 * held / simulated, sure_held, sure,
        100.0 * sure_held / std::max(1, sure));
  }
  if (!ratios.empty()) {
    std::sort(ratios.begin(), ratios.end());
    const size_t m = ratios.size();
    const double median = m % 2 ? ratios[m / 2] : 0.5 * (ratios[m / 2 - 1] + ratios[m / 2]);
    md += Format(
        "Against the oracle (the best equilateral grasp through the true centre of mass, "
        "eval/oracle.hpp): epsilon >= 0.5 epsilon* in %d of %d cases (%.0f %%); epsilon / "
        "epsilon*: median %.2f, quartiles %.2f and %.2f.\n",
        half, compared, 100.0 * half / std::max(1, compared), median, ratios[m / 4],
        ratios[(3 * m) / 4 < m ? (3 * m) / 4 : m - 1]);
  }
  return md;
}

}  // namespace visgrasp::pipeline
