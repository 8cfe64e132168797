#include "visgrasp/hand/kinematics.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <kdl/chain.hpp>
#include <kdl/chainfksolverpos_recursive.hpp>
#include <kdl/frames.hpp>
#include <kdl/jntarray.hpp>
#include <limits>

#include "visgrasp/core/error.hpp"

namespace visgrasp::hand {
namespace {

Eigen::Isometry3d Motion(const Joint& j, double q) {
  Eigen::Isometry3d M = Eigen::Isometry3d::Identity();
  if (j.type == JointType::kPrismatic) {
    M.translation() = q * j.axis;
  } else {
    M.linear() = Eigen::AngleAxisd(q, j.axis).toRotationMatrix();
  }
  return M;
}

// Forward kinematics from the independent q: fills d.frames, returns the fingertip.
Eigen::Vector3d Forward(const Finger& f, HandData& d, const Eigen::VectorXd& q) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  for (size_t k = 0; k < f.joints.size(); ++k) {
    T = T * f.joints[k].origin * Motion(f.joints[k], f.JointValue(q, static_cast<int>(k)));
    d.frames[k] = T;
  }
  return T * (f.tip_origin * f.tip_point);
}

// The fingertip Jacobian (independent joints, mimics folded in) into d.J from the frames the last
// Forward call left, p being the fingertip it returned.
void JacobianOfFrames(const Finger& f, HandData& d, const Eigen::Vector3d& p) {
  const int n = static_cast<int>(f.joints.size());
  if (d.J.cols() != f.dofs()) d.J.resize(3, f.dofs());
  d.J.setZero();
  for (int k = 0; k < n; ++k) {
    const Joint& j = f.joints[k];
    const Eigen::Vector3d z = d.frames[k].linear() * j.axis;
    const Eigen::Vector3d col = j.type == JointType::kPrismatic
                                    ? z
                                    : Eigen::Vector3d(z.cross(p - d.frames[k].translation()));
    const int s = f.Slot(k);
    if (s >= 0) {
      d.J.col(s) += col;
    } else {
      d.J.col(f.Slot(j.mimic_of)) += j.multiplier * col;
    }
  }
}

const Finger& FingerOf(const HandModel& m, int f) {
  VISGRASP_ASSERT(f >= 0 && f < static_cast<int>(m.fingers.size()));
  return m.fingers[static_cast<size_t>(f)];
}

void CheckSize(const Finger& f, const Eigen::VectorXd& q) {
  if (q.size() != f.dofs()) {
    core::ThrowInvalid("", "finger " + f.name + " q", std::to_string(q.size()) + " values",
                       "wrong size: expected " + std::to_string(f.dofs()));
  }
}

}  // namespace

Eigen::Vector3d FingertipPosition(const HandModel& model, HandData& data, int fi,
                                  const Eigen::VectorXd& q) {
  const Finger& f = FingerOf(model, fi);
  CheckSize(f, q);
  return Forward(f, data, q);
}

Eigen::Vector3d FingertipJacobian(const HandModel& model, HandData& data, int fi,
                                  const Eigen::VectorXd& q) {
  const Finger& f = FingerOf(model, fi);
  CheckSize(f, q);
  const Eigen::Vector3d p = Forward(f, data, q);
  JacobianOfFrames(f, data, p);
  return p;
}

Eigen::Vector3d FingertipPositionKdl(const HandModel& model, int fi, const Eigen::VectorXd& q) {
  const Finger& f = FingerOf(model, fi);
  CheckSize(f, q);
  auto frame = [](const Eigen::Isometry3d& T) {
    const Eigen::Matrix3d& R = T.linear();
    return KDL::Frame(KDL::Rotation(R(0, 0), R(0, 1), R(0, 2), R(1, 0), R(1, 1), R(1, 2), R(2, 0),
                                    R(2, 1), R(2, 2)),
                      KDL::Vector(T.translation().x(), T.translation().y(), T.translation().z()));
  };
  KDL::Chain chain;
  for (const Joint& j : f.joints) {
    const KDL::Frame O = frame(j.origin);
    const KDL::Vector axis = O.M * KDL::Vector(j.axis.x(), j.axis.y(), j.axis.z());
    const KDL::Joint::JointType type =
        j.type == JointType::kPrismatic ? KDL::Joint::TransAxis : KDL::Joint::RotAxis;
    chain.addSegment(KDL::Segment(j.name, KDL::Joint(j.name, O.p, axis, type), O));
  }
  Eigen::Isometry3d tip = f.tip_origin;
  tip.translation() += f.tip_origin.linear() * f.tip_point;
  chain.addSegment(KDL::Segment("tip", KDL::Joint(KDL::Joint::None), frame(tip)));
  const Eigen::VectorXd full = f.Expand(q);
  KDL::JntArray jq(chain.getNrOfJoints());
  for (unsigned i = 0; i < chain.getNrOfJoints(); ++i) jq(i) = full[static_cast<int>(i)];
  KDL::ChainFkSolverPos_recursive fk(chain);
  KDL::Frame out;
  fk.JntToCart(jq, out);
  return {out.p.x(), out.p.y(), out.p.z()};
}

