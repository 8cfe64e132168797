// The global part of the planner (DESIGN.md "One local start", "Hull-only volume"): many starts
// on the final reconstruction (the principal planes, sampled plane normals, rotations of the
// polygon about them, sections towards the palm), scored cheaply by casting the polygon's rays
// onto the surface; the best few are refined by the paper's local descent (pipeline/plan.hpp).
// Every grasp, start or refined, is judged by a robust score: force closure and epsilon with
// friction cones narrowed by the normal's variation at the fingertip's scale, and how surely
// the object is under each contact (the rim's tangent segment, below).
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <functional>
#include <optional>
#include <utility>
#include <vector>

#include "visgrasp/eval/grasp_quality.hpp"
#include "visgrasp/recon/surface.hpp"
#include "visgrasp/vision/silhouette.hpp"

namespace visgrasp::grasp {

struct SearchOptions {
  /// Off: the first grasp is kept, whatever its check says (the paper's single start).
  bool enabled = true;
  /// Plane normals sampled on the half sphere (Fibonacci spiral), besides the principal axes.
  int plane_normals = 24;
  /// Rotations of the polygon about each normal, over 2 pi / n_f.
  int rotations = 4;
  /// The second section of each plane: shifted towards the palm by this fraction of the
  /// surface's extent on that side (0: central sections only).
  double palm_section = 0.4;
  /// Starts refined by the local descent with the hand (at most), best robust start first.
  int refine = 4;
  /// Worker threads for the search's planes and scores, the hand's reach at each start and the
  /// refinement (1: in the calling thread). The result does not depend on it: every plane, start
  /// and refinement is computed alone and the choices are made in the starts' order.
  int threads = 2;
  /// Iteration cap of a refinement (the planner's own cap when lower).
  int refine_iterations = 600;
  /// IK budget of a refinement with a hand (grasp::PlannerOptions::max_ik_solves): about
  /// 0.3 s of one core on the five-finger hands; the whole search stays within the 2 s a case
  /// may take.
  int refine_ik_solves = 30000;
  /// When the kept grasp is not executable: iterations of the barrier and the reach pulls alone
  /// from it (its own forces off) to slide it into the hand's reach (0: none).
  int polish_iterations = 200;
  /// The fingertip's scale, m: the normal's variation over this radius narrows the cones.
  double fingertip_radius_m = 0.008;
  /// Rim support of a contact: 1 when its tangent segment is at most `rim_sure_m`, 0 from
  /// `rim_doubtful_m`, linear between. Chosen on the tuning half (gen:0-5, 12-17, six hands,
  /// 22 December): of the kept grasps' contacts, those with segments under 25 mm missed the true
  /// object in 2 % of cases, 25-30 mm in 6 %, 30-40 mm in 30 %; docs/planner.md.
  double rim_sure_m = 0.015;
  double rim_doubtful_m = 0.030;
  /// A force-closure grasp whose robust epsilon is below this is marginal: any non-marginal
  /// grasp is preferred to it.
  double min_epsilon = 0.01;
  /// A good first grasp is refined against only the starts whose robust value exceeds its own
  /// by this factor (the starts are scored on the surface's facets, the refined grasps on its
  /// interpolated normals: a few tens of percent apart for the same contacts).
  double improvement = 1.25;
  /// Contacts at least this far above the support plane, m.
  double table_clearance_m = 0.005;

