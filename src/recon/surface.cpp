#include "visgrasp/recon/surface.hpp"

#include <Eigen/Geometry>
#include <chrono>
#include <cmath>
#include <limits>

#include "visgrasp/core/error.hpp"

namespace visgrasp::recon {

Grid Grid::FromPoints(int points) {
  Grid g;
  const int side = static_cast<int>(std::floor(std::sqrt(std::max(0, points - 2)) + 1e-9));
  g.parallels = g.meridians = side;
  return g;
}

void Grid::Validate() const {
  core::Validator v("Grid");
  v.Require(parallels >= 3, "parallels", parallels, "must be >= 3 (n_s too small for a grid)")
      .Require(meridians >= 4, "meridians", meridians, "must be >= 4 (n_s too small for a grid)")
      .Require(parallels <= 1000 && meridians <= 1000, "parallels", parallels,
               "must be <= 1000 (and so must meridians)");
  v.Throw();
}

std::vector<Eigen::Vector3d> GridOnEllipsoid(const Grid& g, const Ellipsoid& e) {
  std::vector<Eigen::Vector3d> p(static_cast<size_t>(g.size()));
  auto at = [&](double th, double ph) {
    const Eigen::Vector3d q(std::cos(th), std::sin(th) * std::cos(ph), std::sin(th) * std::sin(ph));
    return Eigen::Vector3d(e.centre + e.axes * q.cwiseProduct(e.semi_axes));
  };
  p[g.North()] = at(0, 0);
  p[g.South()] = at(M_PI, 0);
  for (int j = 0; j < g.parallels; ++j) {
    const double th = std::acos(1.0 - 2.0 * (j + 1) / (g.parallels + 1));
    for (int i = 0; i < g.meridians; ++i) p[g.Index(j, i)] = at(th, 2 * M_PI * i / g.meridians);
  }
  return p;
}

mesh::TriangleMesh GridMesh(const Grid& g, const std::vector<Eigen::Vector3d>& p) {
  mesh::TriangleMesh m;
  m.vertices = p;
  // Orientation: theta grows southwards, phi about the major axis; (d/dtheta x d/dphi) points
  // outward, so (j, i) -> (j+1, i) -> (j+1, i+1) is counter-clockwise from outside.
  for (int i = 0; i < g.meridians; ++i)
    m.triangles.emplace_back(g.North(), g.Index(0, i), g.Index(0, i + 1));
  for (int j = 0; j + 1 < g.parallels; ++j)
    for (int i = 0; i < g.meridians; ++i) {
      m.triangles.emplace_back(g.Index(j, i), g.Index(j + 1, i), g.Index(j + 1, i + 1));
      m.triangles.emplace_back(g.Index(j, i), g.Index(j + 1, i + 1), g.Index(j, i + 1));
    }
  const int last = g.parallels - 1;
  for (int i = 0; i < g.meridians; ++i)
    m.triangles.emplace_back(g.South(), g.Index(last, i + 1), g.Index(last, i));
  mesh::ComputeVertexNormals(m);
  return m;
}

std::vector<Eigen::Vector3d> GridNormals(const Grid& g, const std::vector<Eigen::Vector3d>& p,
                                         const Eigen::Vector3d& centre) {
  std::vector<Eigen::Vector3d> n(p.size(), Eigen::Vector3d::Zero());
  auto orient = [&](Eigen::Vector3d v, const Eigen::Vector3d& x) {
    if (v.norm() < 1e-300) v = x - centre;
    if (v.dot(x - centre) < 0) v = -v;
    return Eigen::Vector3d(v.normalized());
  };
  for (int j = 0; j < g.parallels; ++j) {
    for (int i = 0; i < g.meridians; ++i) {
      const Eigen::Vector3d& up = j == 0 ? p[g.North()] : p[g.Index(j - 1, i)];
      const Eigen::Vector3d& down = j + 1 == g.parallels ? p[g.South()] : p[g.Index(j + 1, i)];
      const Eigen::Vector3d d_theta = down - up;
      const Eigen::Vector3d d_phi = p[g.Index(j, i + 1)] - p[g.Index(j, i - 1)];
      n[g.Index(j, i)] = orient(d_theta.cross(d_phi), p[g.Index(j, i)]);
    }
  }
  for (int pole : {g.North(), g.South()}) {
    const int j = pole == g.North() ? 0 : g.parallels - 1;
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    for (int i = 0; i < g.meridians; ++i) {
      const Eigen::Vector3d a = p[g.Index(j, i)] - p[pole], b = p[g.Index(j, i + 1)] - p[pole];
      sum += a.cross(b);
    }
    n[pole] = orient(sum, p[pole]);
  }
  return n;
}

void ReconstructionOptions::Validate() const {
  grid.Validate();
  core::Validator v("ReconstructionOptions");
  v.Require(mass > 0 && std::isfinite(mass), "mass", mass, "must be > 0 kg")
      .Require(stiffness >= 0 && std::isfinite(stiffness), "stiffness", stiffness,
               "must be >= 0 N/m")
      .Require(damping >= 0 && std::isfinite(damping), "damping", damping, "must be >= 0 N s/m")
      .Require(force > 0 && std::isfinite(force), "force", force, "must be > 0 N")
      .Require(epsilon > 0 && epsilon < 1, "epsilon", epsilon, "must be in (0, 1)")
      .Require(dt > 0 && dt <= 0.01, "dt", dt, "must be in (0, 0.01] s")
      .Require(max_steps >= 1 && max_steps <= kMaxSteps, "max_steps", max_steps,
               "must be in [1, " + core::ToText(kMaxSteps) + "]")
      .Require(static_cast<double>(grid.size()) * max_steps <= kMaxPointSteps, "max_steps",
               max_steps,
               "times the " + core::ToText(grid.size()) + " surface points must be at most " +
                   core::ToText(kMaxPointSteps) +
                   " (a reconstruction's bounded work: docs/cli.md, \"How long\"); lower "
                   "--max-steps or --points")
      .Require(force_tolerance > 0, "force_tolerance", force_tolerance, "must be > 0 N")
      .Require(length_tolerance > 0, "length_tolerance", length_tolerance, "must be > 0 m")
      .Require(settle_steps >= 1, "settle_steps", settle_steps, "must be >= 1")
      .Require(orphan_fraction >= 0 && orphan_fraction < 1, "orphan_fraction", orphan_fraction,
               "must be in [0, 1)")
      .Require(snapshot_every >= 0, "snapshot_every", snapshot_every, "must be >= 0");
  v.Throw();
  // Stability of the semi-implicit Euler step on the spring network. Per mode of the network's
  // Laplacian (eigenvalue lambda): x'' = -(k lambda / m) x - (b / m) x'; the step
  // v += dt a, x += dt v is stable iff dt^2 k lambda / m + 2 dt b / m < 4 and dt b / m < 2 (the
  // Jury conditions of its 2 x 2 update). lambda is bounded by the largest d_u + d_v over the
  // springs (Anderson and Morley): a pole holds `meridians` springs, every other point 4.
  // The velocity reset at a crossing is not part of that linear analysis and pumps energy in
  // near the bound: measured on the sphere, the teddy and the bottle (500 points, b 0), 0.45
  // and 0.5 of the bound settle, 0.6 and 0.7 send points off at 4 to 460 m/s. Half the bound is
  // the limit (the defaults use 4e-7 of it).
  const double lambda = std::max(8.0, grid.meridians + 4.0);
  const double stiff = dt * dt * stiffness * lambda / mass, damp = dt * damping / mass;
  const double stability = stiff + 2 * damp;
  if (!(stability < 2)) {
    // Named after the larger of the two terms.
    const bool by_damping = 2 * damp >= stiff;
    core::ThrowInvalid(
        "", by_damping ? "ReconstructionOptions.damping" : "ReconstructionOptions.stiffness",
        core::ToText(by_damping ? damping : stiffness),
        "the surface's step is unstable with mass " + core::ToText(mass) + " kg, k " +
            core::ToText(stiffness) + " N/m, b " + core::ToText(damping) + " N s/m and dt " +
            core::ToText(dt) + " s: dt^2 k lambda / m + 2 dt b / m = " + core::ToText(stability) +
            " must be < 2 (lambda " + core::ToText(lambda) +
            ": half the linear stability bound, "
            "docs/reconstruction.md); lower k, b or dt, or raise m");
  }
}

const char* ToString(ReconstructionStatus s) {
  switch (s) {
    case ReconstructionStatus::kConverged:
      return "converged";
    case ReconstructionStatus::kStepCap:
      return "step cap reached";
    case ReconstructionStatus::kCancelled:
      return "cancelled";
    case ReconstructionStatus::kDiverged:
      return "diverged";
  }
  return "?";
}

SnapshotBuffer::SnapshotBuffer(Handover handover, int depth)
    : handover_(handover), depth_(static_cast<size_t>(std::max(1, depth))) {}

void SnapshotBuffer::Publish(std::shared_ptr<const Snapshot> snapshot) {
  std::unique_lock<std::mutex> lock(mutex_);
  if (handover_ == Handover::kEverySnapshot && pending_.size() >= depth_ && !closed_) {
    const auto t0 = std::chrono::steady_clock::now();
    changed_.wait(lock, [&] { return pending_.size() < depth_ || closed_; });
    wait_ms_ +=
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  }
  if (handover_ == Handover::kNewest) pending_.clear();
  pending_.push_back(snapshot);
  latest_ = std::move(snapshot);
  ++count_;
  lock.unlock();
  changed_.notify_all();
}

std::shared_ptr<const Snapshot> SnapshotBuffer::Latest() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return latest_;
}