const char* ToString(IkStatus s) { return s == IkStatus::kConverged ? "converged" : "unreachable"; }

void IkOptions::Validate() const {
  core::Validator v("IkOptions");
  v.Require(tolerance > 0, "tolerance", tolerance, "must be > 0 m")
      .Require(max_iterations >= 1, "max_iterations", max_iterations, "must be >= 1")
      .Require(restarts >= 0, "restarts", restarts, "must be >= 0")
      .Require(damping > 0, "damping", damping, "must be > 0");
  v.Throw();
}

namespace {

// One damped-least-squares descent from q (in place); returns the residual.
double Descend(const HandModel& model, HandData& d, int fi, const Eigen::Vector3d& target,
               Eigen::VectorXd& q, const Eigen::VectorXd& lo, const Eigen::VectorXd& hi,
               const IkOptions& o, int* iterations) {
  const Finger& f = FingerOf(model, fi);
  double lambda = o.damping;
  Eigen::Vector3d p;
  if (d.start_finger == fi && d.start_q.size() == q.size() && d.start_q == q) {
    p = d.start_p;  // the same values FingertipJacobian gives (the frames are not restored)
    d.J = d.start_J;
  } else {
    p = FingertipJacobian(model, d, fi, q);
    d.start_finger = fi;
    d.start_q = q;
    d.start_p = p;
    d.start_J = d.J;
  }
  double err = (target - p).norm();
  for (int it = 0; it < o.max_iterations && err > o.tolerance; ++it) {
    ++*iterations;
    const Eigen::Vector3d e = target - p;
    const Eigen::VectorXd dq = DampedLeastSquaresStep(d.J, e, q, lo, hi, {lambda, 0.0});
    Eigen::VectorXd qn = (q + dq).cwiseMax(lo).cwiseMin(hi);
    const Eigen::Vector3d pn = FingertipPosition(model, d, fi, qn);
    const double en = (target - pn).norm();
    if (en < err) {
      q = qn;
      p = pn;
      JacobianOfFrames(f, d, p);  // the frames are qn's
      err = en;
      lambda = std::max(lambda * 0.3, 1e-9);
    } else {
      // d.J is still q's (the step only read it); the frames are left at qn.
      lambda *= 5;
      if (lambda > 10) break;
    }
  }
  return err;
}

}  // namespace

IkResult SolveIkClosest(const HandModel& model, HandData& d, int f, const Eigen::Vector3d& target,
                        const Eigen::VectorXd& q0, const IkOptions& o, double accept) {
  IkResult r = SolveIk(model, d, f, target, q0, o);
  if (r.status == IkStatus::kConverged || !(accept > o.tolerance)) return r;
  IkOptions loose = o;
  loose.tolerance = accept;
  return SolveIk(model, d, f, target, r.q, loose);
}

