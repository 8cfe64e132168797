// The hand in the planner (the paper's kinematic barrier, DESIGN.md "Barrier forces"): the hand
// placed for the current contacts, each finger's IK to its floating target (contact + delta_f *
// normal), a margin in [0, 1] per configuration (joint limits, singularity, finger-finger and
// finger-palm clearance, links above the table; IK failure is 0) and the barrier force of a
// contact from the margins on a ring of 8 points around it. The same object checks the final
// grasp (HandCheck) so that the planner and the result agree on what the hand can do.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "visgrasp/hand/hand_model.hpp"
#include "visgrasp/hand/kinematics.hpp"
#include "visgrasp/mesh/distance.hpp"

namespace visgrasp::grasp {

struct HandBarrierOptions {
  double delta_f = 0.02;  ///< m, the floating safety distance along the surface normal
  double k_b = 1.0;       ///< barrier weight: g(s) = k_b (1/s - 1) for s < 1, capped at g_max
  double g_max = 10.0;
  /// Ours: the force (planner units) that pulls a contact out of the finger's reach towards
  /// the fingertip's nearest reachable position (0: none, the paper's barrier alone). 5 by
  /// measurement (docs/eval_table.md: 3, 5, 10 and 20 tried).
  double reach_pull = 5.0;
  /// The margin of each criterion is its value over a reference, clamped to [0, 1]:
  double joint_reference = 0.1;         ///< JointLimitMargin (2 min distance to a limit / range)
  double singularity_reference = 0.05;  ///< inverse condition number of the tip Jacobian
  double safety_distance = 0.005;       ///< m; finger-finger and finger-palm clearance at s = 0
  double collision_reference = 0.01;    ///< m of clearance beyond safety_distance for s = 1
  double table_reference = 0.005;       ///< m of link clearance above the table for s = 1
  /// Ring radius, in grid cells (the 8-ring of the paper is one cell).
  double ring_cells = 0.5;
  /// The ring is skipped when the contact's own unclamped margin is at least this (its
  /// neighbours' barrier is then zero to within the margin's variation over one ring radius).
  double ring_skip_margin = 1.5;
  hand::IkOptions ik{1e-4, 40, 0, 1e-3};  ///< a contact's own target: warm started, no restarts
  /// Ring points start from the contact's solution 1-2 mm away: a few iterations suffice, and
  /// an unreachable ring point should not cost 40.
  int ring_ik_iterations = 25;
  /// IK tolerance for fingers with fewer than 3 joints (their fingertips reach a surface: an
  /// exact 0.1 mm would almost never hold); m.
  double underactuated_tolerance = 1e-3;
  /// Guarded closing: how far past the planned contact each finger must be able to keep closing
  /// along its approach (m); the check traces it (FingerClosing) and the trajectory ends with it.
  double guard_overshoot = 0.02;
  /// m: a finger must be able to close at least this far past its contact (an unseen object's
  /// surface is rarely exactly where the reconstruction puts it) for the grasp to be executable.
  double min_overshoot = 0.002;
  /// The hand's links and palm at the approach start may lie at most this deep inside the
  /// object (the reconstruction) for the grasp to be collision-free (HandCheck::
  /// object_penetration_m): the physics simulator's initial-penetration limit.
  double max_object_penetration = 0.003;
  /// Ours: the contact's own configuration counts only when the finger also reaches min_overshoot
  /// past the contact, delta_f + min_overshoot further in along the normal (the approach and the
  /// guarded close need it; see Force); false: the paper's barrier on the floating target alone
  /// (--paper).
  bool reach_contact = true;