std::shared_ptr<const Snapshot> SnapshotBuffer::Next() {
  std::unique_lock<std::mutex> lock(mutex_);
  changed_.wait(lock, [&] { return !pending_.empty() || closed_; });
  if (pending_.empty()) return nullptr;
  auto s = std::move(pending_.front());
  pending_.pop_front();
  lock.unlock();
  changed_.notify_all();
  return s;
}

void SnapshotBuffer::Close() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    closed_ = true;
  }
  changed_.notify_all();
}

int SnapshotBuffer::Count() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return count_;
}

double SnapshotBuffer::WaitMs() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return wait_ms_;
}

namespace {

// Grid neighbours in a flat adjacency list (4 for grid points, n_m for the poles).
struct Adjacency {
  std::vector<int> offset, index;
};

Adjacency BuildAdjacency(const Grid& g) {
  Adjacency a;
  std::vector<std::vector<int>> all(static_cast<size_t>(g.size()));
  for (int i = 0; i < g.meridians; ++i) all[g.North()].push_back(g.Index(0, i));
  for (int j = 0; j < g.parallels; ++j)
    for (int i = 0; i < g.meridians; ++i) {
      const int up = j == 0 ? g.North() : g.Index(j - 1, i);
      const int down = j + 1 == g.parallels ? g.South() : g.Index(j + 1, i);
      all[g.Index(j, i)] = {g.Index(j, i - 1), g.Index(j, i + 1), up, down};
    }
  for (int i = 0; i < g.meridians; ++i) all[g.South()].push_back(g.Index(g.parallels - 1, i));
  a.offset.push_back(0);
  for (const auto& ns : all) {
    a.index.insert(a.index.end(), ns.begin(), ns.end());
    a.offset.push_back(static_cast<int>(a.index.size()));
  }
  return a;
}

std::shared_ptr<Snapshot> MakeSnapshot(const Grid& g, const std::vector<Eigen::Vector3d>& x,
                                       const Eigen::Vector3d& centroid, int step, bool final) {
  auto s = std::make_shared<Snapshot>();
  s->grid = g;
  s->positions = x;
  s->step = step;
  s->final = final;
  const mesh::TriangleMesh m = GridMesh(g, x);
  s->volume_m3 = mesh::Volume(m);
  s->centre_of_mass = std::abs(s->volume_m3) > 1e-15 ? mesh::SolidCentreOfMass(m) : centroid;
  s->normals = GridNormals(g, x, s->centre_of_mass);
  return s;
}

}  // namespace

