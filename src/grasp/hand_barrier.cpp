#include "visgrasp/grasp/hand_barrier.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "visgrasp/core/error.hpp"

namespace visgrasp::grasp {
namespace {

using Eigen::Vector3d;
using Eigen::VectorXd;
constexpr double kInf = std::numeric_limits<double>::infinity();

// How deep a capsule (palm frame, placed by T) lies in the object: over points along its axis
// 3 mm apart, the largest of its radius plus how far the axis is inside, or its radius minus how
// far outside (negative: clear by that much).
double CapsuleDepth(const mesh::MeshDistance& object, const Eigen::Isometry3d& T,
                    const hand::PlacedCapsule& cap) {
  const Vector3d a = T * cap.a, b = T * cap.b;
  const int steps = std::max(1, static_cast<int>(std::ceil((b - a).norm() / 0.003)));
  double deepest = -kInf;
  for (int k = 0; k <= steps; ++k) {
    const Vector3d x = a + (b - a) * (static_cast<double>(k) / steps);
    const double d = object.Distance(x);
    deepest = std::max(deepest, object.Contains(x) ? cap.radius + d : cap.radius - d);
  }
  return deepest;
}

}  // namespace

void HandBarrierOptions::Validate() const {
  core::Validator v("HandBarrierOptions");
  v.Require(delta_f >= 0 && delta_f <= 1, "delta_f", delta_f, "must be in [0, 1] m")
      .Require(k_b >= 0 && k_b <= 1e6, "k_b", k_b, "must be in [0, 1e6]")
      .Require(g_max > 0 && g_max <= 1e6, "g_max", g_max, "must be in (0, 1e6]")
      .Require(reach_pull >= 0 && reach_pull <= 1e6, "reach_pull", reach_pull,
               "must be in [0, 1e6]")
      .Require(joint_reference > 0 && joint_reference <= 1, "joint_reference", joint_reference,
               "must be in (0, 1]")
      .Require(singularity_reference > 0 && singularity_reference <= 1, "singularity_reference",
               singularity_reference, "must be in (0, 1]")
      .Require(safety_distance >= 0 && safety_distance <= 0.1, "safety_distance", safety_distance,
               "must be in [0, 0.1] m")
      .Require(collision_reference > 0 && collision_reference <= 1, "collision_reference",
               collision_reference, "must be in (0, 1] m")
      .Require(table_reference > 0 && table_reference <= 1, "table_reference", table_reference,
               "must be in (0, 1] m")
      .Require(ring_cells > 0 && ring_cells <= 2, "ring_cells", ring_cells, "must be in (0, 2]")
      .Require(ring_skip_margin >= 1, "ring_skip_margin", ring_skip_margin, "must be >= 1")
      .Require(guard_overshoot >= 0 && guard_overshoot <= 0.1, "guard_overshoot", guard_overshoot,
               "must be in [0, 0.1] m")
      .Require(min_overshoot >= 0 && min_overshoot <= guard_overshoot, "min_overshoot",
               min_overshoot, "must be in [0, guard_overshoot] m");
  v.Throw();
  ik.Validate();
}

HandBarrier::HandBarrier(const hand::HandModel& model, int n_f, const HandBarrierOptions& o,
                         const std::optional<Eigen::Vector4d>& support)
    : model_(&model), options_(o), data_(model) {
  o.Validate();
  if (model.palm.valid) palm_corners_ = model.palm.Corners();
  placement_.fingers = hand::ChooseFingers(model, n_f);  // throws when the hand has too few
  polygon_fingers_ = placement_.fingers;
  polygon_ = hand::HandPolygon(model, polygon_fingers_);
  {
    // The natural chords, widened where the natural posture leaves the fingers closer than the
    // barrier's safety distance plus half its collision reference (fingers side by side touch
    // at mid-range on most anthropomorphic hands).
    const size_t n = polygon_fingers_.size();
    std::vector<std::vector<hand::PlacedCapsule>> caps(n);
    for (size_t k = 0; k < n; ++k) {
      const int f = polygon_fingers_[k];
      caps[k] =
          hand::PlaceCapsules(model, data_, f, model.fingers[static_cast<size_t>(f)].MidRange());
    }
    chords_.assign(n, std::vector<double>(n, 0.0));
    const double wanted = o.safety_distance + 0.5 * o.collision_reference;
    for (size_t a = 0; a < n; ++a)
      for (size_t b = 0; b < n; ++b) {
        if (a == b || polygon_.points.size() != n) continue;
        const double clearance = hand::FingerFingerDistance(model, polygon_fingers_[a], caps[a],
                                                            polygon_fingers_[b], caps[b]);
        chords_[a][b] =
            (polygon_.points[a] - polygon_.points[b]).norm() + std::max(0.0, wanted - clearance);
      }
  }
  if (support) support_ = *support / support->head<3>().norm();
  q_.resize(static_cast<size_t>(n_f));
  caps_.resize(static_cast<size_t>(n_f));
  for (int i = 0; i < n_f; ++i) {
    q_[static_cast<size_t>(i)] =
        model.fingers[static_cast<size_t>(placement_.fingers[static_cast<size_t>(i)])].MidRange();
  }
}

double HandBarrier::SlotAzimuth(size_t i) const {
  const int f = placement_.fingers[i];
  for (size_t k = 0; k < polygon_fingers_.size(); ++k)
    if (polygon_fingers_[k] == f) return polygon_.azimuths[k];
  return 0;
}

std::vector<double> HandBarrier::PolygonAngles(const std::vector<size_t>& slots,
                                               double radius) const {
  const size_t n = slots.size();
  std::vector<double> out(n, 2 * M_PI / static_cast<double>(n));
  if (polygon_.symmetric || n < 2) return out;
  auto index = [&](size_t slot) {
    const int f = placement_.fingers[slot];
    for (size_t k = 0; k < polygon_fingers_.size(); ++k)
      if (polygon_fingers_[k] == f) return k;
    return size_t{0};
  };
  std::vector<bool> by_thumb(n, false);
  double fixed = 0;
  int shared = 0;
  for (size_t k = 0; k < n; ++k) {
    const size_t a = index(slots[k]), b = index(slots[(k + 1) % n]);
    const bool thumb =
        polygon_fingers_[a] == polygon_.thumb || polygon_fingers_[b] == polygon_.thumb;
    if (thumb && polygon_.thumb >= 0) {
      by_thumb[k] = true;
      ++shared;
      continue;
    }
    if (polygon_.thumb < 0) {
      double d = std::fmod(polygon_.azimuths[b] - polygon_.azimuths[a], 2 * M_PI);
      if (d <= 0) d += 2 * M_PI;
      out[k] = d;
      continue;
    }
    const double chord = chords_[a][b];
    // The fingertips are at the floating targets, delta_f outside the contacts.
    const double r = std::max(radius + options_.delta_f, 1e-6);
    out[k] = 2 * std::asin(std::min(1.0, chord / (2 * r)));
    fixed += out[k];
  }
  if (shared > 0) {
    // The fingers beside each other take at most 2 pi / 3 in all: the thumb keeps an opposition.
    if (fixed > 2 * M_PI / 3) {
      for (size_t k = 0; k < n; ++k)
        if (!by_thumb[k]) out[k] *= (2 * M_PI / 3) / fixed;
      fixed = 2 * M_PI / 3;
    }
    for (size_t k = 0; k < n; ++k)
      if (by_thumb[k]) out[k] = (2 * M_PI - fixed) / shared;
  }
  return out;
}

std::vector<double> HandBarrier::StartAngles(double radius) const {
  const size_t n = placement_.fingers.size();
  std::vector<size_t> slots(n);
  for (size_t i = 0; i < n; ++i) slots[i] = i;
  if (!polygon_.symmetric)
    std::stable_sort(slots.begin(), slots.end(),
                     [&](size_t a, size_t b) { return SlotAzimuth(a) < SlotAzimuth(b); });
  const std::vector<double> gaps = PolygonAngles(slots, radius);
  std::vector<double> out(n, 0.0);
  double a = 0;
  for (size_t k = 0; k < n; ++k) {
    out[slots[k]] = a;
    a += gaps[k];
  }
  // Relative to slot 0.
  const double a0 = out[0];
  for (auto& x : out) x -= a0;
  return out;
}

double HandBarrier::Barrier(double s) const {
  if (s >= 1) return 0;
  if (s <= 0) return options_.g_max;
  return std::min(options_.k_b * (1 / s - 1), options_.g_max);
}

double HandBarrier::LinkTableClearance(const std::vector<hand::PlacedCapsule>& caps) const {
  if (!support_) return kInf;
  double h = kInf;
  const Eigen::Isometry3d& T = placement_.T_world_palm;
  for (const auto& c : caps) {
    for (const Vector3d& x : {c.a, c.b}) {
      h = std::min(h, support_->head<3>().dot(T * x) + (*support_)[3] - c.radius);
    }
  }
  return h;
}

double HandBarrier::PalmTableClearance() const {
  if (!support_ || !model_->palm.valid) return kInf;
  double h = kInf;
  for (const Vector3d& corner : palm_corners_)
    h = std::min(h, support_->head<3>().dot(placement_.T_world_palm * corner) + (*support_)[3]);
  return h;
}

FingerMargins HandBarrier::Evaluate(size_t i, const Vector3d& target_world, bool commit) {
  return Evaluate(i, target_world, commit, options_.ik);
}

FingerMargins HandBarrier::Evaluate(size_t i, const Vector3d& target_world, bool commit,
                                    const hand::IkOptions& ik_options) {
  return Evaluate(i, target_world, commit, ik_options, nullptr);
}

FingerMargins HandBarrier::Evaluate(size_t i, const Vector3d& target_world, bool commit,
                                    const hand::IkOptions& ik_options,
                                    const Vector3d* normal_world) {
  const int f = placement_.fingers[i];
  const hand::Finger& finger = model_->fingers[static_cast<size_t>(f)];
  const HandBarrierOptions& o = options_;
  FingerMargins m;
  const Vector3d target = placement_.T_world_palm.inverse() * target_world;
  // A finger with fewer than 3 joints reaches a surface, not a volume: its floating target
  // counts as reached within underactuated_tolerance (the acceptance's 1 mm), else never.
  hand::IkOptions io = ik_options;
  if (finger.dofs() < 3) io.tolerance = std::max(io.tolerance, o.underactuated_tolerance);
  const hand::IkResult ik = hand::SolveIk(*model_, data_, f, target, q_[i], io);
  ++ik_solves_;
  m.ik_converged = ik.status == hand::IkStatus::kConverged;
  m.ik_residual_m = ik.residual_m;
  if (!m.ik_converged && !commit) return m;  // margin 0: the rest does not matter
  m.joint = hand::JointLimitMargin(finger, ik.q);
  hand::FingertipJacobian(*model_, data_, f, ik.q);
  m.inverse_condition = hand::InverseConditionNumber(data_.J);
  std::vector<hand::PlacedCapsule> caps = hand::PlaceCapsulesAtFrames(*model_, data_, f);
  m.palm_distance_m = hand::FingerPalmDistance(*model_, caps);
  m.finger_distance_m = kInf;
  for (size_t j = 0; j < caps_.size(); ++j) {
    if (j != i && !caps_[j].empty())
      m.finger_distance_m =
          std::min(m.finger_distance_m,
                   hand::FingerFingerDistance(*model_, f, caps, placement_.fingers[j], caps_[j]));
  }
  m.table_clearance_m = LinkTableClearance(caps);
  const double clearance = std::min(m.palm_distance_m, m.finger_distance_m);
  m.margin = std::min({m.joint / o.joint_reference, m.inverse_condition / o.singularity_reference,
                       (clearance - o.safety_distance) / o.collision_reference,
                       m.table_clearance_m / o.table_reference});
  if (!m.ik_converged) m.margin = 0;
  // min_overshoot past the contact (delta_f + min_overshoot further in), from the floating
  // configuration, with two restarts. Unreached, the configuration does not count.
  if (normal_world && o.reach_contact && o.delta_f > 0 && m.ik_converged && m.margin > 0) {
    hand::IkOptions co = io;
    co.max_iterations = 60;
    co.restarts = 2;
    const Vector3d contact = placement_.T_world_palm.inverse() *
                             Vector3d(target_world - (o.delta_f + o.min_overshoot) * *normal_world);
    const hand::IkResult c = hand::SolveIk(*model_, data_, f, contact, ik.q, co);
    ++ik_solves_;
    m.contact_reached = c.status == hand::IkStatus::kConverged;
    m.contact_residual_m = c.residual_m;
    m.contact_tip_world = placement_.T_world_palm * hand::FingertipPosition(*model_, data_, f, c.q);
    if (!m.contact_reached) m.margin = 0;
  }
  if (commit) {
    q_[i] = ik.q;
    caps_[i] = std::move(caps);
  }
  return m;
}

Vector3d HandBarrier::Force(size_t i, const Vector3d& p, const Vector3d& normal, const Vector3d& t1,
                            const Vector3d& t2, double r) {
  const double d = options_.delta_f;
  const FingerMargins centre = Evaluate(i, p + d * normal, true, options_.ik, &normal);
  if (centre.margin >= options_.ring_skip_margin) return Vector3d::Zero();
  // The reach pull (ours), with the barrier's cap: towards `towards`, 0 when off or there.
  auto pull = [&](const Vector3d& towards) -> Vector3d {
    if (options_.reach_pull <= 0 || towards.norm() <= 1e-12) return Vector3d::Zero();
    return options_.reach_pull * towards.normalized();
  };
  // The floating target reached but not the contact: pulled towards where the finger's contact
  // can be (the ring stays the paper's, on the floating targets: where every contact is
  // reached, the barrier is unchanged).
  if (centre.ik_converged && !centre.contact_reached)
    return pull(centre.contact_tip_world + options_.min_overshoot * normal - p);
  // A target farther out of reach than the ring radius: every ring point is out of reach too
  // (the IK residual is the distance to the reachable set, up to the solver's tolerance), every
  // g is g_max and the symmetric ring would sum to zero: the contact is pulled towards the
  // fingertip's nearest reachable position (the IK's best), so that a start out of reach can
  // come into reach.
  if (!centre.ik_converged && centre.ik_residual_m > r + options_.ik.tolerance) {
    const Vector3d tip = placement_.T_world_palm *
                         hand::FingertipPosition(*model_, data_, placement_.fingers[i], q_[i]);
    return pull(tip - (p + d * normal));
  }
  Vector3d force = Vector3d::Zero();
  hand::IkOptions ring = options_.ik;
  ring.max_iterations = options_.ring_ik_iterations;
  ring.restarts = 0;
  for (int k = 0; k < 8; ++k) {
    const double phi = k * M_PI / 4;
    const Vector3d dir = std::cos(phi) * t1 + std::sin(phi) * t2;
    const FingerMargins m = Evaluate(i, p + r * dir + d * normal, false, ring);
    force -= Barrier(m.margin) * dir;  // (p - p_k) / |p - p_k| = -dir
  }
  return force;
}

double HandBarrier::PlacementScore(const hand::Placement& p, const std::vector<Vector3d>& targets,
                                   const std::vector<Vector3d>& normals,
                                   const hand::IkOptions& search, double bound) {
  const hand::Placement saved = placement_;
  placement_ = p;
  const double palm = PalmTableClearance();  // the placement's alone: before any IK
  if (palm < 0) {
    placement_ = saved;
    return -2 + palm;  // the palm under the table: worse than any reachable grasp
  }
  const auto saved_q = q_;
  const auto saved_caps = caps_;
  for (auto& c : caps_) c.clear();
  double worst_residual = 0, smallest = kInf;
  bool all = true, beaten = false;
  // The score as it can still end: once a finger is out of reach at most -1 - the worst residual
  // so far; while every finger so far is reached, at most the larger of that and the smallest
  // margin so far (a later finger out of reach scores by its residual). Neither can rise, so a
  // candidate whose bound is no more than `bound` is left (its score would not be above it).
  auto can_beat = [&] {
    const double by_reach = -1 - worst_residual;
    return (all ? std::max(std::min(smallest, 2.0), by_reach) : by_reach) > bound;
  };
  for (size_t i = 0; i < targets.size() && !beaten; ++i) {
    q_[i] = model_->fingers[static_cast<size_t>(p.fingers[i])].MidRange();
    const FingerMargins m = Evaluate(i, targets[i], true, search, &normals[i]);
    all = all && m.ik_converged;
    worst_residual = std::max(worst_residual, m.ik_residual_m);
    smallest = std::min(smallest, m.margin);
    beaten = !can_beat();
  }
  // The collision margins of the first fingers did not see the later ones: one more pass.
  for (size_t i = 0; i < targets.size() && all && !beaten; ++i) {
    smallest = std::min(smallest, Evaluate(i, targets[i], false, search, &normals[i]).margin);
    beaten = std::min(smallest, 2.0) <= bound;
  }
  q_ = saved_q;
  caps_ = saved_caps;
  placement_ = saved;
  if (beaten) return -kInf;
  return all ? std::min(smallest, 2.0) : -1 - worst_residual;
}

void HandBarrier::Place(const std::vector<Vector3d>& positions,
                        const std::vector<Vector3d>& normals, const Vector3d& plane_normal,
                        const Vector3d& centre, bool wide) {
  VISGRASP_ASSERT(positions.size() == q_.size() && normals.size() == q_.size());
  const Vector3d n = plane_normal.normalized();
  std::vector<Vector3d> targets(positions.size());
  for (size_t i = 0; i < positions.size(); ++i)
    targets[i] = positions[i] + options_.delta_f * normals[i];
  // The base of the search: the first time the placement of hand::PlaceHand (finger bases
  // aligned with the contacts); afterwards the current placement, turned with the plane and
  // moved to the new centre, so that the finger assignment stays (the trajectories follow it).
  hand::Placement base;
  if (placed_) {
    base = placement_;
    const Eigen::Vector3d old_n = -(placement_.T_world_palm.linear() * model_->palm_normal);
    base.T_world_palm.linear() =
        Eigen::Quaterniond::FromTwoVectors(old_n.normalized(), n).toRotationMatrix() *
        placement_.T_world_palm.linear();
  } else {
    base = hand::PlaceHand(*model_, positions, n, centre);
  }
  // The palm-frame point on the normal through the centre (hand::FingertipPolygon), for the
  // fingers now assigned.
  const Vector3d& centre_palm = polygon_.centre_palm;
  // Candidates relative to the base: a rotation psi about n and a standoff.
  auto make = [&](double psi, double standoff) {
    hand::Placement c = base;
    const Eigen::Matrix3d R =
        Eigen::AngleAxisd(psi, n).toRotationMatrix() * base.T_world_palm.linear();
    c.T_world_palm.linear() = R;
    c.standoff_m = standoff;
    c.T_world_palm.translation() = centre + n * standoff - R * centre_palm;
    return c;
  };
  double best_psi = 0, best_standoff = base.standoff_m;
  // The coarse search with a cheap IK (from mid-range, no restarts), the refinement with two.
  hand::IkOptions coarse = options_.ik, fine = options_.ik;
  coarse.max_iterations = 20;
  coarse.restarts = 0;
  fine.restarts = 2;
  const hand::IkOptions* search = wide ? &coarse : &fine;
  double best = PlacementScore(make(best_psi, best_standoff), targets, normals, *search);
  auto consider = [&](double psi, double standoff) {
    if (standoff < 0) return;
    const double s = PlacementScore(make(psi, standoff), targets, normals, *search, best + 1e-12);
    if (s > best + 1e-12) best = s, best_psi = psi, best_standoff = standoff;
  };
  double dpsi = 2.5 * M_PI / 180, dh = 0.0025;
  if (wide) {
    for (int a = -3; a <= 3; ++a)
      for (int h = 0; h <= 12; ++h) consider(a * 10 * M_PI / 180, 0.01 * h);
    dpsi = 5 * M_PI / 180;
    dh = 0.005;
    search = &fine;
    best = PlacementScore(make(best_psi, best_standoff), targets, normals, fine);
  }
  for (int round = 0; round < (wide ? 3 : 1); ++round) {
    const double p0 = best_psi, h0 = best_standoff;
    for (int a = -1; a <= 1; ++a)
      for (int h = -1; h <= 1; ++h)
        if (a != 0 || h != 0) consider(p0 + a * dpsi, h0 + h * dh);
    dpsi *= 0.5;
    dh *= 0.5;
  }
  placement_ = make(best_psi, best_standoff);
  placed_ = true;
  for (auto& c : caps_) c.clear();
  for (size_t i = 0; i < targets.size(); ++i) {
    q_[i] = model_->fingers[static_cast<size_t>(placement_.fingers[i])].MidRange();
    Evaluate(i, targets[i], true, fine);
  }
}

void HandBarrier::SetPlacement(const hand::Placement& p, const std::vector<Eigen::VectorXd>* q) {
  core::Validator v("Placement");
  v.Require(p.fingers.size() == q_.size(), "fingers", static_cast<int>(p.fingers.size()),
            "must name one finger per contact");
  for (int f : p.fingers)
    v.Require(f >= 0 && f < static_cast<int>(model_->size()), "finger", f, "no such finger");
  if (q) {
    v.Require(q->size() == q_.size(), "q", static_cast<int>(q->size()),
              "must hold one configuration per contact");
    for (size_t i = 0; i < q->size() && i < p.fingers.size(); ++i)
      if (p.fingers[i] >= 0 && p.fingers[i] < static_cast<int>(model_->size()))
        v.Require((*q)[i].size() == model_->fingers[static_cast<size_t>(p.fingers[i])].dofs(), "q",
                  static_cast<int>((*q)[i].size()), "must have the finger's joint count");
  }
  v.Throw();
  placement_ = p;
  placed_ = true;
  for (size_t i = 0; i < q_.size(); ++i) {
    q_[i] = q ? (*q)[i] : model_->fingers[static_cast<size_t>(p.fingers[i])].MidRange();
    caps_[i].clear();
  }
}

HandCheck HandBarrier::Check(const std::vector<Vector3d>& positions,
                             const std::vector<Vector3d>& normals,
                             const mesh::MeshDistance* object) {
  VISGRASP_ASSERT(placed_);
  HandCheck c;
  c.hand = model_->name;
  c.T_world_palm = placement_.T_world_palm;
  c.standoff_m = placement_.standoff_m;
  c.fingers = placement_.fingers;
  for (int f : c.fingers) c.tip_radii.push_back(model_->fingers[static_cast<size_t>(f)].tip_radius);
  std::vector<Vector3d> targets(positions.size());
  for (size_t i = 0; i < positions.size(); ++i)
    targets[i] = positions[i] + options_.delta_f * normals[i];
  // Converge every configuration with restarts, then measure with the others in place.
  hand::IkOptions full = options_.ik;
  full.restarts = 8;
  full.max_iterations = 60;
  const Eigen::Isometry3d& T = placement_.T_world_palm;
  // A finger with fewer than 3 joints cannot move along the normal: its floating target is
  // where its own path to the contact starts, traced back from the contact by delta_f of
  // advance along the normal (the closing below follows the same path).
  for (size_t i = 0; i < targets.size(); ++i) {
    const int f = placement_.fingers[i];
    if (model_->fingers[static_cast<size_t>(f)].dofs() >= 3) continue;
    hand::IkOptions at = full;
    at.tolerance = std::max(at.tolerance, options_.underactuated_tolerance);
    const hand::IkResult ik =
        hand::SolveIk(*model_, data_, f, T.inverse() * positions[i], q_[i], at);
    ++ik_solves_;
    if (ik.status != hand::IkStatus::kConverged) continue;
    const Vector3d n = (T.linear().transpose() * normals[i]).normalized();
    targets[i] = T * hand::TraceClosing(*model_, data_, f, ik.q, n, options_.delta_f).back();
    q_[i] = ik.q;
  }
  for (size_t i = 0; i < targets.size(); ++i) Evaluate(i, targets[i], true, full);
  c.reachable = c.within_limits = true;
  c.min_finger_distance_m = c.min_palm_distance_m = c.min_table_clearance_m = kInf;
  for (size_t i = 0; i < targets.size(); ++i) {
    const FingerMargins m = Evaluate(i, targets[i], true);
    c.q.push_back(q_[i]);
    c.margins.push_back(m);
    c.reachable = c.reachable && m.ik_converged;
    const hand::Finger& fi = model_->fingers[static_cast<size_t>(placement_.fingers[i])];
    for (int k = 0; k < fi.dofs(); ++k)
      c.within_limits = c.within_limits && q_[i][k] >= fi.Lower()[k] && q_[i][k] <= fi.Upper()[k];
    c.min_finger_distance_m = std::min(c.min_finger_distance_m, m.finger_distance_m);
    c.min_palm_distance_m = std::min(c.min_palm_distance_m, m.palm_distance_m);
    c.min_table_clearance_m = std::min(c.min_table_clearance_m, m.table_clearance_m);
  }
  c.min_table_clearance_m = std::min(c.min_table_clearance_m, PalmTableClearance());
  // Guarded closing: the contact itself, the approach traced back from it along the normal and
  // the close on past it, at this placement.
  c.closes = true;
  for (size_t i = 0; i < targets.size(); ++i) {
    const int f = placement_.fingers[i];
    const hand::Finger& fi = model_->fingers[static_cast<size_t>(f)];
    FingerClosing cl;
    // A finger with fewer than 3 joints: as close to its contact as it can get, accepted within
    // underactuated_tolerance.
    const double accept = fi.dofs() < 3 ? options_.underactuated_tolerance : full.tolerance;
    const Vector3d contact = T.inverse() * positions[i];
    const Vector3d n = (T.linear().transpose() * normals[i]).normalized();
    const hand::IkResult ik = hand::SolveIkClosest(*model_, data_, f, contact, q_[i], full, accept);
    ++ik_solves_;
    cl.contact_reached = ik.status == hand::IkStatus::kConverged;
    cl.contact_residual_m = ik.residual_m;
    if (cl.contact_reached) {
      cl.q_contact = ik.q;
      const std::vector<Vector3d> back =
          hand::TraceClosing(*model_, data_, f, ik.q, n, options_.delta_f);
      const std::vector<Vector3d> on =
          hand::TraceClosing(*model_, data_, f, ik.q, -n, options_.guard_overshoot);
      cl.approach_m = (back.back() - back.front()).dot(n);
      cl.overshoot_m = (on.back() - on.front()).dot(-n);
      for (size_t k = back.size(); k-- > 0;) cl.path.push_back(T * back[k]);
      cl.contact_index = cl.path.size() - 1;
      for (size_t k = 1; k < on.size(); ++k) cl.path.push_back(T * on[k]);
      // The direction of motion at the contact: over the first millimetre on either side.
      const Vector3d a = back.size() > 1 ? back[1] : back[0];
      const Vector3d b = on.size() > 1 ? on[1] : on[0];
      if ((b - a).norm() > 1e-9) {
        cl.approach_angle_deg =
            std::acos(std::clamp((b - a).normalized().dot(-n), -1.0, 1.0)) * 180 / M_PI;
      }
    }
    c.closes = c.closes && cl.contact_reached && cl.approach_m >= options_.delta_f - 1e-3 &&
               cl.overshoot_m >= options_.min_overshoot - 1e-4;
    c.closing.push_back(std::move(cl));
  }
  if (object) {
    // The hand at the approach start against the object: points along each capsule's axis (its
    // depth: radius plus how far the axis is inside, or radius minus how far outside) and on the
    // palm box's surface (a 5 mm grid).
    auto depth_of = [&](const Vector3d& p, double radius) {
      const double d = object->Distance(p);
      return object->Contains(p) ? radius + d : radius - d;
    };
    auto note = [&](double depth, const std::string& part) {
      if (depth > c.object_penetration_m) {
        c.object_penetration_m = depth;
        c.object_penetration_part = part;
      }
    };
    for (size_t i = 0; i < c.closing.size(); ++i) {
      const FingerClosing& cl = c.closing[i];
      if (!cl.contact_reached || cl.path.empty()) continue;
      const int f = placement_.fingers[i];
      const hand::IkResult start =
          hand::SolveIk(*model_, data_, f, T.inverse() * cl.path.front(), cl.q_contact, full);
      ++ik_solves_;
      for (const auto& cap : hand::PlaceCapsules(*model_, data_, f, start.q))
        if (!cap.palm_attached)
          note(CapsuleDepth(*object, T, cap),
               model_->fingers[static_cast<size_t>(f)].name + " at the approach start");
    }
    // Each fingertip touching at its contact (a sphere of the tip's radius, its centre one
    // radius out along the normal): where the surface is concave at the tip's scale it cuts
    // into the neighbouring surface, and the finger cannot touch there.
    for (size_t i = 0; i < positions.size() && i < c.tip_radii.size(); ++i) {
      const double r = c.tip_radii[i];
      if (!(r > 0) || !(normals[i].norm() > 0)) continue;
      note(depth_of(positions[i] + r * normals[i].normalized(), r),
           "the tip of " + model_->fingers[static_cast<size_t>(c.fingers[i])].name +
               " at its contact");
    }
    if (model_->palm.valid) {
      for (const Vector3d& local : model_->palm.SurfacePoints(0.005)) {
        const Vector3d p = T * local;
        if (object->Contains(p)) note(object->Distance(p), "palm at the approach start");
      }
    }
  }
  bool parked_clear = true;
  for (ParkedFinger& p : Park(c, object)) {
    const hand::Finger& fi = model_->fingers[static_cast<size_t>(p.finger)];
    parked_clear = parked_clear && p.table_clearance_m >= 0 && p.palm_distance_m >= 0 &&
                   p.finger_distance_m >= 0;
    if (-p.object_clearance_m > c.object_penetration_m) {
      c.object_penetration_m = -p.object_clearance_m;
      c.object_penetration_part = fi.name + " (not used, parked " + p.posture + ")";
    }
    c.parked.push_back(std::move(p));
  }
  c.collision_free = c.min_finger_distance_m >= options_.safety_distance &&
                     c.min_palm_distance_m >= options_.safety_distance &&
                     c.min_table_clearance_m >= 0 && parked_clear &&
                     c.object_penetration_m <= options_.max_object_penetration;
  c.shortfall = Shortfall(c);
  return c;
}

std::string HandBarrier::Shortfall(const HandCheck& c) const {
  std::vector<std::string> parts;
  auto name = [&](size_t i) { return model_->fingers[static_cast<size_t>(c.fingers[i])].name; };
  if (!c.reachable) {
    size_t worst = 0;
    for (size_t i = 1; i < c.margins.size(); ++i)
      if (c.margins[i].ik_residual_m > c.margins[worst].ik_residual_m) worst = i;
    parts.push_back(c.margins.empty()
                        ? "cannot reach every floating contact"
                        : "cannot reach the floating contact of " + name(worst) + " (IK residual " +
                              core::ToText(c.margins[worst].ik_residual_m) + " m)");
  }
  if (!c.within_limits) parts.push_back("leaves its joint limits");
  if (!c.collision_free) {
    if (c.object_penetration_m > options_.max_object_penetration) {
      parts.push_back("goes into the object (" + c.object_penetration_part + ", " +
                      core::ToText(c.object_penetration_m) + " m deep)");
    } else {
      std::string what;
      auto add = [&](const std::string& x) { what += (what.empty() ? "" : ", ") + x; };
      if (c.min_finger_distance_m < options_.safety_distance)
        add("fingers " + core::ToText(c.min_finger_distance_m) + " m apart");
      if (c.min_palm_distance_m < options_.safety_distance)
        add("a finger " + core::ToText(c.min_palm_distance_m) + " m from the palm");
      if (c.min_table_clearance_m < 0)
        add("a link " + core::ToText(-c.min_table_clearance_m) + " m under the table");
      for (const ParkedFinger& p : c.parked)
        if (p.table_clearance_m < 0 || p.palm_distance_m < 0 || p.finger_distance_m < 0)
          add("the parked finger " + model_->fingers[static_cast<size_t>(p.finger)].name);
      parts.push_back("collides (" + (what.empty() ? "fingers, palm or table" : what) + ")");
    }
  }
  if (!c.closes) {
    // The first finger that does not reach its contact; else the one that closes least.
    std::string part;
    for (size_t i = 0; i < c.closing.size() && part.empty(); ++i)
      if (!c.closing[i].contact_reached)
        part = "cannot close finger " + name(i) + " onto its contact (IK residual " +
               core::ToText(c.closing[i].contact_residual_m) + " m)";
    if (part.empty() && !c.closing.empty()) {
      size_t worst = 0;
      for (size_t i = 1; i < c.closing.size(); ++i)
        if (c.closing[i].overshoot_m + c.closing[i].approach_m <
            c.closing[worst].overshoot_m + c.closing[worst].approach_m)
          worst = i;
      part = "cannot close finger " + name(worst) + " along its approach (approach " +
             core::ToText(c.closing[worst].approach_m) + " m, closes " +
             core::ToText(c.closing[worst].overshoot_m) + " m past its contact)";
    }
    if (!part.empty()) parts.push_back(part);
  }
  std::string out;
  for (const std::string& p : parts) out += (out.empty() ? "" : "; ") + p;
  return out;
}

std::vector<ParkedFinger> HandBarrier::Park(const HandCheck& c, const mesh::MeshDistance* object) {
  if (placement_.fingers.size() == model_->fingers.size()) return {};  // every finger used
  std::vector<bool> used(model_->fingers.size(), false);
  for (int f : placement_.fingers) used[static_cast<size_t>(f)] = true;
  const Eigen::Isometry3d& T = placement_.T_world_palm;
  // The used fingers at their floating targets and at their contacts.
  std::vector<std::pair<int, std::vector<hand::PlacedCapsule>>> others;
  for (size_t i = 0; i < placement_.fingers.size(); ++i) {
    const int f = placement_.fingers[i];
    if (i < caps_.size() && !caps_[i].empty()) others.emplace_back(f, caps_[i]);
    if (i < c.closing.size() && c.closing[i].contact_reached)
      others.emplace_back(f, hand::PlaceCapsules(*model_, data_, f, c.closing[i].q_contact));
  }
  std::vector<ParkedFinger> out;
  for (int f = 0; f < static_cast<int>(model_->fingers.size()); ++f) {
    if (used[static_cast<size_t>(f)]) continue;
    const hand::Finger& fi = model_->fingers[static_cast<size_t>(f)];
    const auto candidates = fi.ParkingPostures();
    const VectorXd& zero = candidates[0].second;
    auto measure = [&](const std::string& name, const VectorXd& q) {
      ParkedFinger p;
      p.finger = f;
      p.posture = name;
      p.q = q;
      const std::vector<hand::PlacedCapsule> caps = hand::PlaceCapsules(*model_, data_, f, q);
      p.object_clearance_m = kInf;
      if (object)
        for (const auto& cap : caps)
          if (!cap.palm_attached)
            p.object_clearance_m = std::min(p.object_clearance_m, -CapsuleDepth(*object, T, cap));
      p.table_clearance_m = LinkTableClearance(caps);
      p.palm_distance_m = hand::FingerPalmDistance(*model_, caps);
      p.finger_distance_m = kInf;
      for (const auto& [g, other] : others)
        p.finger_distance_m =
            std::min(p.finger_distance_m, hand::FingerFingerDistance(*model_, f, caps, g, other));
      p.clearance_m = std::min(
          {p.object_clearance_m, p.table_clearance_m, p.palm_distance_m, p.finger_distance_m});
      return p;
    };
    ParkedFinger best;
    best.clearance_m = -kInf;
    for (const auto& [name, q] : candidates) {
      ParkedFinger p = measure(name, q);
      if (p.clearance_m > best.clearance_m + 1e-9) best = std::move(p);
    }
    // Then one joint at a time to its limits, zero or mid-range, while that clears the finger
    // further (two sweeps): a spread turned away from a used neighbour, a flexion curled away
    // from the object.
    for (int sweep = 0; sweep < 2; ++sweep) {
      bool moved = false;
      for (int k = 0; k < fi.dofs(); ++k) {
        for (const double v : {fi.Lower()[k], fi.Upper()[k], zero[k], fi.MidRange()[k]}) {
          if (v == best.q[k]) continue;
          VectorXd q = best.q;
          q[k] = v;
          const std::string name = best.posture.find("adjusted") == std::string::npos
                                       ? best.posture + ", adjusted"
                                       : best.posture;
          ParkedFinger p = measure(name, q);
          if (p.clearance_m > best.clearance_m + 1e-6) best = std::move(p), moved = true;
        }
      }
      if (!moved) break;
    }
    out.push_back(std::move(best));
  }
  return out;
}

}  // namespace visgrasp::grasp
