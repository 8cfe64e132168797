#include "visgrasp/scene/objects.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <mutex>

#include "visgrasp/core/error.hpp"
#include "visgrasp/core/log.hpp"
#include "visgrasp/mesh/implicit.hpp"

namespace visgrasp::scene {
namespace {

using Eigen::Vector3d;
using Implicit = std::function<double(const Vector3d&)>;

// An ellipsoid (possibly rotated); the value is scaled by the smallest semi-axis so it is
// roughly a distance in metres near the surface.
Implicit Ellipsoid(const Vector3d& centre, const Vector3d& semi,
                   const Eigen::Matrix3d& R = Eigen::Matrix3d::Identity()) {
  const double scale = semi.minCoeff();
  const Eigen::Matrix3d Rt = R.transpose();
  return [=](const Vector3d& p) {
    const Vector3d q = (Rt * (p - centre)).cwiseQuotient(semi);
    return (q.norm() - 1.0) * scale;
  };
}

Implicit Union(std::vector<Implicit> parts) {
  return [parts = std::move(parts)](const Vector3d& p) {
    double f = parts[0](p);
    for (size_t i = 1; i < parts.size(); ++i) f = std::min(f, parts[i](p));
    return f;
  };
}

Eigen::Matrix3d RotX(double a) {
  return Eigen::AngleAxisd(a, Vector3d::UnitX()).toRotationMatrix();
}

struct Spec {
  Implicit f;
  Vector3d inside;
  double bounding_radius;  // about `inside`
  std::string description;
};

Spec TeddySpec() {
  std::vector<Implicit> parts = {
      Ellipsoid({0, 0, 0.075}, {0.040, 0.045, 0.055}),                       // body
      Ellipsoid({0.025, 0.028, 0.022}, {0.035, 0.021, 0.022}),               // left leg
      Ellipsoid({0.025, -0.028, 0.022}, {0.035, 0.021, 0.022}),              // right leg
      Ellipsoid({0.012, 0.052, 0.088}, {0.017, 0.016, 0.036}, RotX(0.6)),    // left arm
      Ellipsoid({0.012, -0.052, 0.088}, {0.017, 0.016, 0.036}, RotX(-0.6)),  // right arm
      Ellipsoid({0, 0, 0.158}, {0.036, 0.038, 0.036}),                       // head
      Ellipsoid({0.034, 0, 0.150}, {0.018, 0.016, 0.013}),                   // snout
      Ellipsoid({-0.004, 0.030, 0.190}, {0.008, 0.014, 0.013}),              // left ear
      Ellipsoid({-0.004, -0.030, 0.190}, {0.008, 0.014, 0.013}),             // right ear
  };
  return {Union(std::move(parts)),
          {0, 0, 0.08},
          0.14,
          "teddy bear, 20 cm tall: body, head, snout, ears, arms and legs (nine ellipsoids)"};
}

// Radius of the bottle at height z (m): rounded foot, body, cosine shoulder, neck, lip.
double BottleRadius(double z) {
  const double R = 0.032, fillet = 0.006, neck = 0.013, lip = 0.0145;
  if (z < fillet) {
    const double d = fillet - z;
    return R - fillet + std::sqrt(std::max(0.0, fillet * fillet - d * d));
  }
  if (z < 0.085) return R;
  if (z < 0.118) {
    const double s = (z - 0.085) / (0.118 - 0.085);
    return neck + (R - neck) * 0.5 * (1 + std::cos(M_PI * s));
  }
  if (z < 0.138) return neck;
  if (z < 0.141) return neck + (lip - neck) * (z - 0.138) / 0.003;  // continuous: no jump in f
  return lip;
}

Spec BottleSpec() {
  const double h = 0.15;
  Implicit f = [h](const Vector3d& p) {
    const double rho = std::hypot(p.x(), p.y());
    const double zc = std::clamp(p.z(), 0.0, h);
    return std::max({rho - BottleRadius(zc), -p.z(), p.z() - h});
  };
  return {f,
          {0, 0, 0.05},
          0.13,
          "small bottle, 15 cm: a surface of revolution with rounded foot, shoulder, neck and lip"};
}

Spec SphereSpec() {
  return {Ellipsoid({0, 0, 0.05}, {0.05, 0.05, 0.05}), {0, 0, 0.05}, 0.06, "sphere of radius 5 cm"};
}

Spec EllipsoidSpec() {
  return {Ellipsoid({0, 0, 0.02}, {0.045, 0.025, 0.02}),
          {0, 0, 0.02},
          0.06,
          "ellipsoid 9 x 5 x 4 cm lying on the table"};
}

Spec BoxSpec() {
  const Vector3d b(0.04, 0.03, 0.025);
  const double r = 0.006;
  const Vector3d c(0, 0, 0.025);
  Implicit f = [=](const Vector3d& p) {
    const Vector3d q = (p - c).cwiseAbs() - (b - Vector3d::Constant(r));
    return q.cwiseMax(0.0).norm() + std::min(q.maxCoeff(), 0.0) - r;
  };
  return {f, c, 0.07, "box 8 x 6 x 5 cm with 6 mm rounded edges"};
}

Spec CylinderSpec() {
  const double r = 0.035, h = 0.12;
  Implicit f = [=](const Vector3d& p) {
    return std::max(std::hypot(p.x(), p.y()) - r, std::abs(p.z() - h / 2) - h / 2);
  };
  return {f, {0, 0, h / 2}, 0.09, "upright cylinder, radius 3.5 cm, height 12 cm"};
}

Spec TorusSpec() {
  const double R = 0.04, r = 0.012;
  Implicit f = [=](const Vector3d& p) {
    const double q = std::hypot(p.x(), p.y()) - R;
    return std::hypot(q, p.z() - r) - r;
  };
  return {f,
          {R, 0, r},
          0.1,
          "torus lying flat, 10.4 cm across, tube radius 1.2 cm (genus 1: a hard case)"};
}

const std::map<std::string, Spec (*)()>& Registry() {
  static const std::map<std::string, Spec (*)()> registry = {
      {"teddy", TeddySpec}, {"bottle", BottleSpec},     {"sphere", SphereSpec},
      {"box", BoxSpec},     {"cylinder", CylinderSpec}, {"ellipsoid", EllipsoidSpec},
      {"torus", TorusSpec}};
  return registry;
}

bool RayHitsTriangle(const Vector3d& o, const Vector3d& d, const Vector3d& a, const Vector3d& b,
                     const Vector3d& c) {
  const Vector3d e1 = b - a, e2 = c - a;
  const Vector3d pv = d.cross(e2);
  const double det = e1.dot(pv);
  if (std::abs(det) < 1e-300) return false;
  const double inv = 1.0 / det;
  const Vector3d tv = o - a;
  const double u = tv.dot(pv) * inv;
  if (u < 0 || u > 1) return false;
  const Vector3d qv = tv.cross(e1);
  const double v = d.dot(qv) * inv;
  if (v < 0 || u + v > 1) return false;
  return e2.dot(qv) * inv > 0;
}

}  // namespace

bool InsideMesh(const mesh::TriangleMesh& m, const Vector3d& p) {
  static const Vector3d dirs[3] = {Vector3d(0.5773, 0.5774, 0.5775).normalized(),
                                   Vector3d(-0.6123, 0.2111, 0.7621).normalized(),
                                   Vector3d(0.1234, -0.9012, -0.4151).normalized()};
  int votes = 0;
  for (const Vector3d& d : dirs) {
    int hits = 0;
    for (const auto& t : m.triangles) {
      hits += RayHitsTriangle(p, d, m.vertices[t[0]], m.vertices[t[1]], m.vertices[t[2]]) ? 1 : 0;
    }
    votes += hits % 2;
  }
  return votes >= 2;
}

bool Object::Inside(const Vector3d& p) const {
  return implicit ? implicit(p) < 0 : InsideMesh(mesh, p);
}

const std::vector<std::string>& ProceduralObjectNames() {
  static const std::vector<std::string> names = {"teddy",    "bottle",    "sphere", "box",
                                                 "cylinder", "ellipsoid", "torus"};
  return names;
}

std::string DescribeProceduralObject(const std::string& name) {
  auto it = Registry().find(name);
  return it == Registry().end() ? std::string() : it->second().description;
}

Object MakeProceduralObject(const std::string& name, double size) {
  static std::mutex mutex;
  static std::map<std::pair<std::string, double>, Object> cache;
  {
    std::lock_guard<std::mutex> lock(mutex);
    auto hit = cache.find({name, size});
    if (hit != cache.end()) return hit->second;
  }
  Object obj = BuildProceduralObject(name, size);
  std::lock_guard<std::mutex> lock(mutex);
  return cache.emplace(std::make_pair(name, size), std::move(obj)).first->second;
}

Object BuildProceduralObject(const std::string& name, double size) {
  auto it = Registry().find(name);
  if (it == Registry().end()) {
    std::string known;
    for (const auto& n : ProceduralObjectNames()) known += (known.empty() ? "" : ", ") + n;
    core::ThrowInvalid("", "object", name, "unknown procedural object (known: " + known + ")");
  }
  if (!(size >= 0) || !std::isfinite(size))
    core::ThrowInvalid("", "size", core::ToText(size), "must be >= 0 metres");
  Spec spec = it->second();
  mesh::ImplicitMeshOptions mo;
  mo.inside_point = spec.inside;
  mo.bounding_radius = spec.bounding_radius;
  // Resolution relative to the object's extent: about 10k triangles for the teddy.
  const double extent = 2 * spec.bounding_radius;
  mo.facet_size = extent / 45;
  mo.facet_distance = extent / 2000;
  Object obj;
  obj.name = name;
  obj.procedural = true;
  obj.mesh = mesh::MeshImplicitSurface(spec.f, mo);
  // Rest exactly on the table and, when asked, rescale: the same map for mesh and function.
  const mesh::Box box = mesh::BoundingBox(obj.mesh);
  const double s = size > 0 ? size / box.Size().maxCoeff() : 1.0;
  const Vector3d offset(0, 0, -s * box.min.z());
  mesh::Scale(obj.mesh, s);
  mesh::Translate(obj.mesh, offset);
  Implicit f = spec.f;
  obj.implicit = [f, s, offset](const Vector3d& p) { return s * f((p - offset) / s); };
  return obj;
}

Object LoadObject(const std::string& name_or_path, double size, const std::string& up) {
  static const std::map<std::string, Eigen::Matrix3d> kUp = [] {
    std::map<std::string, Eigen::Matrix3d> m;
    // Rows map mesh coordinates to world coordinates, with the named axis to +z (right-handed).
    Eigen::Matrix3d R;
    R << 1, 0, 0, 0, 1, 0, 0, 0, 1;
    m["z"] = R;
    R << 1, 0, 0, 0, -1, 0, 0, 0, -1;
    m["-z"] = R;
    R << 1, 0, 0, 0, 0, -1, 0, 1, 0;
    m["y"] = R;
    R << 1, 0, 0, 0, 0, 1, 0, -1, 0;
    m["-y"] = R;
    R << 0, 0, -1, 0, 1, 0, 1, 0, 0;
    m["x"] = R;
    R << 0, 0, 1, 0, 1, 0, -1, 0, 0;
    m["-x"] = R;
    return m;
  }();
  auto up_it = kUp.find(up);
  if (up_it == kUp.end()) core::ThrowInvalid("", "up", up, "must be one of x, y, z, -x, -y, -z");
  if (Registry().count(name_or_path) != 0) {
    if (up != "z")
      core::ThrowInvalid("", "up", up, "applies to mesh files, not procedural objects");
    return MakeProceduralObject(name_or_path, size);
  }
  std::error_code ec;
  if (!std::filesystem::exists(name_or_path, ec)) {
    std::string known;
    for (const auto& n : ProceduralObjectNames()) known += (known.empty() ? "" : ", ") + n;
    core::ThrowIo(name_or_path, "no such mesh file, nor a procedural object (" + known + ")");
  }
  if (!(size >= 0) || !std::isfinite(size))
    core::ThrowInvalid(name_or_path, "size", core::ToText(size), "must be >= 0 metres");
  Object obj;
  obj.name = std::filesystem::path(name_or_path).stem().string();
  obj.mesh = mesh::LoadMesh(name_or_path);
  for (auto& v : obj.mesh.vertices) v = up_it->second * v;
  const double longest = mesh::BoundingBox(obj.mesh).Size().maxCoeff();
  if (!(longest > 0))
    core::ThrowInvalid(name_or_path, "vertices", "all equal", "the mesh has zero extent");
  double target = size;
  if (target == 0) {
    if (longest >= 0.01 && longest <= 1.0) {
      target = longest;
    } else {
      target = 0.2;
      core::LogWarn(name_or_path + ": longest side " + core::ToText(longest) +
                    " is not a plausible size in metres; rescaled to 0.2 m (use --size)");
    }
  }
  mesh::RescaleOntoTable(obj.mesh, target);
  if (mesh::Volume(obj.mesh) < 0) mesh::FlipOrientation(obj.mesh);
  mesh::ComputeVertexNormals(obj.mesh);
  return obj;
}

}  // namespace visgrasp::scene