  void Validate() const;
};

/// The margins of one finger configuration.
struct FingerMargins {
  bool ik_converged = false;
  double ik_residual_m = 0;
  double joint = 0;              ///< JointLimitMargin
  double inverse_condition = 0;  ///< sigma_min / sigma_max
  double palm_distance_m = 0;    ///< finger-palm capsule distance
  double finger_distance_m = 0;  ///< smallest distance to the other fingers' capsules
  double table_clearance_m = 0;  ///< lowest link surface above the table (inf without one)
  double margin = 0;             ///< min over the normalised criteria, unclamped above 1
  /// With a normal (HandBarrierOptions::reach_contact): the finger also reaches min_overshoot past
  /// the contact, delta_f + min_overshoot in from the floating target (else the margin is 0); the
  /// IK's residual there and its best fingertip (world).
  bool contact_reached = true;
  double contact_residual_m = 0;
  Eigen::Vector3d contact_tip_world = Eigen::Vector3d::Zero();
};

/// How a finger closes onto its contact (hand::TraceClosing at the final placement): traced back
/// from the contact along the outward normal for the approach (up to delta_f) and on along the
/// inward normal past it for the guarded close (up to guard_overshoot).
struct FingerClosing {
  bool contact_reached = false;  ///< IK converged at the contact itself
  double contact_residual_m = 0;
  double approach_m = 0;   ///< advance along the normal of the approach (delta_f unless blocked)
  double overshoot_m = 0;  ///< how far past the contact the finger can close (<= guard)
  /// Between the fingertip's direction of motion at the contact and the inward normal (0 for a
  /// finger with 3 or more joints; a finger with fewer closes along its reachable surface).
  double approach_angle_deg = 0;
  /// World frame: approach start, ..., the contact (index `contact_index`), ..., overshoot end.
  std::vector<Eigen::Vector3d> path;
  size_t contact_index = 0;
  Eigen::VectorXd q_contact;  ///< the finger's configuration at the contact (when reached)
};

/// The kinematic check of a grasp: placement, configurations, margins.
/// A finger the grasp does not use (fewer contacts than fingers): held still through the approach
/// and the close at whichever of its zero pose (clamped to its limits), its lower and upper
/// limits and mid-range leaves it clearest of the object, the table, the palm and the used
/// fingers (at their floating targets and at their contacts), then with one joint at a time set
/// to its limits, zero or mid-range while that clears it further (two sweeps).
struct ParkedFinger {
  int finger = 0;       ///< index into HandModel::fingers
  std::string posture;  ///< "zero", "lower", "upper" or "mid", + ", adjusted" when joints moved
  Eigen::VectorXd q;    ///< its independent joints
  /// m, the smallest of: its links' distance to the object (negative: inside; infinite without an
  /// object), to the table, to the palm and to the used fingers' links.
  double clearance_m = 0;
  double object_clearance_m = 0, table_clearance_m = 0, palm_distance_m = 0, finger_distance_m = 0;
};

struct HandCheck {
  std::string hand;
  Eigen::Isometry3d T_world_palm = Eigen::Isometry3d::Identity();
  double standoff_m = 0;
  std::vector<int> fingers;       ///< finger index per contact
  std::vector<double> tip_radii;  ///< per contact, its finger's hand::Finger::tip_radius (m)
  std::vector<Eigen::VectorXd> q;
  std::vector<FingerMargins> margins;
  double min_finger_distance_m = 0, min_palm_distance_m = 0, min_table_clearance_m = 0;
  bool reachable = false;  ///< every IK converged
  bool within_limits = false;
  /// How deep the hand's capsules and palm box lie inside the object at the approach start (every
  /// finger at its path's first point), m; 0 without an object to check against.
  double object_penetration_m = 0;
  /// Where: "palm at the approach start", "<finger> at the approach start", or "the tip of
  /// <finger> at its contact" (its tip sphere touching there cuts into the neighbouring surface).
  std::string object_penetration_part;
  /// Clearances at least the safety distance, links above the table, and at the approach start
  /// no deeper in the object than max_object_penetration.
  bool collision_free = false;
  std::vector<FingerClosing> closing;  ///< per contact
  /// The fingers not used, parked; collision_free also asks each of them to be clear of the
  /// table, the palm and the used fingers (>= 0 m) and no deeper in the object than
  /// max_object_penetration.
  std::vector<ParkedFinger> parked;
  /// Every finger reaches its contact along its whole approach (delta_f, to 1 mm) and can close
  /// on past it by at least min_overshoot.
  bool closes = false;
  bool ok() const { return reachable && within_limits && collision_free && closes; }
  /// Why the check failed, in words with the numbers ("" when ok()): each failed condition in
  /// the order above, joined by "; ", e.g. "goes into the object (palm at the approach start,
  /// 0.017 m deep); cannot close finger fftip onto its contact (IK residual 0.0015 m)".
  std::string shortfall;
};

class HandBarrier {
 public:
  /// `model` must outlive this object. Throws core::Error when the hand has fewer than n_f
  /// fingers.
  HandBarrier(const hand::HandModel& model, int n_f, const HandBarrierOptions& options = {},
              const std::optional<Eigen::Vector4d>& support_plane = std::nullopt);

  /// \brief Places the hand for contacts with outward normals: palm facing the plane from the
  /// side of `plane_normal`, on the normal through `centre`. A search over the standoff and the
  /// rotation about the normal keeps the placement with every IK converged and the largest
  /// smallest margin (else the smallest worst residual); the margins are Force's, the reach past
  /// each contact (reach_contact) included. `wide`: the full search (first and
  /// final snapshot); otherwise a local one around the current placement.
  void Place(const std::vector<Eigen::Vector3d>& positions,
             const std::vector<Eigen::Vector3d>& normals, const Eigen::Vector3d& plane_normal,
             const Eigen::Vector3d& centre, bool wide);
  bool placed() const { return placed_; }
  /// Uses a given placement (a wrist fixed by the arm); its `fingers` must match n_f. The
  /// fingers' IK starts from mid-range, or from `q` (one configuration per contact) when given:
  /// a finger with fewer than 3 joints may reach a point in several ways, and a grasp closed
  /// the hand's way knows which.
  void SetPlacement(const hand::Placement& placement,
                    const std::vector<Eigen::VectorXd>* q = nullptr);

