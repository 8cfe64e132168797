// Grasps made the hand's way (GraspIt!'s approach and close; DESIGN.md "Hands that are not
// radially symmetric"): the hand placed around the reconstruction, palm facing it from many
// directions, each finger closed from open along its own joint path until its fingertip meets
// the surface. The contacts are where the fingers land, so a hand whose fingers have one or two
// joints (the Ability hand's, the Barrett hand's), whose fingertips can reach only a curve or a
// surface, reaches them by construction; the floating contacts of the paper's planner, placed
// first, almost never lie on such curves. Scored as the search's starts (grasp/search.hpp); the
// caller gives the best the hand's full check (HandBarrier::Check) at their own placement.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <vector>

#include "visgrasp/grasp/hand_barrier.hpp"
#include "visgrasp/grasp/search.hpp"
#include "visgrasp/hand/hand_model.hpp"
#include "visgrasp/hand/kinematics.hpp"
#include "visgrasp/mesh/distance.hpp"

namespace visgrasp::grasp {

struct ClosingOptions {
  /// Off: no grasps closed the hand's way (the planner's floating contacts alone).
  bool enabled = true;
  /// Rotations of the hand about each approach direction, over 2 pi.
  int rotations = 12;
  /// The open hand moves in along the approach until it would touch the object (palm box and
  /// finger capsules against the surface, column by column), then backs off: `standoffs`
  /// placements, from `standoff_m` in steps of `standoff_step_m` (6: up to 6.75 cm, so that a
  /// hand whose open fingers reach 10 cm past the palm, as Barrett's, can land its fingertips
  /// on the upper half of a low object; chosen on the tuning half, gen:0-5, 12-17: 3, 4, 6 and 9
  /// standoffs gave Barrett 4, 7, 9 and 9 executable and force-closure cases of 12, the Ability
  /// hand 10 each).
  int standoffs = 6;
  double standoff_m = 0.005;
  double standoff_step_m = 0.0125;
  /// Chords of each finger's closing path (its fingertip's path from open to closed, through
  /// the joints' ranges): 16 keep the chord within 0.3 mm of a 12 cm arc of 120 degrees.
  int closing_segments = 16;
  /// Postures of the joints that do not close (spreads, a thumb's roll): at k / (postures + 1)
  /// of their range, k = 1 ... postures; each a separate set of placements.
  int postures = 3;
  /// At most this many placements get the fit test (links in the object, fingers and palm
  /// clear), best by the cheap proxy first, in batches of 8 `keep` until 3 `keep` fit.
  int screened = 256;
  /// Closed grasps given the hand's full check (best robust first, mutually distinct).
  int keep = 4;

  void Validate() const;
};

/// The palm's face (palm frame, unit): the side of the palm box the fingers curl to, the box axis
/// that best combines alignment with the palm normal and thinness (largest |normal_k| / half
/// extent_k), signed by the normal. The palm normal (towards the mid-range fingertips) lies
/// between it and the fingers' direction: Allegro's +x, the Shadow hand's -y, Barrett's +z.
Eigen::Vector3d PalmFace(const hand::HandModel& model);

/// One grasp closed the hand's way.
struct ClosedGrasp {
  hand::Placement placement;  ///< the wrist and the finger of each contact slot
  Eigen::Vector3d approach = Eigen::Vector3d::UnitZ();  ///< from the object to the palm
  double rotation_rad = 0;                              ///< of the hand about `approach`
  double standoff_m = 0;  ///< how far the open hand was backed off from touching the object
  std::vector<Eigen::Vector3d> points, normals;  ///< per slot: the contact, its outward normal
  std::vector<Eigen::VectorXd> q;                ///< per slot: the finger's posture there
  RobustScore score;                             ///< on the surface, 4-edge cones: a ranking
};

/// \brief How a finger closes (palm frame, independent of where the hand is): the joints that
/// move its natural fingertip (mid-range) back towards the palm (its box's centre) run together
/// from their opening limits to their closing ones; the others stay at `posture` (0-1) of their
/// range (the classification is made at mid-range). `q_open`
/// and `q_closed` are the ends; `tips` the fingertip at `segments` + 1 evenly spaced postures.
struct FingerClosingPath {
  int finger = -1;
  Eigen::VectorXd q_open, q_closed;
  std::vector<Eigen::Vector3d> tips;
  Eigen::VectorXd At(double t) const { return q_open + t * (q_closed - q_open); }
};
std::vector<FingerClosingPath> FingerClosingPaths(const hand::HandModel& model,
                                                  const std::vector<int>& fingers, int segments,
                                                  double posture = 0.5);

/// \brief The closed grasps on `surface` (its triangle mesh's queries in `object`) for the n_f
/// fingers of hand::ChooseFingers: approach directions the preshape's principal axes and
/// `search.plane_normals` more on the half sphere, on the palm's side of the support plane;
/// `options.rotations` about each; each posture; the palm at each standoff. A placement is dropped
/// when the palm is under the table, a finger closes on nothing, enters the surface from inside,
/// lands under `search.table_clearance_m` or cannot back off delta_f along the normal on its own
/// path, or when a link lies deeper in the object than `barrier.max_object_penetration` at the
/// contact or the approach start, the finger cannot approach delta_f and close on min_overshoot
/// past the contact as HandBarrier::Check traces it (hand::TraceClosing along the normal), or
/// fingers or palm come closer than `barrier.safety_distance` at the contact or the approach
/// start. The fit is tested best proxy first, in batches, until 3 `keep` fit or
/// `options.screened` were tested.
/// Ranked as SearchStarts ranks its starts; best first. Deterministic, and the same for any
/// `search.threads`.
std::vector<ClosedGrasp> CloseHandGrasps(
    const recon::Snapshot& surface, const mesh::MeshDistance& object, const hand::HandModel& model,
    int n_f, const std::vector<Eigen::Vector3d>& principal_axes,
    const std::optional<Eigen::Vector4d>& support, const vision::SilhouetteLookup* hull,
    const eval::QualityOptions& quality, const SearchOptions& search,
    const HandBarrierOptions& barrier, const ClosingOptions& options);

}  // namespace visgrasp::grasp
