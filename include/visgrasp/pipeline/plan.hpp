// Reconstruction and grasp planning together, as the paper runs them: the elastic surface in one
// thread publishing snapshots, the planner in another always working on the newest one (or both
// in series, for tests and comparisons).
#pragma once

#include <Eigen/Core>
#include <functional>
#include <optional>
#include <vector>

#include "visgrasp/core/progress.hpp"
#include "visgrasp/eval/grasp_quality.hpp"
#include "visgrasp/grasp/hand_barrier.hpp"
#include "visgrasp/grasp/hand_first.hpp"
#include "visgrasp/grasp/planner.hpp"
#include "visgrasp/grasp/search.hpp"
#include "visgrasp/recon/preshape.hpp"
#include "visgrasp/recon/surface.hpp"
#include "visgrasp/traj/trajectory.hpp"
#include "visgrasp/vision/silhouette.hpp"

namespace visgrasp::pipeline {

/// The planner beside the reconstruction, and the planner's own check. The reconstruction's
/// options are an argument of ReconstructAndPlan (RunOptions::reconstruction in a run).
struct PlanningOptions {
  grasp::PlannerOptions planner;
  bool parallel = true;
  /// Parallel mode's hand-over. true: the reconstruction waits at a snapshot until the planner
  /// has taken the previous one, so the planner works on every snapshot, always the newest, and
  /// the run gives the serial run's result, whatever the thread timing. false: the planner skips
  /// to the newest snapshot and the reconstruction never waits (which snapshots it sees, and so
  /// which local optimum it reaches, depends on timing).
  bool every_snapshot = true;
  /// With every_snapshot: how many snapshots may wait for the planner before the
  /// reconstruction waits. The result is the same for every depth. 1: the planner always takes
  /// the newest snapshot, and the reconstruction stalls while the planner's first snapshots
  /// place the hand; 64 (the default, about 4.5 MB of snapshots at most): the reconstruction
  /// runs ahead and the planner catches up on the later, quick snapshots, so the wall time is
  /// that of the slower of the two (docs/benchmarks.md).
  int snapshot_queue = 64;
  /// Planner cap on an intermediate snapshot (the final one uses planner.max_iterations). 50 by
  /// measurement: the acceptance objects' grasps as with 100, at half the planning time
  /// (docs/planner.md).
  int iterations_per_snapshot = 50;
  bool keep_history = false;  ///< keep every snapshot in the result (always in serial mode)
  /// The hand's barrier; its delta_f is the run's one floating safety distance (planning,
  /// trajectories and the closing onto the true object all use it).
  grasp::HandBarrierOptions barrier;
  /// The planner's own check and global search (ours, not the paper's; DESIGN.md "One local
  /// start"): on the final reconstruction, starts from the principal planes, sampled plane
  /// normals, rotations and sections towards the palm, scored by grasp::ScoreGrasp; the grasp
  /// planned from the preshape's plane is kept when it is good (executable and force closure)
  /// and no start scores better; otherwise the best starts (and, when the first grasp is not
  /// good, that grasp continued with 4 k_n, at least 0.15) are refined with the hand and the
  /// best kept (PlanningAttempt::Better). Continuous mode only; `search.enabled = false` keeps
  /// the first grasp.
  grasp::SearchOptions search;
  /// Grasps closed the hand's way (grasp/hand_first.hpp), given the hand's check when the
  /// search's best is not executable with force closure and sure and a finger used has fewer
  /// than 3 joints (with a hand, continuous mode, the search enabled).
  grasp::ClosingOptions closing;
  /// With a hand (continuous mode, the search enabled): when no grasp with the preshape's
  /// contacts is good and sure (PlanningAttempt::tier() < 3), the search (and the closing) again
  /// with one finger fewer, down to this many (hand::ChooseFingers picks them: for a hand with an
  /// opposed thumb, the thumb and the fingers nearest it); a grasp with fewer fingers is kept
  /// only when its tier is higher. >= 2; the preshape's count or more: never fewer.
  int min_fingers = 3;
  eval::QualityOptions quality;
  /// Called by the reconstruction (stage "reconstruction") at its settle checks; returning
  /// false stops it (kCancelled) and the planner then finishes on the last snapshot.
  core::ProgressCallback progress;
  /// Called once, in the reconstruction's thread, with the reconstruction as soon as it has ended
  /// (whatever its status), while the planner goes on with the last snapshots and the search:
  /// pipeline::Run measures the reconstruction against the silhouettes there, beside the
  /// planning. An exception from it is rethrown once the planner has stopped.
  std::function<void(const recon::ReconstructionResult&)> on_reconstructed;