IkResult SolveIk(const HandModel& model, HandData& d, int fi, const Eigen::Vector3d& target,
                 const Eigen::VectorXd& q0, const IkOptions& o) {
  const Finger& f = FingerOf(model, fi);
  CheckSize(f, q0);
  const Eigen::VectorXd lo = f.Lower(), hi = f.Upper();
  IkResult best;
  best.residual_m = std::numeric_limits<double>::infinity();
  // Whatever happens below (a target at infinity or NaN gives NaN residuals that never beat
  // infinity), the result holds a configuration of the finger's size within its limits.
  best.q = q0.cwiseMax(lo).cwiseMin(hi);
  best.status = IkStatus::kUnreachable;
  if (!target.allFinite()) return best;
  for (int attempt = 0; attempt <= o.restarts; ++attempt) {
    Eigen::VectorXd q;
    if (attempt == 0) {
      q = q0.cwiseMax(lo).cwiseMin(hi);
    } else {
      // Deterministic spread seeds: a Halton-like sequence over the joint box.
      q.resize(f.dofs());
      static const int primes[8] = {2, 3, 5, 7, 11, 13, 17, 19};
      for (int i = 0; i < f.dofs(); ++i) {
        double x = 0, base = 1.0 / primes[i % 8];
        for (int k = attempt; k > 0; k /= primes[i % 8], base /= primes[i % 8])
          x += (k % primes[i % 8]) * base;
        q[i] = lo[i] + (0.1 + 0.8 * x) * (hi[i] - lo[i]);
      }
    }
    const double err = Descend(model, d, fi, target, q, lo, hi, o, &best.iterations);
    if (err < best.residual_m) {
      best.residual_m = err;
      best.q = q;
    }
    if (best.residual_m <= o.tolerance) break;
  }
  best.status = best.residual_m <= o.tolerance ? IkStatus::kConverged : IkStatus::kUnreachable;
  return best;
}

std::vector<Eigen::Vector3d> TraceClosing(const HandModel& model, HandData& d, int fi,
                                          const Eigen::VectorXd& q0,
                                          const Eigen::Vector3d& direction, double length,
                                          double step) {
  VISGRASP_ASSERT(step > 0 && length >= 0);
  const Finger& f = FingerOf(model, fi);
  CheckSize(f, q0);
  const Eigen::Vector3d u = direction.normalized();
  IkOptions o;
  o.tolerance = 1e-6;
  o.max_iterations = 20;
  o.restarts = 0;
  Eigen::VectorXd q = q0.cwiseMax(f.Lower()).cwiseMin(f.Upper());
  Eigen::Vector3d p = FingertipPosition(model, d, fi, q);
  std::vector<Eigen::Vector3d> tips{p};
  // A finger with 3 or more joints follows the line or stops where it cannot (a limit).
  const bool full = f.dofs() >= 3;
  double advanced = 0;
  while (advanced < length - 1e-6) {
    const double h = std::min(step, length - advanced);
    const IkResult r = SolveIk(model, d, fi, p + h * u, q, o);
    const Eigen::Vector3d pn = FingertipPosition(model, d, fi, r.q);
    const double a = (pn - p).dot(u);
    if (a < 0.25 * h || (full && r.residual_m > 1e-5)) break;
    advanced += a;
    p = pn;
    q = r.q;
    tips.push_back(p);
  }
  return tips;
}

Eigen::VectorXd DampedLeastSquaresStep(Eigen::Matrix<double, 3, Eigen::Dynamic> J,
                                       const Eigen::Vector3d& v, const Eigen::VectorXd& q,
                                       const Eigen::VectorXd& lo, const Eigen::VectorXd& hi,
                                       const DlsDamping& damping) {
  Eigen::VectorXd dq;
  for (int pass = 0; pass < 2; ++pass) {
    const Eigen::Matrix3d A = J * J.transpose();
    double lambda2 = damping.lambda * damping.lambda;
    if (damping.singular_threshold > 0) {
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es;
      es.computeDirect(A, Eigen::EigenvaluesOnly);
      const double smax = std::sqrt(std::max(es.eigenvalues()[2], 0.0));
      const double smin = std::sqrt(std::max(es.eigenvalues()[0], 0.0));
      const double eps = damping.singular_threshold * std::max(smax, 1e-12);
      lambda2 =
          smin < eps ? (1 - (smin / eps) * (smin / eps)) * damping.lambda * damping.lambda : 0.0;
    }
    dq = J.transpose() * (A + lambda2 * Eigen::Matrix3d::Identity()).ldlt().solve(v);
    bool froze = false;
    for (int k = 0; k < dq.size(); ++k) {
      const bool out_lo = q[k] <= lo[k] + 1e-12 && dq[k] < 0;
      const bool out_hi = q[k] >= hi[k] - 1e-12 && dq[k] > 0;
      if ((out_lo || out_hi) && J.col(k).squaredNorm() > 0) {
        J.col(k).setZero();
        froze = true;
      }
    }
    if (!froze) break;
  }
  return dq;
}