ReconstructionResult Reconstruct(const Ellipsoid& e, const Eigen::Vector3d& c,
                                 const vision::SilhouetteLookup& hull,
                                 const ReconstructionOptions& o, SnapshotBuffer* buffer,
                                 bool keep_history, const core::ProgressCallback& progress) {
  o.Validate();
  const auto t0 = std::chrono::steady_clock::now();
  const Grid& g = o.grid;
  const Adjacency adj = BuildAdjacency(g);
  const size_t n = static_cast<size_t>(g.size());
  std::vector<Eigen::Vector3d> x = GridOnEllipsoid(g, e), v(n, Eigen::Vector3d::Zero());
  std::vector<double> alpha(n, 1.0);
  std::vector<int> crossings(n, 0);
  std::vector<char> inside(n), ever_inside(n, 0), orphan(n, 0);
  std::vector<double> first_cross_radius(n, -1.0);
  // Each point falls towards its attractor: the centroid, or, once its ray to the centroid has
  // proved to miss the hull, the nearest point of the surface that did reach the hull.
  std::vector<Eigen::Vector3d> target(n, c);
  std::vector<char> redirected(n, 0);
  std::vector<Eigen::Vector3d> entry(n);  // where a point was first seen inside the hull
  std::vector<int> first_view(n, 0);      // per point, the view to test first (InsideHullFirst)
  for (size_t i = 0; i < n; ++i) {
    inside[i] = hull.InsideHullFirst(x[i], &first_view[i]) ? 1 : 0;
    ever_inside[i] = inside[i];
    entry[i] = x[i];
  }
  std::vector<Eigen::Vector3d> checkpoint = x;
  // One step from rest moves a point by F_a dt^2 / m: more than the preshape's smallest
  // semi-axis and the first step jumps across the object.
  const double first_step = o.force * o.dt * o.dt * (1.0 / o.mass);
  if (!(first_step < e.semi_axes.minCoeff())) {
    core::ThrowInvalid(
        "", "ReconstructionOptions.force", core::ToText(o.force),
        "one step from rest moves a point by F_a dt^2 / m = " + core::ToText(first_step) +
            " m, more than the preshape's smallest "
            "semi-axis (" +
            core::ToText(e.semi_axes.minCoeff()) + " m); lower F_a or dt, or raise m");
  }
  // A point this far from the centroid has left every hull: the integration diverged.
  const double diverged_radius = 100 * e.semi_axes.maxCoeff();
  const double orphan_radius = o.orphan_fraction * e.semi_axes.minCoeff();
  const double inv_m = 1.0 / o.mass;
  ReconstructionResult r;
  auto publish = [&](int step, bool final) {
    auto s = MakeSnapshot(g, x, c, step, final);
    if (buffer != nullptr) buffer->Publish(s);
    if (keep_history) r.history.push_back(s);
    return s;
  };
  publish(0, false);
  std::vector<Eigen::Vector3d> force(n);
  int step = 0;
  double diverged_at = 0;  // m from the centroid, when the surface diverged
  r.status = ReconstructionStatus::kStepCap;
  while (step < o.max_steps) {
    ++step;
    // Forces from the current positions (springs, damping, reconstruction force).
    for (size_t i = 0; i < n; ++i) {
      Eigen::Vector3d sum = Eigen::Vector3d::Zero();
      const int b = adj.offset[i], end = adj.offset[i + 1];
      for (int k = b; k < end; ++k) sum += x[adj.index[k]];
      Eigen::Vector3d f = -o.stiffness * ((end - b) * x[i] - sum) - o.damping * v[i];
      const Eigen::Vector3d to_c = target[i] - x[i];
      const double dist = to_c.norm();
      if (!orphan[i] && dist > 1e-12) f += alpha[i] * o.force / dist * to_c;
      force[i] = f;
    }
    // Semi-implicit Euler, then the hull test of every point.
    for (size_t i = 0; i < n; ++i) {
      if (orphan[i]) continue;
      v[i] += (o.dt * inv_m) * force[i];
      x[i] += o.dt * v[i];
      const char now = hull.InsideHullFirst(x[i], &first_view[i]) ? 1 : 0;
      if (now != inside[i]) {
        alpha[i] *= -o.epsilon;
        ++crossings[i];
        if (o.reset_velocity_on_crossing) v[i].setZero();
        inside[i] = now;
        if (first_cross_radius[i] < 0) first_cross_radius[i] = (x[i] - c).norm();
      }
      if (now && !ever_inside[i]) entry[i] = x[i];
      ever_inside[i] |= now;
      if (first_cross_radius[i] >= 0) {
        r.stats.max_excursion =
            std::max(r.stats.max_excursion, (x[i] - c).norm() - first_cross_radius[i]);
      }
      // The trap of a centroid outside the hull: the point reached the centroid's neighbourhood
      // without ever meeting the hull. Its neighbours carry it from now on.
      // A redirected point falls towards a point inside the hull, so it must cross on the way:
      // only arriving there without crossing makes it an orphan.
      const double near = redirected[i] ? 1e-4 : orphan_radius;
      if (!ever_inside[i] && (x[i] - target[i]).norm() < near) {
        v[i].setZero();
        int best = -1;
        double best_d = std::numeric_limits<double>::infinity();
        if (!redirected[i]) {
          for (size_t k = 0; k < n; ++k) {
            if (!ever_inside[k] || orphan[k]) continue;
            const double d = (x[k] - x[i]).squaredNorm();
            if (d < best_d) best_d = d, best = static_cast<int>(k);
          }
        }
        if (best >= 0) {
          redirected[i] = 1;  // fall towards a point known to be on the hull
          target[i] = entry[best];
          alpha[i] = 1.0;
        } else {
          orphan[i] = 1;  // no hull to reach: carried by the neighbours
          alpha[i] = 0;
        }
      }
    }
    // Orphans sit at the springs' rest position (the mean of their neighbours).
    for (int sweep = 0; sweep < 4; ++sweep) {
      for (size_t i = 0; i < n; ++i) {
        if (!orphan[i]) continue;
        Eigen::Vector3d sum = Eigen::Vector3d::Zero();
        const int b = adj.offset[i], end = adj.offset[i + 1];
        for (int k = b; k < end; ++k) sum += x[adj.index[k]];
        x[i] = sum / (end - b);
      }
    }
    if (o.snapshot_every > 0 && step % o.snapshot_every == 0) publish(step, false);
    if (step % o.settle_steps == 0) {
      double max_motion = 0, max_force = 0, max_radius = 0;
      for (size_t i = 0; i < n; ++i) {
        max_motion = std::max(max_motion, (x[i] - checkpoint[i]).norm());
        if (!orphan[i]) max_force = std::max(max_force, std::abs(alpha[i]) * o.force);
        const double radius = (x[i] - c).norm();
        if (!(radius <= max_radius)) max_radius = radius;  // NaN sticks
      }
      if (!(max_radius <= diverged_radius)) {
        // The surface is the last one inside the bound (the previous check's), and it is not
        // handed to a planner: the final snapshot is never published.
        r.status = ReconstructionStatus::kDiverged;
        diverged_at = max_radius;
        x = checkpoint;
        std::fill(v.begin(), v.end(), Eigen::Vector3d::Zero());  // the stats: no infinite speed
        break;
      }
      checkpoint = x;
      r.stats.max_settle_motion = max_motion;
      if (max_force < o.force_tolerance && max_motion < o.length_tolerance) {
        r.status = ReconstructionStatus::kConverged;
        break;
      }
      if (!core::ReportProgress(progress, "reconstruction",
                                static_cast<double>(step) / o.max_steps)) {
        r.status = ReconstructionStatus::kCancelled;
        break;
      }
    }
  }
  r.stats.steps = step;
  for (size_t i = 0; i < n; ++i) {
    r.stats.crossings += crossings[i];
    r.stats.max_crossings = std::max(r.stats.max_crossings, crossings[i]);
    r.stats.points_never_inside += ever_inside[i] ? 0 : 1;
    r.stats.points_redirected += redirected[i] ? 1 : 0;
    if (!orphan[i])
      r.stats.max_residual_force =
          std::max(r.stats.max_residual_force, std::abs(alpha[i]) * o.force);
    r.stats.max_speed = std::max(r.stats.max_speed, v[i].norm());
    int unknown = 0;
    hull.InsideHull(x[i], &unknown);
    r.stats.unknown_tests += unknown > 0 ? 1 : 0;
  }
  r.crossings = std::move(crossings);
  r.surface = r.status == ReconstructionStatus::kDiverged ? *MakeSnapshot(g, x, c, step, true)
                                                          : *publish(step, true);
  r.stats.time_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  switch (r.status) {
    case ReconstructionStatus::kConverged:
      r.message = "equilibrium after " + std::to_string(step) + " steps";
      break;
    case ReconstructionStatus::kStepCap:
      r.message = "step cap of " + std::to_string(o.max_steps) +
                  " reached before equilibrium (max |alpha| F_a " +
                  core::ToText(r.stats.max_residual_force) + " N, max motion " +
                  core::ToText(r.stats.max_settle_motion) + " m over " +
                  std::to_string(o.settle_steps) + " steps)";
      break;
    case ReconstructionStatus::kCancelled:
      r.message = "cancelled at step " + std::to_string(step);
      break;
    case ReconstructionStatus::kDiverged:
      r.message = "the surface diverged at step " + std::to_string(step) + " (a point " +
                  core::ToText(diverged_at) +
                  " m from the centroid, 100 times the preshape's largest semi-axis; the "
                  "surface kept is the one " +
                  std::to_string(o.settle_steps) + " steps before): " +
                  (o.reset_velocity_on_crossing
                       ? std::string("check mass, stiffness, damping, force and dt")
                       : std::string("the paper's equations taken literally (--literal) do, "
                                     "docs/reconstruction.md"));
      break;
  }
  return r;
}

}  // namespace visgrasp::recon
