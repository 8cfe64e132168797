// The elastic reconstruction surface (the paper's section IV): n_s masses on a parallels x
// meridians grid with cross-topology springs, pulled towards the centroid by a force that changes
// sign and weakens each time a point crosses the visual hull, until the surface rests on it.
#pragma once

#include <Eigen/Core>
#include <condition_variable>
#include <deque>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "visgrasp/core/progress.hpp"
#include "visgrasp/mesh/mesh.hpp"
#include "visgrasp/recon/preshape.hpp"
#include "visgrasp/vision/silhouette.hpp"

namespace visgrasp::recon {

/// \brief The grid: n_p parallels x n_m meridians + 2 poles. Point index: 0 = north pole
/// (+major axis), 1 + j * n_m + i for parallel j (0-based from north) and meridian i, last =
/// south pole. Parallels at polar angles theta_j = arccos(1 - 2 (j+1) / (n_p + 1)) (equal-area
/// bands).
struct Grid {
  int parallels = 38;
  int meridians = 38;

  int size() const { return parallels * meridians + 2; }
  int North() const { return 0; }
  int South() const { return size() - 1; }
  int Index(int parallel, int meridian) const {
    const int m = ((meridian % meridians) + meridians) % meridians;
    return 1 + parallel * meridians + m;
  }
  /// The square grid nearest to `points` points (n_p = n_m = round(sqrt(points - 2))).
  static Grid FromPoints(int points);
  void Validate() const;
};

/// Positions of the grid's points on the ellipsoid, pole axis along its major axis.
std::vector<Eigen::Vector3d> GridOnEllipsoid(const Grid& grid, const Ellipsoid& e);

/// The surface as triangles: each grid quad split in two, the poles fanned. Outward-oriented
/// when the points enclose a volume the way the initial ellipsoid does.
mesh::TriangleMesh GridMesh(const Grid& grid, const std::vector<Eigen::Vector3d>& positions);

/// Unit normals from the grid's cross differences, oriented away from `centre`.
std::vector<Eigen::Vector3d> GridNormals(const Grid& grid, const std::vector<Eigen::Vector3d>& p,
                                         const Eigen::Vector3d& centre);

/// The bounds on a reconstruction's work (docs/cli.md, "How long each command takes"): at most
/// kMaxSteps steps, and surface points times steps at most kMaxPointSteps (with 13 views, about
/// 25 ns per point and view per step on our machine: about 5 minutes at the bound; the default
/// scene's equilibrium takes about 100 steps of 1500 points).
inline constexpr int kMaxSteps = 1000000;
inline constexpr double kMaxPointSteps = 1e9;

struct ReconstructionOptions {
  Grid grid;
  double mass = 1e-3;         ///< m, kg (the paper's)
  double stiffness = 0.3e-3;  ///< k, N/m
  double damping = 0.09e-3;   ///< b, N s/m
  double force = 5.0;         ///< F_a, N
  double epsilon = 0.5;       ///< alpha <- -epsilon alpha at a crossing
  double dt = 1e-4;           ///< s, semi-implicit Euler step
  /// Our rule: zero a point's velocity when it crosses (DESIGN.md: the literal equations diverge).
  bool reset_velocity_on_crossing = true;
  int max_steps = 20000;
  /// Equilibrium: every |alpha| F_a below this (N) ...
  double force_tolerance = 0.02;
  /// ... and every point moved less than this (m) over the last `settle_steps` steps.
  double length_tolerance = 1e-4;
  int settle_steps = 10;
  /// A point that comes this close to the centroid (fraction of the ellipsoid's smallest semi-
  /// axis) without ever entering the hull has no hull on its ray (a torus, a curved part): it is
  /// redirected towards the nearest surface point that did enter the hull (where that one first
  /// entered), and if it reaches that without crossing, it is carried by its neighbours (the
  /// springs' rest position).
  double orphan_fraction = 0.25;
  /// Publish a snapshot every this many steps (0: only at the end). 20 by measurement: the
  /// planner follows the surface as well as with 10 (docs/planner.md, docs/eval_table.md), and
  /// the default scene runs in 45 ms instead of 55 (docs/benchmarks.md).
  int snapshot_every = 20;