double InverseConditionNumber(const Eigen::Matrix<double, 3, Eigen::Dynamic>& J) {
  if (J.cols() == 0) return 0;
  // Singular values from the eigenvalues of the smaller Gram matrix (closed form for 3 x 3).
  double lo = 0, hi = 0;
  if (J.cols() >= 3) {
    const Eigen::Matrix3d A = J * J.transpose();
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es;
    es.computeDirect(A, Eigen::EigenvaluesOnly);
    lo = es.eigenvalues()[0];
    hi = es.eigenvalues()[2];
  } else if (J.cols() == 2) {
    // The 2 x 2 Gram matrix [a b; b c]: eigenvalues (a + c)/2 -+ sqrt(((a - c)/2)^2 + b^2).
    const double a = J.col(0).squaredNorm(), b = J.col(0).dot(J.col(1)), c = J.col(1).squaredNorm();
    const double mean = 0.5 * (a + c), radius = std::hypot(0.5 * (a - c), b);
    lo = mean - radius;
    hi = mean + radius;
  } else {
    lo = hi = J.col(0).squaredNorm();
  }
  if (!(hi > 0)) return 0;
  return std::sqrt(std::max(lo, 0.0) / hi);
}

double JointLimitMargin(const Finger& f, const Eigen::VectorXd& q) {
  double m = 1;
  for (int i = 0; i < f.dofs(); ++i) {
    const Joint& j = f.joints[f.independent[i]];
    const double range = j.upper - j.lower;
    if (!(range > 0)) continue;
    m = std::min(m, 2 * std::min(q[i] - j.lower, j.upper - q[i]) / range);
  }
  return std::clamp(m, 0.0, 1.0);
}

std::vector<PlacedCapsule> PlaceCapsules(const HandModel& model, HandData& d, int fi,
                                         const Eigen::VectorXd& q) {
  FingertipPosition(model, d, fi, q);
  return PlaceCapsulesAtFrames(model, d, fi);
}

std::vector<PlacedCapsule> PlaceCapsulesAtFrames(const HandModel& model, const HandData& d,
                                                 int fi) {
  const Finger& f = FingerOf(model, fi);
  std::vector<PlacedCapsule> out;
  out.reserve(f.capsules.size());
  for (const auto& c : f.capsules) {
    const Eigen::Isometry3d& T = d.frames[static_cast<size_t>(c.link)];
    out.push_back({T * c.a, T * c.b, c.radius, c.link, c.palm_attached});
  }
  return out;
}

double SegmentDistance(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1,
                       const Eigen::Vector3d& q0, const Eigen::Vector3d& q1) {
  // Closest points of two segments (Ericson, Real-Time Collision Detection, 5.1.9).
  const Eigen::Vector3d d1 = p1 - p0, d2 = q1 - q0, r = p0 - q0;
  const double a = d1.squaredNorm(), e = d2.squaredNorm(), f = d2.dot(r);
  double s = 0, t = 0;
  if (a <= 1e-18 && e <= 1e-18) return r.norm();
  if (a <= 1e-18) {
    t = std::clamp(f / e, 0.0, 1.0);
  } else {
    const double c = d1.dot(r);
    if (e <= 1e-18) {
      s = std::clamp(-c / a, 0.0, 1.0);
    } else {
      const double b = d1.dot(d2), denom = a * e - b * b;
      s = denom > 1e-18 ? std::clamp((b * f - c * e) / denom, 0.0, 1.0) : 0.0;
      t = (b * s + f) / e;
      if (t < 0) {
        t = 0;
        s = std::clamp(-c / a, 0.0, 1.0);
      } else if (t > 1) {
        t = 1;
        s = std::clamp((b - c) / a, 0.0, 1.0);
      }
    }
  }
  return ((p0 + s * d1) - (q0 + t * d2)).norm();
}

