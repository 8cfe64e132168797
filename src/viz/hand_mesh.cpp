#include "visgrasp/viz/hand_mesh.hpp"

#include "visgrasp/hand/kinematics.hpp"
#include "visgrasp/recon/preshape.hpp"

namespace visgrasp::viz {
namespace {

using Eigen::Isometry3d;
using Eigen::Vector3d;
using hand::CollisionShape;

HandPiece Piece(int finger, int link, const std::vector<Vector3d>& points) {
  HandPiece p;
  p.finger = finger;
  p.link = link;
  p.mesh = recon::ConvexHullMesh(points);
  mesh::ComputeVertexNormals(p.mesh);
  return p;
}

// A capsule's surface: the hull of the spheres at its two ends.
std::vector<Vector3d> CapsulePoints(const hand::Capsule& c, double spacing) {
  CollisionShape s;
  s.kind = CollisionShape::Kind::kSphere;
  s.size.x() = c.radius;
  std::vector<Vector3d> pts;
  for (const Vector3d& end : {c.a, c.b}) {
    s.origin = Isometry3d(Eigen::Translation3d(end));
    for (const auto& p : hand::ShapeSurfacePoints(s, spacing)) pts.push_back(p);
  }
  return pts;
}

}  // namespace

std::vector<HandPiece> HandPieces(const hand::HandModel& hand, double spacing) {
  std::vector<HandPiece> out;
  auto add = [&](int finger, int link, const std::vector<Vector3d>& points) {
    HandPiece p = Piece(finger, link, points);
    if (!p.mesh.empty()) out.push_back(std::move(p));
  };
  for (const auto& s : hand.palm_shapes) add(-1, -1, hand::ShapeSurfacePoints(s, spacing));
  if (hand.palm_shapes.empty() && hand.palm.valid) {
    CollisionShape box;
    box.kind = CollisionShape::Kind::kBox;
    box.size = 2 * hand.palm.half_extents;
    box.origin = Isometry3d(Eigen::Translation3d(hand.palm.centre));
    add(-1, -1, hand::ShapeSurfacePoints(box, spacing));
  }
  for (size_t f = 0; f < hand.fingers.size(); ++f) {
    const hand::Finger& finger = hand.fingers[f];
    const int fi = static_cast<int>(f);
    for (const auto& s : finger.shapes) add(fi, s.link, hand::ShapeSurfacePoints(s, spacing));
    if (finger.shapes.empty())
      for (const auto& c : finger.capsules) add(fi, c.link, CapsulePoints(c, spacing));
  }
  return out;
}

std::vector<Isometry3d> PieceFrames(const hand::HandModel& hand,
                                    const std::vector<HandPiece>& pieces,
                                    const Isometry3d& T_world_palm,
                                    const std::vector<Eigen::VectorXd>& q) {
  hand::HandData data(hand);
  std::vector<std::vector<Isometry3d>> links(hand.fingers.size());
  for (size_t f = 0; f < hand.fingers.size(); ++f) {
    const hand::Finger& finger = hand.fingers[f];
    const bool given = f < q.size() && q[f].size() == finger.dofs();
    hand::FingertipPosition(hand, data, static_cast<int>(f), given ? q[f] : finger.MidRange());
    links[f].assign(data.frames.begin(),
                    data.frames.begin() + static_cast<std::ptrdiff_t>(finger.joints.size()));
  }
  std::vector<Isometry3d> out;
  out.reserve(pieces.size());
  for (const auto& p : pieces) {
    if (p.finger < 0 || p.link < 0) {
      out.push_back(T_world_palm);
    } else {
      out.push_back(T_world_palm *
                    links[static_cast<size_t>(p.finger)][static_cast<size_t>(p.link)]);
    }
  }
  return out;
}

mesh::TriangleMesh HandSurface(const hand::HandModel& hand, const std::vector<HandPiece>& pieces,
                               const Isometry3d& T_world_palm,
                               const std::vector<Eigen::VectorXd>& q) {
  const std::vector<Isometry3d> frames = PieceFrames(hand, pieces, T_world_palm, q);
  mesh::TriangleMesh out;
  for (size_t i = 0; i < pieces.size(); ++i) {
    const int base = static_cast<int>(out.vertices.size());
    for (const auto& v : pieces[i].mesh.vertices) out.vertices.push_back(frames[i] * v);
    for (const auto& n : pieces[i].mesh.vertex_normals)
      out.vertex_normals.push_back(frames[i].linear() * n);
    for (const auto& t : pieces[i].mesh.triangles)
      out.triangles.push_back(t + Eigen::Vector3i::Constant(base));
  }
  if (out.vertex_normals.size() != out.vertices.size()) out.vertex_normals.clear();
  return out;
}

Vector3d HandSideDirection(const Vector3d& away) {
  Vector3d across = away.cross(Vector3d::UnitZ());
  if (across.norm() < 0.3) across = away.cross(Vector3d::UnitX());
  return 0.5 * away.normalized() + across.normalized();
}

}  // namespace visgrasp::viz