  /// Margins of contact slot i with its floating target at `target_world`. `commit` keeps the
  /// configuration as the slot's current one (the warm start and the other fingers' obstacle).
  FingerMargins Evaluate(size_t i, const Eigen::Vector3d& target_world, bool commit);
  FingerMargins Evaluate(size_t i, const Eigen::Vector3d& target_world, bool commit,
                         const hand::IkOptions& ik);
  /// The same, and with reach_contact the point min_overshoot past the contact too,
  /// target_world - (delta_f + min_overshoot) * normal_world (FingerMargins::contact_reached).
  FingerMargins Evaluate(size_t i, const Eigen::Vector3d& target_world, bool commit,
                         const hand::IkOptions& ik, const Eigen::Vector3d* normal_world);

  /// \brief The barrier force on contact i (planner units): sum over 8 ring points p_k around
  /// p in the tangent plane (t1, t2 orthonormal, ring radius r) of g(s_k) (p - p_k) / |p - p_k|,
  /// s_k the margin of the floating target p_k + delta_f normal. With reach_contact, a contact
  /// whose floating target is reached but not the contact itself is pulled (reach_pull) towards
  /// the fingertip's nearest position to it instead.
  Eigen::Vector3d Force(size_t i, const Eigen::Vector3d& p, const Eigen::Vector3d& normal,
                        const Eigen::Vector3d& t1, const Eigen::Vector3d& t2, double r);

  /// g(s) of the options.
  double Barrier(double margin) const;

  /// The check of the final grasp at the current placement.
  /// With `object` (the reconstruction's distance queries), also the hand against it at the
  /// approach start.
  HandCheck Check(const std::vector<Eigen::Vector3d>& positions,
                  const std::vector<Eigen::Vector3d>& normals,
                  const mesh::MeshDistance* object = nullptr);

  /// The hand is not radially symmetric (hand::HandPolygon): the planner pulls the contacts
  /// towards its own fingertip polygon instead of the regular one.
  bool hand_shaped() const { return !polygon_.symmetric; }
  /// The natural fingertip azimuth (rad, about the grasp plane's normal, up to a common rotation)
  /// of the finger now assigned to contact slot i.
  double SlotAzimuth(size_t i) const;
  /// \brief The hand-shaped polygon's angles for contacts in the cyclic order `slots` (by
  /// increasing angle about the grasp plane's normal) at mean radius `radius` from the centre:
  /// side by side fingers keep their natural fingertip spacing (angle 2 asin(c / 2 r) for a
  /// natural chord c, widened where their capsules would clear each other by less than the
  /// safety distance plus half the collision reference) and the thumb's two angles share the
  /// rest of 2 pi; without a thumb, the
  /// natural angles. Entry k: from slots[k] to slots[k + 1] (cyclic).
  std::vector<double> PolygonAngles(const std::vector<size_t>& slots, double radius) const;
  /// For a start at mean radius `radius`: each slot's angle from slot 0's about the grasp
  /// plane's normal, the slots in the natural fingertips' cyclic order (the regular polygon for
  /// a symmetric hand). Before the first placement (the slots of ChooseFingers).
  std::vector<double> StartAngles(double radius) const;

  const hand::HandModel& model() const { return *model_; }
  const hand::Placement& placement() const { return placement_; }
  const HandBarrierOptions& options() const { return options_; }
  int ik_solves() const { return ik_solves_; }

 private:
  /// The fingers not used by the placement, each at its clearest posture (ParkedFinger).
  std::vector<ParkedFinger> Park(const HandCheck& check, const mesh::MeshDistance* object);
  std::string Shortfall(const HandCheck& c) const;  // HandCheck::shortfall
  /// The score of a placement for Place(): the palm under the table -2 + its clearance; a
  /// target out of reach -1 - the worst IK residual; else the smallest finger margin, at most
  /// 2. A placement that cannot score above `bound` is left as soon as that is known: -inf.
  double PlacementScore(const hand::Placement& p, const std::vector<Eigen::Vector3d>& targets,
                        const std::vector<Eigen::Vector3d>& normals, const hand::IkOptions& ik,
                        double bound = -std::numeric_limits<double>::infinity());
  double LinkTableClearance(const std::vector<hand::PlacedCapsule>& caps) const;
  double PalmTableClearance() const;  ///< lowest palm box corner above the table

  const hand::HandModel* model_;
  HandBarrierOptions options_;
  std::optional<Eigen::Vector4d> support_;  ///< normalised
  hand::HandData data_;
  std::vector<Eigen::Vector3d> palm_corners_;  // hand::PalmBox::Corners (palm frame)
  hand::Placement placement_;
  bool placed_ = false;
  hand::FingertipPolygon polygon_;  ///< of the chosen fingers, in ChooseFingers' order
  std::vector<int> polygon_fingers_;
  /// Per pair of polygon entries: the natural fingertip chord, widened so that the two fingers'
  /// capsules clear each other by the safety distance plus half the collision reference.
  std::vector<std::vector<double>> chords_;
  std::vector<Eigen::VectorXd> q_;                      ///< per contact slot
  std::vector<std::vector<hand::PlacedCapsule>> caps_;  ///< per slot, palm frame
  int ik_solves_ = 0;
};

}  // namespace visgrasp::grasp