namespace {

// A capsule's bounding sphere: its segment's midpoint, half its length plus its radius.
struct Bound {
  Eigen::Vector3d centre;
  double extent;
};
Bound BoundOf(const PlacedCapsule& x) {
  return {0.5 * (x.a + x.b), 0.5 * (x.b - x.a).norm() + x.radius};
}

// The bounding spheres give a lower bound of two capsules' surface distance, |c_x - c_y| - e_x -
// e_y; less 1 nm for rounding, a pair whose bound is at least the smallest distance so far cannot
// lower it and is not measured (the minimum is the same).
bool CannotBeCloser(const Bound& x, const Bound& y, double best) {
  if (!(best < std::numeric_limits<double>::infinity())) return false;
  const double r = x.extent + y.extent + best + 1e-9;
  return r <= 0 || (x.centre - y.centre).squaredNorm() >= r * r;
}

// The smallest surface distance over the pairs of a and b that `skip` does not exclude.
template <typename Skip>
double SmallestDistance(const std::vector<PlacedCapsule>& a, const std::vector<PlacedCapsule>& b,
                        Skip skip) {
  double best = std::numeric_limits<double>::infinity();
  std::vector<Bound> bb(b.size());
  for (size_t j = 0; j < b.size(); ++j) bb[j] = BoundOf(b[j]);
  for (size_t i = 0; i < a.size(); ++i) {
    const Bound ba = BoundOf(a[i]);
    for (size_t j = 0; j < b.size(); ++j) {
      if (skip(i, j) || CannotBeCloser(ba, bb[j], best)) continue;
      best = std::min(best,
                      SegmentDistance(a[i].a, a[i].b, b[j].a, b[j].b) - a[i].radius - b[j].radius);
    }
  }
  return best;
}

}  // namespace

double FingerFingerDistance(const std::vector<PlacedCapsule>& a,
                            const std::vector<PlacedCapsule>& b) {
  return SmallestDistance(a, b, [](size_t, size_t) { return false; });
}

double FingerFingerDistance(const HandModel& model, int fa, const std::vector<PlacedCapsule>& a,
                            int fb, const std::vector<PlacedCapsule>& b) {
  if (model.Separate(fa, fb)) return std::numeric_limits<double>::infinity();
  return SmallestDistance(a, b, [&](size_t i, size_t j) {
    return !model.touching_pairs.empty() &&
           model.Touching(fa, static_cast<int>(i), fb, static_cast<int>(j));
  });
}

double FingerPalmDistance(const HandModel& model, const std::vector<PlacedCapsule>& finger) {
  if (!model.palm.valid) return std::numeric_limits<double>::infinity();
  double best = std::numeric_limits<double>::infinity();
  auto box_distance = [&](const Eigen::Vector3d& p) {
    return ((p - model.palm.centre).cwiseAbs() - model.palm.half_extents).cwiseMax(0.0).norm();
  };
  for (const auto& c : finger) {
    // The first links sit on the palm (a knuckle, the proximal phalanx at its joint): a capsule
    // of link 0 or 1 with an end touching the palm is attached, not colliding.
    const double attach = c.radius + 0.002;
    if (c.link <= 1 && std::min(box_distance(c.a), box_distance(c.b)) <= attach) continue;
    if (c.palm_attached) continue;  // touches the palm in every configuration (hand_model.hpp)
    // Measured to the palm's hull (the box when it has none), never closer than the box: a
    // point whose box distance cannot beat the best so far is not measured further.
    for (int k = 0; k <= 8; ++k) {
      const Eigen::Vector3d x = c.a + (c.b - c.a) * (k / 8.0);
      if (box_distance(x) - c.radius >= best) continue;
      best = std::min(best, std::max(model.palm.SignedDistance(x), 0.0) - c.radius);
    }
  }
  return best;
}

Workspace FingerWorkspace(const HandModel& model, int fi, int samples) {
  const Finger& f = FingerOf(model, fi);
  HandData d(model);
  Workspace w;
  w.min = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  w.max = -w.min;
  w.reach_min = std::numeric_limits<double>::infinity();
  const Eigen::VectorXd lo = f.Lower(), hi = f.Upper();
  const int n = f.dofs();
  long total = 1;
  for (int i = 0; i < n; ++i) total *= samples;
  Eigen::VectorXd q(n);
  for (long idx = 0; idx < total; ++idx) {
    long r = idx;
    for (int i = 0; i < n; ++i) {
      q[i] = lo[i] + (hi[i] - lo[i]) * (r % samples) / (samples - 1.0);
      r /= samples;
    }
    const Eigen::Vector3d p = FingertipPosition(model, d, fi, q);
    w.min = w.min.cwiseMin(p);
    w.max = w.max.cwiseMax(p);
    const double reach = (p - f.base_palm).norm();
    w.reach_min = std::min(w.reach_min, reach);
    w.reach_max = std::max(w.reach_max, reach);
  }
  return w;
}

