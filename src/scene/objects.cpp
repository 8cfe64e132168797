#include "visgrasp/scene/objects.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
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

// --- The generated development set ("gen:N") -------------------------------------------
// Seeded shapes of six kinds (kind = N mod 6), parameters from a splitmix64 sequence so that a
// name means the same object on every platform. Sizes in metres, graspable by a hand.

class Draw {
 public:
  explicit Draw(std::uint64_t seed)
      : state_(seed * 0x9E3779B97F4A7C15ull + 0x632BE59BD9B4E019ull) {}
  double Uniform(double lo, double hi) { return lo + (hi - lo) * Unit(); }
  bool Chance(double p) { return Unit() < p; }

 private:
  double Unit() {  // splitmix64, 53 bits
    std::uint64_t z = (state_ += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    z ^= z >> 31;
    return static_cast<double>(z >> 11) * 0x1.0p-53;
  }
  std::uint64_t state_;
};

// A rigid placement of a shape's function: p_world = R p_shape + t.
Implicit Placed(Implicit f, const Eigen::Matrix3d& R, const Vector3d& t) {
  const Eigen::Matrix3d Rt = R.transpose();
  return [f = std::move(f), Rt, t](const Vector3d& p) { return f(Rt * (p - t)); };
}

Eigen::Matrix3d RotZ(double a) {
  return Eigen::AngleAxisd(a, Vector3d::UnitZ()).toRotationMatrix();
}
Eigen::Matrix3d RotY(double a) {
  return Eigen::AngleAxisd(a, Vector3d::UnitY()).toRotationMatrix();
}

std::string Cm(double metres) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f", 100 * metres);
  return buf;
}

Implicit RoundedBox(const Vector3d& half, double r) {
  return [=](const Vector3d& p) {
    const Vector3d q = p.cwiseAbs() - (half - Vector3d::Constant(r));
    return q.cwiseMax(0.0).norm() + std::min(q.maxCoeff(), 0.0) - r;
  };
}

// Open-top cup (and mug with a handle) with its axis along z, bottom at z = 0.
Implicit Cup(double R, double h, double wall, bool handle, double handle_major,
             double handle_tube) {
  return [=](const Vector3d& p) {
    const double rho = std::hypot(p.x(), p.y());
    const double outer = std::max(rho - R, std::abs(p.z() - h / 2) - h / 2);
    const double cavity = std::max(rho - (R - wall), wall - p.z());  // open above the bottom
    double f = std::max(outer, -cavity);
    if (handle) {
      // A torus in the xz-plane beside the wall, its inner half buried in the wall.
      const Vector3d c(R + 0.4 * handle_major, 0, h / 2);
      const Vector3d q = p - c;
      const double ring = std::hypot(std::hypot(q.x(), q.z()) - handle_major, q.y()) - handle_tube;
      f = std::min(f, std::max(ring, R - wall / 2 - p.x()));
    }
    return f;
  };
}