  /// Throws core::Error naming the first invalid field (its own, the planner's, the barrier's
  /// and the quality measure's).
  void Validate() const;
};

/// One planning from one start, judged on the final reconstruction.
struct PlanningAttempt {
  int plane = 0;  ///< 0: perpendicular to the major axis, 1: middle, 2: minor; -1: a sampled normal
  double offset = 0;  ///< the section's shift towards the palm (fraction of the extent)
  Eigen::Vector3d plane_normal = Eigen::Vector3d::UnitZ();  ///< of the start's plane
  double rotation_rad = 0;                                  ///< of the start's polygon
  grasp::RobustScore robust;  ///< of the planned grasp on the final reconstruction
  double k_n = 0;             ///< the planner's normal-alignment weight in this attempt
  bool resumed = false;       ///< continued from the first attempt's grasp (else from the plane)
  /// The kept grasp was not executable: it was moved into the hand's reach by the barrier and
  /// the reach pulls alone (the grasp's own forces off), from where it ended.
  bool polished = false;
  /// Closed the hand's way (grasp::CloseHandGrasps): the hand placed around the final surface
  /// and each finger closed until it touched; `plane_normal` is its approach, `rotation_rad` the
  /// hand's turn about it, `offset` the palm's standoff (m).
  bool closed = false;
  grasp::PlanStatus status = grasp::PlanStatus::kStepCap;
  bool executable = false;      ///< converged or stationary, and the hand check passed
  std::string hand_shortfall;   ///< why the hand check failed (grasp::HandCheck::shortfall)
  eval::WrenchQuality quality;  ///< on the reconstruction, about its centre of mass
  double equilateral_error_deg = 0;
  int iterations = 0;  ///< on the final snapshot
  int fingers = 0;     ///< contacts (fingers used)
  bool good() const { return executable && quality.force_closure; }
  /// 3: good and sure (grasp::RobustScore::sure), 2: good, 1: executable, 0: not executable.
  int tier() const;
  /// The higher tier, then force closure, then the larger robust value, then the larger
  /// epsilon on the reconstruction.
  bool Better(const PlanningAttempt& other) const;
};

struct PlanningResult {
  recon::ReconstructionResult reconstruction;
  grasp::PlannerState state;
  grasp::SnapshotPlan final_plan;
  std::vector<int> iterations_per_snapshot;                ///< one entry per snapshot planned on
  grasp::PlanStatus status = grasp::PlanStatus::kStepCap;  ///< of the final snapshot's plan
  std::optional<grasp::HandCheck> hand;   ///< the final grasp's kinematic check, with a hand
  int ik_solves = 0;                      ///< IK calls made by the barrier
  int initial_plane = 0;                  ///< the principal plane the kept grasp started from
  std::vector<PlanningAttempt> attempts;  ///< the first, then any fallback planes tried
  int chosen_attempt = 0;                 ///< index in `attempts` of the kept grasp
  double reconstruction_ms = 0;           ///< the reconstruction's own time (without waiting)
  double reconstruction_wait_ms = 0;      ///< time it waited for the planner to take a snapshot
  double planning_ms = 0;                 ///< time spent planning (summed over snapshots)
  double search_ms = 0;  ///< of planning_ms: the search's starts (casting and scoring)
  double wall_ms = 0;
  double delta_f = 0.02;          ///< m, the floating safety distance the plan was made with
  double guard_overshoot = 0.02;  ///< m, how far past a contact the guarded close may go
};

/// \brief Runs the reconstruction from the preshape and the planner from its initial grasp.
/// In parallel mode the planner follows the newest snapshot until the reconstruction has
/// finished and it has converged on the final surface. `hand` (may be null: floating contacts
/// only) adds its kinematic barrier; it is read only and must outlive the call. When the
/// reconstruction diverged (recon::ReconstructionStatus::kDiverged) planning stops with it:
/// no hand check, no global search and no attempts (a surface that flew apart is not the
/// object; `status` is the planner's on the last snapshot it took).
PlanningResult ReconstructAndPlan(const recon::PreshapeResult& preshape,
                                  const vision::SilhouetteLookup& hull,
                                  const std::optional<Eigen::Vector4d>& support_plane,
                                  const hand::HandModel* hand,
                                  const recon::ReconstructionOptions& reconstruction,
                                  const PlanningOptions& options);

/// The planner's record of a run with a hand as the trajectory module's input (with the
/// plan's delta_f): the floating points' trace, or for a grasp refined from one of the search's
/// starts only the final grasp (its trace is a search, not a motion). Throws core::Error when
/// the run had no hand (no wrist poses).
traj::GraspMotion MotionFromPlan(const PlanningResult& result);

/// \brief The planned grasp closed onto the true object as the trajectory's guarded close does
/// it: with a hand, each fingertip along its closing path (grasp::FingerClosing: from the
/// approach's start through the planned contact to the overshoot's end); without one, or for a
/// finger that cannot reach its contact, from the floating target (contact + delta_f normal)
/// along the inward reconstructed normal for delta_f + guard_overshoot. Then force closure and
/// epsilon (eval::EvaluateOnTruth); a finger that meets nothing is reported as a miss.
eval::TrueGrasp EvaluatePlanOnTruth(const PlanningResult& result, const mesh::TriangleMesh& truth,
                                    const eval::QualityOptions& quality = {});

}  // namespace visgrasp::pipeline