namespace {

// Natural fingertips (mid-range) in the palm plane, as 2-D points about -palm_normal.
std::vector<Eigen::Vector2d> NaturalTips(const HandModel& model) {
  const Eigen::Vector3d a = -model.palm_normal.normalized();
  const Eigen::Vector3d ex = a.unitOrthogonal(), ey = a.cross(ex);
  HandData data(model);
  std::vector<Eigen::Vector2d> out;
  for (int f = 0; f < static_cast<int>(model.fingers.size()); ++f) {
    const Eigen::Vector3d p =
        FingertipPosition(model, data, f, model.fingers[static_cast<size_t>(f)].MidRange());
    out.emplace_back(p.dot(ex), p.dot(ey));
  }
  return out;
}

std::vector<double> AzimuthsAboutCentroid(const std::vector<Eigen::Vector2d>& tips,
                                          const std::vector<int>& ids) {
  Eigen::Vector2d c = Eigen::Vector2d::Zero();
  for (int f : ids) c += tips[static_cast<size_t>(f)];
  c /= std::max<size_t>(1, ids.size());
  std::vector<double> out;
  for (int f : ids) {
    const Eigen::Vector2d d = tips[static_cast<size_t>(f)] - c;
    out.push_back(std::atan2(d.y(), d.x()));
  }
  return out;
}

// Largest deviation of the sorted azimuth gaps from 2 pi / n.
double Irregularity(std::vector<double> az) {
  std::sort(az.begin(), az.end());
  const size_t n = az.size();
  double worst = 0;
  for (size_t i = 0; i < n; ++i) {
    const double gap = (i + 1 < n ? az[i + 1] : az[0] + 2 * M_PI) - az[i];
    worst = std::max(worst, std::abs(gap - 2 * M_PI / static_cast<double>(n)));
  }
  return worst;
}

}  // namespace

FingertipPolygon HandPolygon(const HandModel& model, const std::vector<int>& fingers) {
  FingertipPolygon out;
  const std::vector<Eigen::Vector2d> tips = NaturalTips(model);
  std::vector<int> all(model.fingers.size());
  for (size_t f = 0; f < all.size(); ++f) all[f] = static_cast<int>(f);
  out.symmetric = all.size() < 2 || Irregularity(AzimuthsAboutCentroid(tips, all)) <=
                                        kSymmetryToleranceDeg * M_PI / 180;
  out.azimuths = AzimuthsAboutCentroid(tips, fingers);
  for (int f : fingers) out.points.push_back(tips[static_cast<size_t>(f)]);
  out.centre_palm = model.palm.centre;
  if (!out.symmetric && !fingers.empty()) {
    const Eigen::Vector3d a = -model.palm_normal.normalized();
    const Eigen::Vector3d ex = a.unitOrthogonal(), ey = a.cross(ex);
    Eigen::Vector2d c = Eigen::Vector2d::Zero();
    for (const auto& p : out.points) c += p;
    c /= static_cast<double>(out.points.size());
    const Eigen::Vector2d pc(model.palm.centre.dot(ex), model.palm.centre.dot(ey));
    out.centre_palm += (c - pc).x() * ex + (c - pc).y() * ey;
  }
  if (!out.symmetric) {
    // The thumb: the finger set apart from the others, by the sum over its base and its
    // natural fingertip (3-D) of the distance to the nearest other's, each over the median of
    // those distances (the bases alone confuse a little finger's metacarpal with a thumb, the
    // fingertips alone a thumb resting beside the index at mid-range).
    HandData data(model);
    const size_t n = model.fingers.size();
    std::vector<Eigen::Vector3d> bases(n), tips3(n);
    for (size_t f = 0; f < n; ++f) {
      bases[f] = model.fingers[f].base_palm;
      tips3[f] = FingertipPosition(model, data, static_cast<int>(f), model.fingers[f].MidRange());
    }
    auto nearest = [&](const std::vector<Eigen::Vector3d>& x) {
      std::vector<double> d(n, std::numeric_limits<double>::infinity());
      for (size_t f = 0; f < n; ++f)
        for (size_t g = 0; g < n; ++g)
          if (g != f) d[f] = std::min(d[f], (x[f] - x[g]).norm());
      std::vector<double> sorted = d;
      std::sort(sorted.begin(), sorted.end());
      const double median = std::max(sorted[n / 2], 1e-9);
      for (auto& v : d) v /= median;
      return d;
    };
    const std::vector<double> db = nearest(bases), dt = nearest(tips3);
    double best = -1;
    for (size_t f = 0; f < n; ++f)
      if (db[f] + dt[f] > best + 1e-9) best = db[f] + dt[f], out.thumb = static_cast<int>(f);
    // The pre-grasp polygon opposes the thumb to the others: its azimuth is set opposite to
    // their circular mean (at mid-range a thumb may rest beside the index).
    for (size_t k = 0; k < fingers.size(); ++k) {
      if (fingers[k] != out.thumb || fingers.size() < 2) continue;
      double sx = 0, sy = 0;
      for (size_t j = 0; j < fingers.size(); ++j)
        if (j != k) sx += std::cos(out.azimuths[j]), sy += std::sin(out.azimuths[j]);
      out.azimuths[k] = std::remainder(std::atan2(sy, sx) + M_PI, 2 * M_PI);
    }
  }
  return out;
}