  void Validate() const;
};

/// kDiverged: a point left 100 times the preshape's largest semi-axis (or is not finite); the
/// result's surface is the last one within that bound and no final snapshot is published (a
/// planner reading the buffer sees it closed instead).
enum class ReconstructionStatus { kConverged, kStepCap, kCancelled, kDiverged };
const char* ToString(ReconstructionStatus s);

/// What a reader in another thread sees: positions, normals, centre of mass, step counter.
struct Snapshot {
  Grid grid;
  std::vector<Eigen::Vector3d> positions;
  std::vector<Eigen::Vector3d> normals;
  Eigen::Vector3d centre_of_mass = Eigen::Vector3d::Zero();  ///< of the enclosed volume
  double volume_m3 = 0;
  int step = 0;
  bool final = false;
};

/// \brief A briefly locked snapshot buffer: the writer publishes whole snapshots, the reader
/// takes them as shared pointers that stay valid while it uses them.
///
/// Two hand-overs. Newest (the default): Publish never waits and Next() returns the newest
/// snapshot not yet taken, so a slow reader skips snapshots (which ones depends on timing).
/// Every snapshot: up to `depth` snapshots wait for the reader, oldest first, and Publish waits
/// while `depth` are pending, so the reader sees each snapshot, in order, at most `depth` behind
/// the writer: a pipeline whose result does not depend on thread timing (depth 1: the reader
/// always takes the newest).
class SnapshotBuffer {
 public:
  enum class Handover { kNewest, kEverySnapshot };
  SnapshotBuffer() = default;
  explicit SnapshotBuffer(Handover handover, int depth = 1);

  void Publish(std::shared_ptr<const Snapshot> snapshot);
  /// The newest snapshot published, or nullptr before the first.
  std::shared_ptr<const Snapshot> Latest() const;
  /// Waits for a snapshot not yet taken and takes it (every snapshot: the oldest pending one;
  /// newest: the newest, dropping older ones); nullptr once the buffer is closed and nothing is
  /// pending.
  std::shared_ptr<const Snapshot> Next();
  /// No more snapshots (the writer is done, or the reader has stopped): Publish stops waiting
  /// and Next() stops blocking.
  void Close();
  /// Number of snapshots published so far.
  int Count() const;
  /// Time Publish spent waiting for the reader (every-snapshot hand-over), ms.
  double WaitMs() const;

 private:
  mutable std::mutex mutex_;
  std::condition_variable changed_;
  std::shared_ptr<const Snapshot> latest_;
  std::deque<std::shared_ptr<const Snapshot>> pending_;
  Handover handover_ = Handover::kNewest;
  size_t depth_ = 1;
  int count_ = 0;
  bool closed_ = false;
  double wait_ms_ = 0;
};

struct ReconstructionStats {
  int steps = 0;
  long crossings = 0;           ///< summed over points
  int points_never_inside = 0;  ///< points that never reached the hull (carried by neighbours)
  int points_redirected = 0;    ///< points whose ray to the centroid missed the hull
  int max_crossings = 0;
  double max_residual_force = 0;  ///< max |alpha| F_a at the end, N
  double max_speed = 0;           ///< m/s at the end
  double max_settle_motion = 0;   ///< m over the last settle window
  double max_excursion =
      0;  ///< largest distance from the centroid reached after the first crossing, m
  int unknown_tests = 0;  ///< hull tests in which some view could not tell (last step)
  double time_ms = 0;
};

struct ReconstructionResult {
  ReconstructionStatus status = ReconstructionStatus::kStepCap;
  std::string message;
  ReconstructionStats stats;
  Snapshot surface;                                      ///< the final surface
  std::vector<int> crossings;                            ///< per point
  std::vector<std::shared_ptr<const Snapshot>> history;  ///< every snapshot, when kept
  mesh::TriangleMesh Mesh() const { return GridMesh(surface.grid, surface.positions); }
};

/// \brief Runs the elastic surface from `ellipsoid` towards `centroid` until equilibrium, the
/// step cap or cancellation. Publishes snapshots into `buffer` (may be null); keeps them in
/// `history` when `keep_history`. Throws core::Error for invalid options.
ReconstructionResult Reconstruct(const Ellipsoid& ellipsoid, const Eigen::Vector3d& centroid,
                                 const vision::SilhouetteLookup& hull,
                                 const ReconstructionOptions& options,
                                 SnapshotBuffer* buffer = nullptr, bool keep_history = false,
                                 const core::ProgressCallback& progress = {});

}  // namespace visgrasp::recon
