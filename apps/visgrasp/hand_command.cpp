// visgrasp hand: print a hand's fingers, joints, limits and workspace; --fk / --ik evaluate one
// finger.
#include <cstdio>
#include <map>
#include <memory>

#include "commands.hpp"
#include "visgrasp/core/error.hpp"
#include "visgrasp/hand/hand_model.hpp"
#include "visgrasp/hand/kinematics.hpp"

namespace visgrasp::cli {
namespace {

struct HandFlags {
  std::string hand = "radial4";
  std::string palm_link;
  std::vector<std::string> tips;
  std::string tip_point = "auto";
  int finger = -1;
  std::vector<double> fk;
  std::vector<double> ik;
};

void RunHand(const HandFlags& f) {
  hand::HandOptions o;
  o.palm_link = f.palm_link;
  o.finger_tips = f.tips;
  o.tip_point = f.tip_point == "origin"   ? hand::TipPoint::kLinkOrigin
                : f.tip_point == "sphere" ? hand::TipPoint::kCollisionSphere
                                          : hand::TipPoint::kAuto;
  const hand::HandModel h = hand::LoadHandByName(f.hand, o);
  if ((!f.fk.empty() || !f.ik.empty()) &&
      (f.finger < 0 || f.finger >= static_cast<int>(h.size()))) {
    core::ThrowInvalid(h.source, "--finger", std::to_string(f.finger),
                       "must name a finger 0.." + std::to_string(h.size() - 1));
  }
  hand::HandData d(h);
  if (!f.fk.empty()) {
    const hand::Finger& fi = h.fingers[static_cast<size_t>(f.finger)];
    if (static_cast<int>(f.fk.size()) != fi.dofs()) {
      core::ThrowInvalid(h.source, "--fk", std::to_string(f.fk.size()) + " values",
                         "finger " + fi.name + " has " + std::to_string(fi.dofs()) + " joints");
    }
    const Eigen::VectorXd q =
        Eigen::Map<const Eigen::VectorXd>(f.fk.data(), static_cast<long>(f.fk.size()));
    for (int i = 0; i < fi.dofs(); ++i) {
      const hand::Joint& j = fi.joints[static_cast<size_t>(fi.independent[static_cast<size_t>(i)])];
      if (q[i] < j.lower || q[i] > j.upper) {
        core::ThrowInvalid(
            h.source, "--fk " + j.name, core::ToText(q[i]),
            "outside the limits [" + core::ToText(j.lower) + ", " + core::ToText(j.upper) + "]");
      }
    }
    const Eigen::Vector3d p = hand::FingertipJacobian(h, d, f.finger, q);
    std::printf(
        "finger %d (%s): fingertip %.6f %.6f %.6f m (palm frame); inverse condition %.4f; "
        "joint-limit margin %.4f\n",
        f.finger, fi.name.c_str(), p.x(), p.y(), p.z(), hand::InverseConditionNumber(d.J),
        hand::JointLimitMargin(fi, q));
    return;
  }
  if (!f.ik.empty()) {
    if (f.ik.size() != 3)
      core::ThrowInvalid(h.source, "--ik", std::to_string(f.ik.size()) + " values",
                         "give x y z (palm frame, m)");
    const hand::Finger& fi = h.fingers[static_cast<size_t>(f.finger)];
    const hand::IkResult r =
        hand::SolveIk(h, d, f.finger, {f.ik[0], f.ik[1], f.ik[2]}, fi.MidRange());
    std::printf("finger %d (%s): IK %s, residual %.3f mm, %d iterations; q =", f.finger,
                fi.name.c_str(), hand::ToString(r.status), 1e3 * r.residual_m, r.iterations);
    for (int i = 0; i < r.q.size(); ++i) std::printf(" %.6f", r.q[i]);
    std::printf("\n");
    return;
  }
  std::printf("hand %s (%s): palm link %s, %zu fingers\n", h.name.c_str(), h.source.c_str(),
              h.palm_link.c_str(), h.size());
  for (const auto& leaf : h.leaves)
    std::printf("  leaf %-20s %s: %s\n", leaf.link.c_str(), leaf.finger ? "finger" : "not a finger",
                leaf.reason.c_str());
  std::printf(
      "palm box centre %.4f %.4f %.4f, half extents %.4f %.4f %.4f m; palm normal %.3f %.3f %.3f\n",
      h.palm.centre.x(), h.palm.centre.y(), h.palm.centre.z(), h.palm.half_extents.x(),
      h.palm.half_extents.y(), h.palm.half_extents.z(), h.palm_normal.x(), h.palm_normal.y(),
      h.palm_normal.z());
  if (h.palm.has_hull()) {
    std::printf(
        "palm hull (what the checks measure) %zu vertices, %zu triangles, %.0f %% of the box's "
        "volume\n",
        h.palm.hull_vertices.size(), h.palm.hull_triangles.size(),
        100 * h.palm.HullVolume() / (8 * h.palm.half_extents.prod()));
  } else {
    std::printf("palm hull: none (no palm collision geometry, or flat): the box stands in\n");
  }
  {
    std::vector<int> all(h.size());
    for (size_t i = 0; i < h.size(); ++i) all[i] = static_cast<int>(i);
    const hand::FingertipPolygon poly = hand::HandPolygon(h, all);
    if (poly.symmetric) {
      std::printf("fingertip polygon: radially symmetric (the paper's regular polygon)\n");
    } else {
      std::printf("fingertip polygon: not radially symmetric (hand-shaped grasps)%s%s\n",
                  poly.thumb >= 0 ? "; opposed thumb " : "",
                  poly.thumb >= 0 ? h.fingers[static_cast<size_t>(poly.thumb)].name.c_str() : "");
    }
  }
  {
    // Per pair of fingers: their capsule pairs that overlap in every configuration.
    std::map<std::pair<int, int>, int> touching;
    for (const hand::CapsulePair& p : h.touching_pairs) ++touching[{p.finger_a, p.finger_b}];
    for (const auto& [fingers, count] : touching)
      std::printf(
          "fingers %d and %d: %d capsule pair%s overlapping in every configuration (not a "
          "collision)\n",
          fingers.first, fingers.second, count, count == 1 ? "" : "s");
    for (const auto& [a, b] : h.separate_fingers)
      std::printf(
          "fingers %d and %d: side by side on parallel joints in slabs apart, never touching "
          "(no finger-finger clearance)\n",
          a, b);
  }
  for (size_t i = 0; i < h.size(); ++i) {
    const hand::Finger& fi = h.fingers[i];
    int attached = 0;
    for (const auto& c : fi.capsules) attached += c.palm_attached;
    if (attached > 0)
      std::printf(
          "finger %zu: %d capsule%s touching the palm in every configuration (not a "
          "collision)\n",
          i, attached, attached == 1 ? "" : "s");
    const hand::Workspace w = hand::FingerWorkspace(h, static_cast<int>(i), 5);
    std::printf(
        "finger %zu: %s, %zu joints (%d independent), base %.4f %.4f %.4f, tip point %.4f %.4f "
        "%.4f, tip radius %.4f m\n",
        i, fi.name.c_str(), fi.joints.size(), fi.dofs(), fi.base_palm.x(), fi.base_palm.y(),
        fi.base_palm.z(), fi.tip_point.x(), fi.tip_point.y(), fi.tip_point.z(), fi.tip_radius);
    for (const auto& j : fi.joints) {
      std::printf("  %-24s %-10s [%8.4f, %8.4f] velocity %.3g%s\n", j.name.c_str(),
                  j.type == hand::JointType::kPrismatic ? "prismatic" : "revolute", j.lower,
                  j.upper, j.velocity,
                  j.mimic_of >= 0
                      ? (" mimics " + fi.joints[static_cast<size_t>(j.mimic_of)].name).c_str()
                      : "");
    }
    std::printf(
        "  workspace x [%.4f, %.4f] y [%.4f, %.4f] z [%.4f, %.4f] m, reach %.4f..%.4f m from the "
        "base\n",
        w.min.x(), w.max.x(), w.min.y(), w.max.y(), w.min.z(), w.max.z(), w.reach_min, w.reach_max);
  }
}

}  // namespace

Command AddHandCommand(CLI::App& app, const Globals&) {
  auto f = std::make_shared<HandFlags>();
  auto* cmd = app.add_subcommand(
      "hand",
      "print a hand's fingers, joints, limits and workspace; --fk / --ik evaluate one finger");
  cmd->add_option("--hand", f->hand, "shipped hand (radial3, radial4) or a URDF file")
      ->capture_default_str();
  cmd->add_option("--palm-link", f->palm_link, "the palm link (default: the URDF's root)");
  cmd->add_option("--tips", f->tips,
                  "fingertip links, in finger order (default: found automatically)");
  cmd->add_option("--tip-point", f->tip_point,
                  "fingertip point: auto (collision sphere, else farthest collision centre), "
                  "origin (tip link origin), sphere (collision sphere centre)")
      ->check(CLI::IsMember({"auto", "origin", "sphere"}))
      ->capture_default_str();
  cmd->add_option("--finger", f->finger, "finger index for --fk and --ik");
  cmd->add_option("--fk", f->fk, "joint values of the finger's independent joints (rad, m)");
  cmd->add_option("--ik", f->ik, "fingertip target x y z in the palm frame (m)")->expected(3);
  return {cmd, [f] {
            RunHand(*f);
            return 0;
          }};
}

}  // namespace visgrasp::cli