std::vector<int> ChooseFingers(const HandModel& model, int n_f) {
  const int n = static_cast<int>(model.fingers.size());
  if (n_f < 1 || n_f > n) {
    core::ThrowInvalid(model.source, "fingers", std::to_string(n_f),
                       "the hand has " + std::to_string(n) + " fingers");
  }
  if (n_f < n) {
    const FingertipPolygon poly = HandPolygon(model, {});
    if (!poly.symmetric && poly.thumb >= 0) {
      // The thumb and the fingers nearest to it (for 3 contacts on a five-finger hand: thumb,
      // index, middle): a precision grasp, the strong fingers, the smallest spread.
      const std::vector<Eigen::Vector2d> tips = NaturalTips(model);
      std::vector<std::pair<double, int>> by_distance;
      for (int f = 0; f < n; ++f)
        if (f != poly.thumb)
          by_distance.emplace_back(
              (tips[static_cast<size_t>(f)] - tips[static_cast<size_t>(poly.thumb)]).norm(), f);
      std::sort(by_distance.begin(), by_distance.end());
      std::vector<int> out = {poly.thumb};
      for (int k = 0; k + 1 < n_f; ++k) out.push_back(by_distance[static_cast<size_t>(k)].second);
      return out;
    }
  }
  // Azimuth of each finger base about the palm normal.
  const Eigen::Vector3d z = model.palm_normal.normalized();
  Eigen::Vector3d x = z.unitOrthogonal();
  const Eigen::Vector3d y = z.cross(x);
  std::vector<double> az(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d b = model.fingers[static_cast<size_t>(i)].base_palm - model.palm.centre;
    az[static_cast<size_t>(i)] = std::atan2(b.dot(y), b.dot(x));
  }
  std::vector<int> best;
  double best_gap = -1;
  std::vector<int> pick(static_cast<size_t>(n_f));
  // Every subset of size n_f (hands have few fingers).
  for (int mask = 0; mask < (1 << n); ++mask) {
    if (__builtin_popcount(static_cast<unsigned>(mask)) != n_f) continue;
    std::vector<double> a;
    std::vector<int> ids;
    for (int i = 0; i < n; ++i)
      if (mask & (1 << i)) a.push_back(az[static_cast<size_t>(i)]), ids.push_back(i);
    std::vector<double> s = a;
    std::sort(s.begin(), s.end());
    double gap = std::numeric_limits<double>::infinity();
    for (size_t i = 0; i < s.size(); ++i) {
      const double next = i + 1 < s.size() ? s[i + 1] : s[0] + 2 * M_PI;
      gap = std::min(gap, next - s[i]);
    }
    if (n_f == 1) gap = 0;
    if (gap > best_gap + 1e-9) {
      best_gap = gap;
      best = ids;
    }
  }
  return best;
}