  void Validate() const;
};

/// The robust score of a grasp on a reconstruction.
struct RobustScore {
  bool force_closure = false;  ///< with the narrowed cones
  double epsilon = 0;          ///< with the narrowed cones (0 unless force closure)
  std::vector<double> mu;      ///< per contact: tan(atan(mu) - normal spread), at least 0
  std::vector<double> normal_spread_deg;  ///< per contact, at the fingertip's scale
  /// Per contact, m: the stretch of the rim view's ray through the contact that runs on the
  /// hull's surface (0: no view bounds the hull there, or no silhouettes).
  std::vector<double> tangent_segment_m;
  double rim_support = 1;  ///< min over contacts, in [0, 1]
  bool marginal() const { return !force_closure || epsilon < min_epsilon; }
  /// Not marginal, and every contact where the object surely is (rim support above 0).
  bool sure() const { return !marginal() && rim_support > 0; }
  double min_epsilon = 0.01;
  /// epsilon x rim support (0 without force closure).
  double value() const { return force_closure ? epsilon * rim_support : 0.0; }
};

/// \brief Scores contacts (positions on `surface`, outward normals) about the surface's centre
/// of mass. `hull` (may be null) gives the rim support. Deterministic.
RobustScore ScoreGrasp(const recon::Snapshot& surface,
                       const std::vector<Eigen::Vector3d>& positions,
                       const std::vector<Eigen::Vector3d>& normals,
                       const vision::SilhouetteLookup* hull, const eval::QualityOptions& quality,
                       const SearchOptions& options);

/// The tangent segment at a point of a reconstruction with outward normal `normal`: the views
/// whose cone bounds the hull there (the point moved out along the normal leaves their
/// silhouette first), and along each such view's ray through the point the length of the
/// stretch inside every other view's silhouette (1.5 mm steps, at most `reach` each way); the
/// smallest over those views (0 when none).
double TangentSegment(const vision::SilhouetteLookup& hull, const Eigen::Vector3d& point,
                      const Eigen::Vector3d& normal, double reach = 0.045);

/// \brief Scored grasps (anything with `points` and a RobustScore `score`) best first: the sure
/// ones, then by robust value; none whose every contact lies within 1 cm of a grasp kept before
/// it; at most `count`.
template <class Grasp>
std::vector<Grasp> DistinctBest(std::vector<Grasp> scored, size_t count) {
  std::stable_sort(scored.begin(), scored.end(), [](const Grasp& a, const Grasp& b) {
    if (a.score.sure() != b.score.sure()) return a.score.sure();
    return a.score.value() > b.score.value();
  });
  std::vector<Grasp> out;
  for (auto& g : scored) {
    if (out.size() >= count) break;
    bool same = false;
    for (const auto& h : out) {
      double worst = 0;
      for (size_t k = 0; k < g.points.size(); ++k)
        worst = std::max(worst, (g.points[k] - h.points[k]).norm());
      same = same || worst < 0.01;
    }
    if (!same) out.push_back(std::move(g));
  }
  return out;
}

/// The search's cheap proxy of a grasp: the worst cosine between a contact's inward normal (the
/// outward `normals` negated) and the direction to the contacts' centroid (a polygon whose
/// normals all point inwards can balance).
double InwardProxy(const std::vector<Eigen::Vector3d>& points,
                   const std::vector<Eigen::Vector3d>& normals);

/// The search's plane normals: the principal axes (their index, 0-2), then `count` on the half
/// sphere z >= 0 (a Fibonacci spiral; index -1). Not yet turned to the palm's side.
std::vector<std::pair<Eigen::Vector3d, int>> SearchPlaneNormals(
    const std::vector<Eigen::Vector3d>& principal_axes, int count);

/// One start of the local descent.
struct GraspStart {
  Eigen::Vector3d plane_normal = Eigen::Vector3d::UnitZ();  ///< on the palm's side
  int principal_plane = -1;  ///< 0-2: the preshape's principal plane; -1: a sampled normal
  double section = 0;        ///< the section's shift towards the palm (fraction of the extent)
  double rotation_rad = 0;
  std::vector<Eigen::Vector3d> points, normals;  ///< per contact slot, on the surface
  RobustScore score;
};

/// \brief The starts on `surface` for n_f contacts at angle offsets `angles(radius)` (slot k's
/// angle from slot 0's, for the polygon's mean radius): the best rotation of each plane by a
/// cheap proxy, the best 6 `options.refine` of those by epsilon (4-edge cones), the best 3
/// `options.refine` by the robust score, mutually distinct, best first (sure ones first). The
/// caller ranks them by the hand's reach and refines `options.refine`. `principal_axes`: the
/// preshape's axes (major first). `angles` is called from `options.threads` threads at once.
std::vector<GraspStart> SearchStarts(const recon::Snapshot& surface, int n_f,
                                     const std::function<std::vector<double>(double)>& angles,
                                     const std::vector<Eigen::Vector3d>& principal_axes,
                                     const std::optional<Eigen::Vector4d>& support_plane,
                                     const vision::SilhouetteLookup* hull,
                                     const eval::QualityOptions& quality,
                                     const SearchOptions& options);

}  // namespace visgrasp::grasp