Spec GeneratedSpec(std::uint64_t n) {
  Draw d(n);
  const int kind = static_cast<int>(n % 6);
  const double yaw = d.Uniform(0, M_PI);
  Spec s;
  switch (kind) {
    case 0: {  // superellipsoid: rounded boxes to pinched diamonds, upright or lying
      const Vector3d a(d.Uniform(0.02, 0.06), d.Uniform(0.02, 0.05), d.Uniform(0.015, 0.06));
      const double e1 = d.Uniform(0.3, 1.4), e2 = d.Uniform(0.3, 1.4);
      Implicit f = [a, e1, e2](const Vector3d& p) {
        const double x = std::pow(std::abs(p.x() / a.x()), 2 / e2);
        const double y = std::pow(std::abs(p.y() / a.y()), 2 / e2);
        const double z = std::pow(std::abs(p.z() / a.z()), 2 / e1);
        return (std::pow(std::pow(x + y, e2 / e1) + z, e1 / 2) - 1) * a.minCoeff();
      };
      s = {Placed(f, RotZ(yaw), Vector3d::Zero()), Vector3d::Zero(), 1.2 * a.norm(),
           "superellipsoid " + Cm(2 * a.x()) + " x " + Cm(2 * a.y()) + " x " + Cm(2 * a.z()) +
               " cm, exponents " + Cm(e1 / 100) + ", " + Cm(e2 / 100)};
      break;
    }
    case 1: {  // a chain of 2-4 overlapping ellipsoids (blobby objects)
      const int parts = 2 + static_cast<int>(d.Uniform(0, 3));
      std::vector<Implicit> fs;
      Vector3d c = Vector3d::Zero(), lo = Vector3d::Constant(1e9), hi = -lo;
      for (int k = 0; k < parts; ++k) {
        const Vector3d semi(d.Uniform(0.015, 0.045), d.Uniform(0.015, 0.04),
                            d.Uniform(0.015, 0.04));
        if (k > 0) {  // the next part's centre on the previous part's surface: they overlap
          const double az = d.Uniform(0, 2 * M_PI), el = d.Uniform(-0.5, 0.9);
          c += 0.8 * Vector3d(std::cos(az) * std::cos(el) * semi.x(),
                              std::sin(az) * std::cos(el) * semi.y(), std::sin(el) * semi.z());
        }
        fs.push_back(Ellipsoid(c, semi));
        lo = lo.cwiseMin(c - semi), hi = hi.cwiseMax(c + semi);
      }
      s = {Placed(Union(fs), RotZ(yaw), Vector3d::Zero()), Vector3d::Zero(), 1.1 * (hi - lo).norm(),
           std::to_string(parts) + " overlapping ellipsoids"};
      break;
    }
    case 2: {  // boxes of many aspect ratios, some thin and flat
      Vector3d half(d.Uniform(0.015, 0.075), d.Uniform(0.01, 0.05), d.Uniform(0.008, 0.07));
      if (d.Chance(0.3)) half.z() = d.Uniform(0.006, 0.012);  // flat: a book, a phone
      const double r = std::min(d.Uniform(0.002, 0.006), 0.8 * half.minCoeff());
      s = {Placed(RoundedBox(half, r), RotZ(yaw), Vector3d::Zero()), Vector3d::Zero(),
           1.1 * half.norm(),
           "box " + Cm(2 * half.x()) + " x " + Cm(2 * half.y()) + " x " + Cm(2 * half.z()) + " cm"};
      break;
    }
    case 3:    // a cup (open top), upright or lying on its side
    case 4: {  // a mug (a cup with a handle), upright or lying on its side
      const bool handle = kind == 4;
      const double R = d.Uniform(0.03, 0.05), h = d.Uniform(0.07, 0.13),
                   wall = d.Uniform(0.004, 0.006);
      const double hm = std::min(0.3 * h, 0.025), ht = d.Uniform(0.005, 0.007);
      Implicit f = Cup(R, h, wall, handle, hm, ht);
      const bool lying = d.Chance(0.4);
      // Lying: the axis along x, the handle (along +x in the shape) turned to point up.
      const Eigen::Matrix3d Rl =
          lying ? Eigen::Matrix3d(RotY(M_PI / 2) * RotZ(M_PI)) : Eigen::Matrix3d::Identity();
      const Vector3d inside_shape(R - wall / 2, 0, h / 2);  // in the wall
      s = {Placed(f, RotZ(yaw) * Rl, Vector3d::Zero()), RotZ(yaw) * Rl * inside_shape,
           1.2 * std::hypot(R + 2 * hm, h),
           std::string(handle ? "mug" : "cup") + " " + Cm(2 * R) + " cm wide, " + Cm(h) +
               " cm tall" + (lying ? ", lying on its side" : "")};
      // The bounding radius is about `inside`: make it cover the whole object.
      s.bounding_radius += (s.inside).norm();
      break;
    }
    default: {  // cans: upright or lying cylinders, from discs to tall ones
      const double r = d.Uniform(0.02, 0.055), h = d.Uniform(0.02, 0.2);
      Implicit f = [=](const Vector3d& p) {
        return std::max(std::hypot(p.x(), p.y()) - r, std::abs(p.z()) - h / 2);
      };
      const bool lying = h > 2 * r && d.Chance(0.5);
      const Eigen::Matrix3d R = lying ? RotY(M_PI / 2) : Eigen::Matrix3d::Identity();
      s = {Placed(f, RotZ(yaw) * R, Vector3d::Zero()), Vector3d::Zero(), 1.1 * std::hypot(r, h / 2),
           std::string("cylinder r ") + Cm(r) + " cm, h " + Cm(h) + " cm" +
               (lying ? ", lying" : "")};
      break;
    }
  }
  return s;
}

// "gen:N" with N a non-negative integer: the generated object N.
bool ParseGenerated(const std::string& name, std::uint64_t* n) {
  if (name.rfind("gen:", 0) != 0 || name.size() == 4 || name.size() > 14) return false;
  std::uint64_t v = 0;
  for (size_t i = 4; i < name.size(); ++i) {
    if (name[i] < '0' || name[i] > '9') return false;
    v = v * 10 + static_cast<std::uint64_t>(name[i] - '0');
  }
  *n = v;
  return true;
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
  std::uint64_t n = 0;
  if (ParseGenerated(name, &n)) return GeneratedSpec(n).description;
  auto it = Registry().find(name);
  return it == Registry().end() ? std::string() : it->second().description;
}

bool IsProceduralObjectName(const std::string& name) {
  std::uint64_t n = 0;
  return Registry().count(name) != 0 || ParseGenerated(name, &n);
}

std::vector<std::string> DevelopmentSet(int count, DevelopmentHalf half) {
  std::vector<std::string> names;
  for (int n = 0; static_cast<int>(names.size()) < count; ++n) {
    // Alternate runs of six (one of each kind, N mod 6), so that both halves hold every kind
    // equally often; until 22 December the halves were N's parity, and the tuning half had
    // superellipsoids, boxes and mugs only.
    const bool tuning = (n / 6) % 2 == 0;
    if (half == DevelopmentHalf::kAll || tuning == (half == DevelopmentHalf::kTuning))
      names.push_back("gen:" + std::to_string(n));
  }
  return names;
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
  std::uint64_t generated = 0;
  const bool is_generated = ParseGenerated(name, &generated);
  if (it == Registry().end() && !is_generated) {
    std::string known;
    for (const auto& n : ProceduralObjectNames()) known += (known.empty() ? "" : ", ") + n;
    core::ThrowInvalid("", "object", name, "unknown procedural object (known: " + known + ")");
  }
  if (!(size >= 0) || !std::isfinite(size))
    core::ThrowInvalid("", "size", core::ToText(size), "must be >= 0 metres");
  Spec spec = is_generated ? GeneratedSpec(generated) : it->second();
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
  if (IsProceduralObjectName(name_or_path)) {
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