Placement PlaceHand(const HandModel& model, const std::vector<Eigen::Vector3d>& contacts,
                    const Eigen::Vector3d& plane_normal, const Eigen::Vector3d& centre) {
  const int n_f = static_cast<int>(contacts.size());
  Placement out;
  out.fingers = ChooseFingers(model, n_f);
  const Eigen::Vector3d n = plane_normal.normalized();
  // Rotation taking the palm normal to -n.
  const Eigen::Quaterniond q0 =
      Eigen::Quaterniond::FromTwoVectors(model.palm_normal.normalized(), -n);
  // Standoff: the chosen fingers' tips at mid-range (the middle of their joint workspace) lie
  // on the grasp plane.
  HandData data(model);
  Eigen::Vector3d ws = Eigen::Vector3d::Zero();
  for (int f : out.fingers) {
    ws += FingertipPosition(model, data, f, model.fingers[static_cast<size_t>(f)].MidRange());
  }
  ws /= std::max(1, n_f);
  out.standoff_m = model.palm_normal.normalized().dot(ws - model.palm.centre);
  // Contact azimuths about n around the centre, in cyclic order.
  const Eigen::Vector3d ex = n.unitOrthogonal(), ey = n.cross(ex);
  auto azimuth = [&](const Eigen::Vector3d& v) { return std::atan2(v.dot(ey), v.dot(ex)); };
  std::vector<std::pair<double, int>> ca;
  for (int i = 0; i < n_f; ++i)
    ca.emplace_back(azimuth(contacts[static_cast<size_t>(i)] - centre), i);
  std::sort(ca.begin(), ca.end());
  double best_cost = std::numeric_limits<double>::infinity();
  Eigen::Matrix3d best_R = q0.toRotationMatrix();
  const FingertipPolygon poly = HandPolygon(model, out.fingers);
  // The azimuth, in the world basis (ex, ey) about n, of the palm basis's first axis under q0:
  // a palm-frame azimuth about -palm_normal plus psi0 is a world azimuth about n.
  double psi0 = 0;
  {
    const Eigen::Vector3d a = -model.palm_normal.normalized();
    psi0 = azimuth(q0 * a.unitOrthogonal());
  }
  std::vector<int> assignment(static_cast<size_t>(n_f));
  for (int s = 0; s < 360; ++s) {
    const double psi = 2 * M_PI * s / 360;
    const Eigen::Matrix3d R = Eigen::AngleAxisd(psi, n).toRotationMatrix() * q0.toRotationMatrix();
    std::vector<std::pair<double, int>> fa;
    for (size_t k = 0; k < out.fingers.size(); ++k) {
      const int f = out.fingers[k];
      if (!poly.symmetric) {
        // The hand-shaped polygon: the natural fingertips' azimuths about -palm_normal, which R
        // turns to n, offset by the rotation psi about n.
        fa.emplace_back(std::remainder(poly.azimuths[k] + psi + psi0, 2 * M_PI), f);
        continue;
      }
      const Eigen::Vector3d b =
          R * (model.fingers[static_cast<size_t>(f)].base_palm - model.palm.centre);
      fa.emplace_back(azimuth(b), f);
    }
    std::sort(fa.begin(), fa.end());
    for (int shift = 0; shift < n_f; ++shift) {
      double cost = 0;
      for (int i = 0; i < n_f; ++i) {
        double d = std::remainder(
            fa[static_cast<size_t>((i + shift) % n_f)].first - ca[static_cast<size_t>(i)].first,
            2 * M_PI);
        cost += d * d;
      }
      if (cost < best_cost) {
        best_cost = cost;
        best_R = R;
        for (int i = 0; i < n_f; ++i)
          assignment[static_cast<size_t>(ca[static_cast<size_t>(i)].second)] =
              fa[static_cast<size_t>((i + shift) % n_f)].second;
      }
    }
  }
  out.fingers = assignment;
  out.T_world_palm.linear() = best_R;
  // Palm centre on the normal through `centre`, at the standoff on the side n points to.
  out.T_world_palm.translation() = centre + n * out.standoff_m - best_R * poly.centre_palm;
  return out;
}

}  // namespace visgrasp::hand
