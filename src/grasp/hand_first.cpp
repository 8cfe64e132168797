#include "visgrasp/grasp/hand_first.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>

#include "internal/parallel.hpp"
#include "visgrasp/core/error.hpp"
#include "visgrasp/grasp/planner.hpp"
#include "visgrasp/mesh/mesh.hpp"

namespace visgrasp::grasp {
namespace {

using Eigen::Vector3d;

double Rho(const recon::Snapshot& s) {
  return std::max(eval::LargestDistance(s.positions, s.centre_of_mass), 1e-9);
}

// A finger joint counts as closing when it moves the fingertip towards the palm at least
// this much of its full speed (cos 72.5 degrees): a flexion does, a spread or a thumb's roll
// about its own axis barely does.
constexpr double kClosingShare = 0.3;

// m: a fingertip on the surface's patches after the secant steps (a fifth of the hand check's
// IK tolerance for fingers with fewer than 3 joints, which cannot reach a point off their path).
constexpr double kOnSurface = 2e-4;

// A placement before its fingers are scored.
struct Candidate {
  ClosedGrasp grasp;
  std::vector<double> t;  // per slot: where on its closing path the finger touched
  double proxy = 0;
  double epsilon = 0;
  int normal = 0;   // which approach direction
  int posture = 0;  // which set of closing paths
};

}  // namespace

Vector3d PalmFace(const hand::HandModel& model) {
  const Vector3d n = model.palm_normal.normalized();
  if (!model.palm.valid) return n;
  int best = 0;
  double best_score = -1;
  for (int k = 0; k < 3; ++k) {
    const double score = std::abs(n[k]) / std::max(model.palm.half_extents[k], 1e-6);
    if (score > best_score) best_score = score, best = k;
  }
  Vector3d e = Vector3d::Zero();
  e[best] = n[best] >= 0 ? 1 : -1;
  return e;
}

void ClosingOptions::Validate() const {
  core::Validator v("ClosingOptions");
  v.Require(rotations >= 1 && rotations <= 1000, "rotations", rotations, "must be in [1, 1000]")
      .Require(standoffs >= 1 && standoffs <= 100, "standoffs", standoffs, "must be in [1, 100]")
      .Require(std::isfinite(standoff_m) && standoff_m >= 0 && standoff_m <= 1, "standoff_m",
               standoff_m, "must be in [0, 1] m")
      .Require(std::isfinite(standoff_step_m) && standoff_step_m >= 0 && standoff_step_m <= 1,
               "standoff_step_m", standoff_step_m, "must be in [0, 1] m")
      .Require(closing_segments >= 2 && closing_segments <= 1000, "closing_segments",
               closing_segments, "must be in [2, 1000]")
      .Require(postures >= 1 && postures <= 100, "postures", postures, "must be in [1, 100]")
      .Require(keep >= 0 && keep <= 64, "keep", keep, "must be in [0, 64]")
      .Require(screened >= 0 && screened <= 100000, "screened", screened, "must be in [0, 100000]");
  v.Throw();
}

std::vector<FingerClosingPath> FingerClosingPaths(const hand::HandModel& model,
                                                  const std::vector<int>& fingers, int segments,
                                                  double posture) {
  hand::HandData data(model);
  // Closing curls a fingertip back towards the palm: towards the palm box's centre.
  const Vector3d palm = model.palm.valid ? model.palm.centre : Vector3d::Zero();
  std::vector<FingerClosingPath> out;
  for (size_t k = 0; k < fingers.size(); ++k) {
    const int f = fingers[k];
    const hand::Finger& fi = model.fingers[static_cast<size_t>(f)];
    FingerClosingPath p;
    p.finger = f;
    const Eigen::VectorXd q_mid = fi.MidRange(), lo = fi.Lower(), hi = fi.Upper();
    Vector3d d = palm - hand::FingertipJacobian(model, data, f, q_mid);
    if (d.norm() < 1e-9) d = -model.palm_normal;
    d.normalize();
    // The joints that do not close (spreads, a thumb's roll) at `posture` of their range.
    p.q_open = p.q_closed = lo + posture * (hi - lo);
    int strongest = -1;
    double strongest_share = 0;
    bool any = false;
    for (int j = 0; j < fi.dofs(); ++j) {
      const double speed = data.J.col(j).norm();
      if (!(speed > 1e-9)) continue;
      const double share = data.J.col(j).dot(d) / speed;
      if (std::abs(share) > std::abs(strongest_share)) strongest_share = share, strongest = j;
      if (std::abs(share) < kClosingShare) continue;
      any = true;
      p.q_open[j] = share > 0 ? lo[j] : hi[j];
      p.q_closed[j] = share > 0 ? hi[j] : lo[j];
    }
    if (!any && strongest >= 0) {
      p.q_open[strongest] = strongest_share > 0 ? lo[strongest] : hi[strongest];
      p.q_closed[strongest] = strongest_share > 0 ? hi[strongest] : lo[strongest];
    }
    for (int i = 0; i <= segments; ++i)
      p.tips.push_back(hand::FingertipPosition(model, data, f, p.At(double(i) / segments)));
    out.push_back(std::move(p));
  }
  return out;
}

std::vector<ClosedGrasp> CloseHandGrasps(
    const recon::Snapshot& s, const mesh::MeshDistance& object, const hand::HandModel& model,
    int n_f, const std::vector<Vector3d>& principal_axes,
    const std::optional<Eigen::Vector4d>& support, const vision::SilhouetteLookup* hull,
    const eval::QualityOptions& quality, const SearchOptions& search,
    const HandBarrierOptions& barrier, const ClosingOptions& o) {
  o.Validate();
  search.Validate();
  quality.Validate();
  barrier.Validate();
  if (o.keep == 0) return {};
  const std::vector<int> fingers = hand::ChooseFingers(model, n_f);
  const hand::FingertipPolygon polygon = hand::HandPolygon(model, fingers);
  // One set of closing paths per posture of the joints that do not close.
  std::vector<std::vector<FingerClosingPath>> postures;
  for (int k = 0; k < o.postures; ++k)
    postures.push_back(
        FingerClosingPaths(model, fingers, o.closing_segments, (k + 1.0) / (o.postures + 1.0)));
  const Vector3d com = s.centre_of_mass;
  const double rho = Rho(s);
  std::optional<Eigen::Vector4d> plane;
  if (support) plane = *support / support->head<3>().norm();
  auto height = [&](const Vector3d& x) {
    return plane ? plane->head<3>().dot(x) + (*plane)[3] : std::numeric_limits<double>::infinity();
  };
  // The palm box's corners (palm frame); without a box, the point placed on the axis.
  std::vector<Vector3d> corners;
  if (model.palm.valid) {
    for (int c = 0; c < 8; ++c) {
      const Vector3d sign((c & 1) ? 1 : -1, (c & 2) ? 1 : -1, (c & 4) ? 1 : -1);
      corners.push_back(model.palm.centre + sign.cwiseProduct(model.palm.half_extents));
    }
  } else {
    corners.push_back(polygon.centre_palm);
  }
  // The palm under the table: its hull's vertices (hand::PalmBox::Corners) as the hand check
  // measures it.
  const std::vector<Vector3d> palm_hull =
      model.palm.valid ? model.palm.Corners() : std::vector<Vector3d>{polygon.centre_palm};
  const Vector3d palm_normal = model.palm_normal.normalized();
  const Vector3d face = PalmFace(model);
  // The point of the palm placed on the approach's axis through the centre of mass: its face's
  // centre.
  const Vector3d face_centre =
      model.palm.valid ? Vector3d(model.palm.centre + face.cwiseProduct(model.palm.half_extents))
                       : polygon.centre_palm;
  // Per posture, the open hand's points (palm frame) and their radii: the palm box's corners and
  // face centres, each finger capsule's ends and middle at the open posture.
  std::vector<std::vector<std::pair<Vector3d, double>>> open_points(postures.size());
  {
    hand::HandData data(model);
    for (size_t pi = 0; pi < postures.size(); ++pi) {
      auto& pts = open_points[pi];
      for (const auto& c : corners) pts.emplace_back(c, 0.0);
      if (model.palm.valid) {
        for (int k = 0; k < 3; ++k)
          for (const double sign : {-1.0, 1.0}) {
            Vector3d x = model.palm.centre;
            x[k] += sign * model.palm.half_extents[k];
            pts.emplace_back(x, 0.0);
          }
      }
      for (const FingerClosingPath& fp : postures[pi])
        for (const auto& cap : hand::PlaceCapsules(model, data, fp.finger, fp.q_open))
          for (const Vector3d& x : {cap.a, Vector3d(0.5 * (cap.a + cap.b)), cap.b})
            pts.emplace_back(x, cap.radius);
    }
  }
  const size_t palm_points = corners.size() + (model.palm.valid ? 6 : 0);
  const double column = 4 * rho + 0.5;  // m: longer than any hand and object together
  std::vector<std::pair<Vector3d, int>> normals =
      SearchPlaneNormals(principal_axes, search.plane_normals);
  // Each approach direction on its own, in the worker threads; gathered in order.
  std::vector<std::vector<Candidate>> per_normal(normals.size());
  internal::ParallelFor(normals.size(), search.threads, [&](size_t ni) {
    Vector3d n = normals[ni].first;
    if (plane && n.dot(plane->head<3>()) < 0) n = -n;
    hand::HandData data(model);
    for (int family = 0; family < 2; ++family) {
      // Two ways to face the object: along the palm normal (the fingertips' mid-range side, a
      // fingertip grasp), or with the palm's face (a wrapping grasp).
      const Vector3d& axis = family == 0 ? palm_normal : face;
      const Vector3d& on_axis = family == 0 ? polygon.centre_palm : face_centre;
      const Eigen::Matrix3d R0 = Eigen::Quaterniond::FromTwoVectors(axis, -n).toRotationMatrix();
      for (int r = 0; r < o.rotations; ++r) {
        const double psi = 2 * M_PI * r / o.rotations;
        const Eigen::Matrix3d R = Eigen::AngleAxisd(psi, n).toRotationMatrix() * R0;
        for (size_t pi = 0; pi < postures.size(); ++pi) {
          const std::vector<FingerClosingPath>& paths = postures[pi];
          // GraspIt!'s approach: the open hand moved in along -n until it would touch (facing
          // with the palm normal, the palm alone: the fingertips then start beside the object);
          // `touch` is the placed point's height over the centre of mass along n.
          Eigen::Isometry3d T0 = Eigen::Isometry3d::Identity();
          T0.linear() = R;
          T0.translation() = com - R * on_axis;
          double touch = -std::numeric_limits<double>::infinity();
          const auto& pts = open_points[pi];
          const size_t count = family == 0 ? palm_points : pts.size();
          for (size_t k = 0; k < count; ++k) {
            const auto& [x, radius] = pts[k];
            const Vector3d w = T0 * x;
            const mesh::RayHit h = object.FirstHit(w + column * n, w - column * n);
            if (h.hit) touch = std::max(touch, n.dot(h.point - w) + radius);
          }
          if (!std::isfinite(touch)) continue;  // the hand passes beside the object
          for (int si = 0; si < o.standoffs; ++si) {
            const double standoff = o.standoff_m + si * o.standoff_step_m;
            Eigen::Isometry3d T = T0;
            T.translation() += n * (touch + standoff);
            bool ok = true;
            for (const auto& c : palm_hull) ok = ok && height(T * c) >= 0;
            if (!ok) continue;
            Candidate cand;
            ClosedGrasp& g = cand.grasp;
            g.placement.T_world_palm = T;
            g.placement.fingers = fingers;
            g.approach = n;
            g.rotation_rad = psi;
            g.standoff_m = standoff;
            for (size_t k = 0; k < paths.size() && ok; ++k) {
              const FingerClosingPath& fp = paths[k];
              bool hit = false;
              for (int i = 0; i < o.closing_segments && !hit; ++i) {
                const Vector3d a = T * fp.tips[static_cast<size_t>(i)];
                const Vector3d b = T * fp.tips[static_cast<size_t>(i) + 1];
                const mesh::RayHit h = object.FirstHit(a, b);
                if (!h.hit) continue;
                hit = true;
                // Entering from outside; above the table; not at the closing limit (the guarded
                // close goes on past the contact).
                const double length = (b - a).norm();
                const double t = (i + h.distance / length) / o.closing_segments;
                ok = (b - a).dot(h.normal) < 0 && height(h.point) >= search.table_clearance_m &&
                     t < 0.98;
                if (!ok) break;
                // The approach: backed off along its own path, the fingertip must clear the contact
                // by delta_f along the normal (the hand check traces the same).
                double back = 0;
                for (int k2 = 0; k2 <= i; ++k2)
                  back = std::max(back,
                                  (T * fp.tips[static_cast<size_t>(k2)] - h.point).dot(h.normal));
                ok = back >= barrier.delta_f;
                if (!ok) break;
                g.points.push_back(h.point);
                g.normals.push_back(h.normal);
                g.q.push_back(fp.At(t));
                cand.t.push_back(t);
              }
              ok = ok && hit;  // a finger that closes on nothing
            }
            if (!ok) continue;
            cand.proxy = InwardProxy(g.points, g.normals);
            cand.normal = static_cast<int>(ni);
            cand.posture = static_cast<int>(pi);
            per_normal[ni].push_back(std::move(cand));
          }
        }
      }
    }
  });
  std::vector<Candidate> all;
  for (auto& v : per_normal)
    for (auto& c : v) all.push_back(std::move(c));
  std::stable_sort(all.begin(), all.end(),
                   [](const Candidate& a, const Candidate& b) { return a.proxy > b.proxy; });
  // The fit below is tested on the candidates best by the proxy first, a batch at a time, until
  // enough fit: at most two per approach direction (the directions differ in what the hand
  // meets) in a batch, fewer as a direction's fits accumulate; at most `options.screened` in all.
  // Each finger on the surface, at its contact, by secant steps along its closing path on the
  // signed distance to the surface's bilinear patches (the planner's and the check's surface;
  // the chord hit is on the triangles); then the fit: the links at the contact posture (the
  // distal one aside: the hand check measures the fingertip's own fit) and at the approach start
  // no deeper in the object than the check allows, the approach and the close on past the
  // contact as long as the check asks, and the fingers clear of each other and of the palm.
  std::vector<Candidate> screened;
  std::vector<char> fits;
  const std::vector<Vector3d> palm_grid =
      model.palm.valid ? model.palm.SurfacePoints(0.01) : std::vector<Vector3d>{};
  eval::QualityOptions screen = quality;
  screen.cone_edges = std::min(4, quality.cone_edges);
  hand::IkOptions start_ik = barrier.ik;
  start_ik.restarts = 0;
  auto fit = [&](Candidate& cand) -> bool {
    ClosedGrasp& g = cand.grasp;
    const std::vector<FingerClosingPath>& paths = postures[static_cast<size_t>(cand.posture)];
    hand::HandData data(model);
    const Eigen::Isometry3d& T = g.placement.T_world_palm;
    for (size_t k = 0; k < g.points.size(); ++k) {
      const FingerClosingPath& fp = paths[k];
      auto signed_distance = [&](double t, ContactFrame* at) {
        const Vector3d tip = T * hand::FingertipPosition(model, data, fp.finger, fp.At(t));
        *at = EvaluateContact(s, ProjectContact(s, tip));
        return (tip - at->position).dot(at->normal);
      };
      const double dt = 1.0 / o.closing_segments;
      double t0 = std::max(0.0, cand.t[k] - dt), t1 = std::min(1.0, cand.t[k] + 0.25 * dt);
      ContactFrame f0, f1;
      double s0 = signed_distance(t0, &f0), s1 = signed_distance(t1, &f1);
      for (int it = 0; it < 12 && std::abs(s1) > 1e-6 && s1 != s0; ++it) {
        const double t2 = std::clamp(t1 - s1 * (t1 - t0) / (s1 - s0), 0.0, 1.0);
        t0 = t1, s0 = s1;
        t1 = t2;
        s1 = signed_distance(t1, &f1);
      }
      // A contact the surface's grid coordinates cannot hold (the caps about the grid's poles
      // have none: their points project onto the first parallel) is not a floating contact.
      const Vector3d tip = T * hand::FingertipPosition(model, data, fp.finger, fp.At(t1));
      if ((tip - f1.position).norm() > kOnSurface) return false;
      g.points[k] = f1.position;
      g.normals[k] = f1.normal;
      g.q[k] = fp.At(t1);
      cand.t[k] = t1;
    }
    double deepest = 0;
    bool above = true;  // every link above the table
    auto depth = [&](const std::vector<hand::PlacedCapsule>& caps, int skip_link) {
      for (const auto& cap : caps) {
        const Vector3d a = T * cap.a, b = T * cap.b;
        above = above && height(a) >= cap.radius && height(b) >= cap.radius;
        if (cap.palm_attached || cap.link == skip_link) continue;
        const int steps = std::max(1, static_cast<int>(std::ceil((b - a).norm() / 0.003)));
        for (int i = 0; i <= steps; ++i) {
          const Vector3d x = a + (b - a) * (static_cast<double>(i) / steps);
          const double d = object.Distance(x);
          deepest = std::max(deepest, object.Contains(x) ? cap.radius + d : cap.radius - d);
        }
      }
    };
    std::vector<std::vector<hand::PlacedCapsule>> at_contact(g.q.size()), at_start(g.q.size());
    bool overshoots = true;
    for (size_t k = 0; k < g.q.size() && deepest <= barrier.max_object_penetration && overshoots;
         ++k) {
      at_contact[k] = hand::PlaceCapsules(model, data, paths[k].finger, g.q[k]);
      int distal = -1;
      for (const auto& cap : at_contact[k]) distal = std::max(distal, cap.link);
      depth(at_contact[k], distal);
      // The approach and the guarded close as the hand check traces them (hand::TraceClosing
      // along the normal from the contact posture): delta_f back, min_overshoot on past the
      // contact; the links at the approach start, where the check also measures the clearances.
      const Vector3d n_palm = (T.linear().transpose() * g.normals[k]).normalized();
      const std::vector<Vector3d> back =
          hand::TraceClosing(model, data, paths[k].finger, g.q[k], n_palm, barrier.delta_f);
      const std::vector<Vector3d> on = hand::TraceClosing(model, data, paths[k].finger, g.q[k],
                                                          -n_palm, barrier.min_overshoot + 1e-3);
      overshoots = overshoots &&
                   (back.back() - back.front()).dot(n_palm) >= barrier.delta_f - 1e-3 &&
                   (on.back() - on.front()).dot(-n_palm) >= barrier.min_overshoot;
      const hand::IkResult start =
          hand::SolveIk(model, data, paths[k].finger, back.back(), g.q[k], start_ik);
      at_start[k] = hand::PlaceCapsules(model, data, paths[k].finger, start.q);
      depth(at_start[k], -1);
    }
    // The palm, points 1 cm apart over its hull (the approach above tested a few of its box).
    if (model.palm.valid && deepest <= barrier.max_object_penetration) {
      for (const Vector3d& local : palm_grid) {
        const Vector3d x = T * local;
        if (object.Contains(x)) deepest = std::max(deepest, object.Distance(x));
      }
    }
    if (deepest > barrier.max_object_penetration || !above || !overshoots) return false;
    // Fingers and palm clear of each other at the contact postures and at the approach start
    // (where the hand check measures a finger with fewer than 3 joints).
    for (const auto* caps : {&at_contact, &at_start}) {
      for (size_t a = 0; a < caps->size(); ++a) {
        if (hand::FingerPalmDistance(model, (*caps)[a]) < barrier.safety_distance) return false;
        for (size_t b = a + 1; b < caps->size(); ++b)
          if (hand::FingerFingerDistance(model, paths[a].finger, (*caps)[a], paths[b].finger,
                                         (*caps)[b]) < barrier.safety_distance)
            return false;
      }
    }
    std::vector<Vector3d> inward;
    for (const auto& x : g.normals) inward.push_back(-x);
    cand.epsilon =
        eval::QualityOfWrenches(eval::ContactWrenches(g.points, inward, com, rho, screen)).epsilon;
    return true;
  };
  {
    const size_t batch = static_cast<size_t>(8 * o.keep), wanted = static_cast<size_t>(3 * o.keep);
    std::vector<int> fitted(normals.size(), 0);
    std::vector<char> taken(all.size(), 0);
    size_t next = 0, fit_count = 0;
    while (fit_count < wanted && screened.size() < static_cast<size_t>(o.screened)) {
      std::vector<int> in_batch = fitted;
      const size_t first = screened.size();
      for (size_t c = next; c < all.size() && screened.size() - first < batch &&
                            screened.size() < static_cast<size_t>(o.screened);
           ++c) {
        if (taken[c] || in_batch[static_cast<size_t>(all[c].normal)] >= 2) continue;
        ++in_batch[static_cast<size_t>(all[c].normal)];
        taken[c] = 1;
        screened.push_back(std::move(all[c]));
      }
      while (next < all.size() && taken[next]) ++next;
      if (screened.size() == first) break;
      fits.resize(screened.size(), 0);
      internal::ParallelFor(screened.size() - first, search.threads,
                            [&](size_t j) { fits[first + j] = fit(screened[first + j]) ? 1 : 0; });
      for (size_t j = first; j < screened.size(); ++j)
        if (fits[j]) ++fit_count, ++fitted[static_cast<size_t>(screened[j].normal)];
    }
  }
  std::vector<size_t> idx;
  for (size_t j = 0; j < screened.size(); ++j)
    if (fits[j]) idx.push_back(j);
  std::stable_sort(idx.begin(), idx.end(),
                   [&](size_t a, size_t b) { return screened[a].epsilon > screened[b].epsilon; });
  idx.resize(std::min(idx.size(), static_cast<size_t>(3 * o.keep)));
  std::vector<ClosedGrasp> scored(idx.size());
  internal::ParallelFor(idx.size(), search.threads, [&](size_t j) {
    ClosedGrasp& g = scored[j];
    g = std::move(screened[idx[j]].grasp);
    g.score = ScoreGrasp(s, g.points, g.normals, hull, screen, search);
  });
  return DistinctBest(std::move(scored), static_cast<size_t>(o.keep));
}

}  // namespace visgrasp::grasp
