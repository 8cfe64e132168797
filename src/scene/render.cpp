#include "visgrasp/scene/render.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

#include "visgrasp/core/error.hpp"

namespace visgrasp::scene {
namespace {

struct Projected {
  std::vector<Eigen::Vector2d> uv;
  std::vector<double> depth;  // z in the camera frame, <= 0 when behind
};

Projected ProjectVertices(const mesh::TriangleMesh& mesh, const camera::Camera& cam) {
  Projected out;
  out.uv.resize(mesh.vertices.size());
  out.depth.resize(mesh.vertices.size());
  const Eigen::Matrix3d R = cam.T_world_cam.rotation.conjugate().toRotationMatrix();
  const Eigen::Vector3d t = -(R * cam.T_world_cam.translation);
  const bool distorted = cam.HasDistortion();
  const double fx = cam.K(0, 0), s = cam.K(0, 1), cx = cam.K(0, 2), fy = cam.K(1, 1),
               cy = cam.K(1, 2);
  for (size_t i = 0; i < mesh.vertices.size(); ++i) {
    const Eigen::Vector3d p = R * mesh.vertices[i] + t;
    out.depth[i] = p.z();
    if (p.z() <= 1e-9) continue;
    const double x = p.x() / p.z(), y = p.y() / p.z();
    out.uv[i] =
        distorted ? cam.DistortAndScale({x, y}) : Eigen::Vector2d(fx * x + s * y + cx, fy * y + cy);
  }
  return out;
}

// Calls visit(u, v, w0, w1, w2) for every pixel centre inside triangle (a, b, c), barycentric
// weights included; either orientation.
template <typename Visit>
void RasteriseTriangle(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& c,
                       int width, int height, Visit&& visit) {
  const double area = (b.x() - a.x()) * (c.y() - a.y()) - (b.y() - a.y()) * (c.x() - a.x());
  if (area == 0 || !std::isfinite(area)) return;
  const int u0 = std::max(0, static_cast<int>(std::ceil(std::min({a.x(), b.x(), c.x()}))));
  const int u1 = std::min(width - 1, static_cast<int>(std::floor(std::max({a.x(), b.x(), c.x()}))));
  const int v0 = std::max(0, static_cast<int>(std::ceil(std::min({a.y(), b.y(), c.y()}))));
  const int v1 =
      std::min(height - 1, static_cast<int>(std::floor(std::max({a.y(), b.y(), c.y()}))));
  if (u0 > u1 || v0 > v1) return;
  const double inv = 1.0 / area;
  // Edge functions e_k(u, v) = A_k u + B_k v + C_k, weight of the opposite vertex.
  const double A0 = (b.y() - c.y()) * inv, B0 = (c.x() - b.x()) * inv,
               C0 = (b.x() * c.y() - c.x() * b.y()) * inv;
  const double A1 = (c.y() - a.y()) * inv, B1 = (a.x() - c.x()) * inv,
               C1 = (c.x() * a.y() - a.x() * c.y()) * inv;
  for (int v = v0; v <= v1; ++v) {
    double w0 = A0 * u0 + B0 * v + C0;
    double w1 = A1 * u0 + B1 * v + C1;
    for (int u = u0; u <= u1; ++u, w0 += A0, w1 += A1) {
      const double w2 = 1.0 - w0 - w1;
      if (w0 >= 0 && w1 >= 0 && w2 >= 0) visit(u, v, w0, w1, w2);
    }
  }
}

}  // namespace

core::Image RenderMask(const mesh::TriangleMesh& mesh, const camera::Camera& cam,
                       bool cull_back_faces) {
  core::Image mask(cam.width, cam.height, 1, 0);
  const Projected pr = ProjectVertices(mesh, cam);
  std::uint8_t* px = mask.pixels.data();
  const int w = cam.width;
  for (const auto& t : mesh.triangles) {
    if (pr.depth[t[0]] <= 1e-9 || pr.depth[t[1]] <= 1e-9 || pr.depth[t[2]] <= 1e-9) continue;
    if (cull_back_faces) {
      // Image y points down: a counter-clockwise (outward) triangle seen from outside has a
      // positive signed area in (u, v), a back face a negative one.
      const Eigen::Vector2d e1 = pr.uv[t[1]] - pr.uv[t[0]], e2 = pr.uv[t[2]] - pr.uv[t[0]];
      if (e1.x() * e2.y() - e1.y() * e2.x() < 0) continue;
    }
    RasteriseTriangle(pr.uv[t[0]], pr.uv[t[1]], pr.uv[t[2]], cam.width, cam.height,
                      [&](int u, int v, double, double, double) { px[v * w + u] = 255; });
  }
  return mask;
}

Background ParseBackground(const std::string& name) {
  for (const Background b :
       {Background::kPlain, Background::kTable, Background::kWood, Background::kCloth})
    if (name == BackgroundName(b)) return b;
  core::ThrowInvalid("", "background", name, "must be plain, table, wood or cloth");
}

const char* BackgroundName(Background b) {
  switch (b) {
    case Background::kPlain:
      return "plain";
    case Background::kTable:
      return "table";
    case Background::kWood:
      return "wood";
    case Background::kCloth:
      return "cloth";
  }
  return "plain";
}

void ShadingOptions::Validate() const {
  core::Validator("ShadingOptions")
      .Require(std::isfinite(ambient) && ambient >= 0 && ambient <= 1, "ambient", ambient,
               "must be in [0, 1]")
      .Require(std::isfinite(noise_sigma) && noise_sigma >= 0 && noise_sigma <= 255, "noise_sigma",
               noise_sigma, "must be in [0, 255] grey levels")
      .Require(std::isfinite(vignetting) && vignetting >= 0 && vignetting < 1, "vignetting",
               vignetting, "must be in [0, 1)")
      .Require(light_dir_world.allFinite() && light_dir_world.norm() > 0, "light_dir_world",
               light_dir_world.norm(), "must be a finite non-zero direction")
      .Require(object_rgb.allFinite() && object_rgb.minCoeff() >= 0 && object_rgb.maxCoeff() <= 1,
               "object_rgb", object_rgb.maxCoeff(), "must be in [0, 1]")
      .Throw();
}

ShadingOptions HarderShading(Background background, std::uint64_t seed) {
  ShadingOptions o;
  o.background = background;
  o.shadows = true;
  o.vignetting = 0.35;
  o.auto_exposure = true;
  o.noise_sigma = 3;
  o.seed = seed;
  return o;
}

namespace {

// Smooth value noise in [0, 1] on the unit lattice (a hash per lattice point, smoothstep
// interpolation): a deterministic texture without tables.
double ValueNoise(double x, double y) {
  auto hash = [](long i, long j) {
    std::uint64_t h = static_cast<std::uint64_t>(i) * 0x9E3779B97F4A7C15ull ^
                      static_cast<std::uint64_t>(j) * 0xC2B2AE3D27D4EB4Full;
    h ^= h >> 31;
    h *= 0xBF58476D1CE4E5B9ull;
    h ^= h >> 29;
    return static_cast<double>(h >> 11) / static_cast<double>(1ull << 53);
  };
  const double fx = std::floor(x), fy = std::floor(y);
  const long i = static_cast<long>(fx), j = static_cast<long>(fy);
  const double tx = x - fx, ty = y - fy;
  const double sx = tx * tx * (3 - 2 * tx), sy = ty * ty * (3 - 2 * ty);
  const double a = hash(i, j), b = hash(i + 1, j), c = hash(i, j + 1), d = hash(i + 1, j + 1);
  return (a + (b - a) * sx) + ((c + (d - c) * sx) - (a + (b - a) * sx)) * sy;
}

double Fbm(double x, double y) {  // three octaves, in [0, 1]
  return (ValueNoise(x, y) + 0.5 * ValueNoise(2.03 * x + 17.1, 2.03 * y - 5.3) +
          0.25 * ValueNoise(4.1 * x - 3.7, 4.1 * y + 9.2)) /
         1.75;
}

// The object seen along a light direction: its orthographic mask on the plane normal to it.
struct ShadowMap {
  Eigen::Vector3d a, b;  // the map's axes
  double u0 = 0, v0 = 0, scale = 1;
  int size = 0;
  std::vector<std::uint8_t> covered;

  ShadowMap(const mesh::TriangleMesh& m, const Eigen::Vector3d& towards_light, int n = 384)
      : size(n) {
    mesh::PlaneBasis(towards_light, &a, &b);
    double u1 = -1e300, v1 = -1e300;
    u0 = v0 = 1e300;
    std::vector<Eigen::Vector2d> uv(m.vertices.size());
    for (size_t i = 0; i < m.vertices.size(); ++i) {
      uv[i] = {a.dot(m.vertices[i]), b.dot(m.vertices[i])};
      u0 = std::min(u0, uv[i].x()), u1 = std::max(u1, uv[i].x());
      v0 = std::min(v0, uv[i].y()), v1 = std::max(v1, uv[i].y());
    }
    scale = (n - 1) / std::max({u1 - u0, v1 - v0, 1e-9});
    for (auto& p : uv) p = {(p.x() - u0) * scale, (p.y() - v0) * scale};
    covered.assign(static_cast<size_t>(n) * n, 0);
    for (const auto& t : m.triangles)
      RasteriseTriangle(uv[t[0]], uv[t[1]], uv[t[2]], n, n,
                        [&](int u, int v, double, double, double) {
                          covered[static_cast<size_t>(v) * n + u] = 1;
                        });
  }
  bool Shadowed(const Eigen::Vector3d& p) const {
    const long u = std::lround((a.dot(p) - u0) * scale), v = std::lround((b.dot(p) - v0) * scale);
    return u >= 0 && v >= 0 && u < size && v < size && covered[static_cast<size_t>(v) * size + u];
  }
};

// Radiance (linear RGB in [0, 1]) of the background along `ray`, before the object is drawn.
Eigen::Vector3d BackgroundRadiance(const camera::Ray& ray, const ShadingOptions& o,
                                   const Eigen::Vector3d& light,
                                   const std::vector<ShadowMap>& shadows) {
  const Eigen::Vector3d& d = ray.direction;
  if (o.background == Background::kPlain) return {0.07, 0.07, 0.08};
  if (o.background == Background::kTable) {
    if (d.z() < -1e-9) {
      const double s = -ray.origin.z() / d.z();
      const Eigen::Vector3d p = ray.origin + s * d;
      const bool tile = (static_cast<long>(std::floor(p.x() / 0.05)) +
                         static_cast<long>(std::floor(p.y() / 0.05))) %
                            2 ==
                        0;
      return tile ? Eigen::Vector3d(0.45, 0.33, 0.22) : Eigen::Vector3d(0.40, 0.29, 0.19);
    }
    return {0.55, 0.58, 0.62};
  }
  // kWood and kCloth: a round table of radius 0.8 m at z = 0 inside a backdrop cylinder of radius
  // 1.1 m; both lit by the light (the table in the object's soft shadow).
  const double lit_table =
      o.ambient + (1 - o.ambient) * std::max(0.0, light.z());  // the table's normal is +z
  if (d.z() < -1e-9) {
    const double s = -ray.origin.z() / d.z();
    const Eigen::Vector3d p = ray.origin + s * d;
    if (p.head<2>().norm() < 0.8) {
      double shade = lit_table;
      if (!shadows.empty()) {
        int dark = 0;
        for (const auto& m : shadows) dark += m.Shadowed(p);
        shade = o.ambient + (lit_table - o.ambient) * (1 - double(dark) / shadows.size());
      }
      Eigen::Vector3d albedo;
      if (o.background == Background::kWood) {
        // Grain along x: rings bent by noise, with darker streaks.
        const double warp = Fbm(p.x() * 9, p.y() * 40);
        const double ring = 0.5 + 0.5 * std::sin(2 * M_PI * (p.y() * 55 + 3 * warp));
        albedo = Eigen::Vector3d(0.52, 0.36, 0.22) * (0.78 + 0.22 * ring) *
                 (0.85 + 0.3 * Fbm(p.x() * 3, p.y() * 3));
      } else {
        albedo = Eigen::Vector3d(0.36, 0.38, 0.42) * (0.85 + 0.3 * Fbm(p.x() * 60, p.y() * 60));
      }
      return shade * albedo;
    }
  }
  // The backdrop: where the ray leaves the cylinder r = 1.1 m (a floor below the table's rim).
  const Eigen::Vector2d o2 = ray.origin.head<2>(), d2 = d.head<2>();
  const double A = d2.squaredNorm(), B = 2 * o2.dot(d2), C = o2.squaredNorm() - 1.1 * 1.1;
  const double disc = B * B - 4 * A * C;
  const double s = A > 1e-12 && disc >= 0 ? (-B + std::sqrt(disc)) / (2 * A) : 1e3;
  const Eigen::Vector3d p = ray.origin + s * d;
  if (p.z() < -0.05) return Eigen::Vector3d(0.2, 0.2, 0.2) * lit_table;  // the floor
  const double theta = std::atan2(p.y(), p.x());
  if (o.background == Background::kWood) {
    // A light wall with darker posters (rectangles of varied colour).
    Eigen::Vector3d wall(0.72, 0.70, 0.64);
    const double cell = std::floor(theta * 6 / M_PI);
    const double frac = theta * 6 / M_PI - cell;
    if (frac > 0.15 && frac < 0.7 && p.z() > 0.15 && p.z() < 0.55) {
      const double h = ValueNoise(cell * 3.1, 0.5);
      wall = Eigen::Vector3d(0.25 + 0.5 * h, 0.3 + 0.4 * (1 - h), 0.5 * h + 0.2) *
             (0.8 + 0.4 * Fbm(theta * 20, p.z() * 20));
    }
    return wall *
           (0.6 + 0.4 * std::max(0.0, -light.head<2>().normalized().dot(p.head<2>().normalized())));
  }
  // A dark cloth in vertical folds.
  const double fold = 0.5 + 0.5 * std::sin(theta * 60 + 4 * Fbm(theta * 8, p.z() * 3));
  return Eigen::Vector3d(0.10, 0.09, 0.12) * (0.55 + 0.9 * fold);
}

}  // namespace

core::Image RenderShaded(const mesh::TriangleMesh& mesh, const camera::Camera& cam,
                         const ShadingOptions& o) {
  o.Validate();
  const int W = cam.width, H = cam.height;
  const Eigen::Vector3d light = o.light_dir_world.normalized();
  std::vector<ShadowMap> shadows;
  if (o.shadows && (o.background == Background::kWood || o.background == Background::kCloth)) {
    // An area light: 8 directions 4.5 degrees about the light's.
    Eigen::Vector3d a, b;
    mesh::PlaneBasis(light, &a, &b);
    for (int k = 0; k < 8; ++k) {
      const double phi = 2 * M_PI * k / 8;
      shadows.emplace_back(mesh,
                           (light + 0.08 * (std::cos(phi) * a + std::sin(phi) * b)).normalized());
    }
  }
  std::vector<Eigen::Vector3d> radiance(static_cast<size_t>(W) * H);
  for (int v = 0; v < H; ++v)
    for (int u = 0; u < W; ++u)
      radiance[static_cast<size_t>(v) * W + u] =
          BackgroundRadiance(cam.BackProject({double(u), double(v)}), o, light, shadows);
  const Projected pr = ProjectVertices(mesh, cam);
  std::vector<double> zbuf(static_cast<size_t>(W) * H, std::numeric_limits<double>::infinity());
  const Eigen::Vector3d eye = cam.Centre();
  for (const auto& t : mesh.triangles) {
    const double z0 = pr.depth[t[0]], z1 = pr.depth[t[1]], z2 = pr.depth[t[2]];
    if (z0 <= 1e-9 || z1 <= 1e-9 || z2 <= 1e-9) continue;
    const Eigen::Vector3d& a = mesh.vertices[t[0]];
    Eigen::Vector3d n = (mesh.vertices[t[1]] - a).cross(mesh.vertices[t[2]] - a);
    if (n.norm() == 0) continue;
    n.normalize();
    if (n.dot(eye - a) < 0) n = -n;  // seen from the camera (back faces lose the depth test)
    const double lambert = o.ambient + (1 - o.ambient) * std::max(0.0, n.dot(light));
    const Eigen::Vector3d rgb = lambert * o.object_rgb;
    RasteriseTriangle(pr.uv[t[0]], pr.uv[t[1]], pr.uv[t[2]], W, H,
                      [&](int u, int v, double w0, double w1, double w2) {
                        // Perspective-correct depth: 1/z is affine in the image.
                        const double z = 1.0 / (w0 / z0 + w1 / z1 + w2 / z2);
                        double& zb = zbuf[static_cast<size_t>(v) * W + u];
                        if (z >= zb) return;
                        zb = z;
                        radiance[static_cast<size_t>(v) * W + u] = rgb;
                      });
  }
  if (o.vignetting > 0) {
    const double cx = cam.K(0, 2), cy = cam.K(1, 2);
    const double corner = std::max({std::hypot(cx, cy), std::hypot(W - cx, cy),
                                    std::hypot(cx, H - cy), std::hypot(W - cx, H - cy)});
    for (int v = 0; v < H; ++v)
      for (int u = 0; u < W; ++u) {
        const double r = std::hypot(u - cx, v - cy) / corner;
        radiance[static_cast<size_t>(v) * W + u] *= 1 - o.vignetting * r * r;
      }
  }
  double gain = 1, gamma = 1;
  if (o.auto_exposure) {
    std::vector<float> lum(radiance.size());
    for (size_t i = 0; i < lum.size(); ++i)
      lum[i] = static_cast<float>(0.2126 * radiance[i][0] + 0.7152 * radiance[i][1] +
                                  0.0722 * radiance[i][2]);
    const size_t k = lum.size() * 99 / 100;
    std::nth_element(lum.begin(), lum.begin() + static_cast<long>(k), lum.end());
    gain = 0.95 / std::max(1e-6, static_cast<double>(lum[k]));
    gamma = 1 / 2.2;
  }
  core::Image img(W, H, 3, 0);
  for (size_t i = 0; i < radiance.size(); ++i)
    for (int c = 0; c < 3; ++c) {
      double x = std::clamp(gain * radiance[i][c], 0.0, 1.0);
      if (gamma != 1) x = std::pow(x, gamma);
      img.pixels[3 * i + static_cast<size_t>(c)] = static_cast<std::uint8_t>(std::lround(255 * x));
    }
  if (o.noise_sigma > 0) {
    std::mt19937_64 rng(o.seed);
    std::normal_distribution<double> gauss(0.0, o.noise_sigma);
    for (auto& p : img.pixels)
      p = static_cast<std::uint8_t>(std::clamp(std::lround(p + gauss(rng)), 0L, 255L));
  }
  return img;
}

camera::ViewSet RenderViews(const mesh::TriangleMesh& mesh,
                            const std::vector<camera::Camera>& cameras,
                            const ShadingOptions& shading) {
  if (mesh.empty()) core::ThrowInvalid("", "object", "empty", "the object mesh has no triangles");
  camera::ViewSet set;
  set.support_plane = Eigen::Vector4d(0, 0, 1, 0);
  const bool closed = mesh::CountBoundaryOrNonManifoldEdges(mesh) == 0 && mesh::Volume(mesh) > 0;
  for (size_t i = 0; i < cameras.size(); ++i) {
    camera::View view;
    char name[32];
    std::snprintf(name, sizeof name, "view_%03zu", i);
    view.name = name;
    view.camera = cameras[i];
    view.mask = RenderMask(mesh, cameras[i], closed);
    ShadingOptions s = shading;
    s.seed = shading.seed + i;
    view.image = RenderShaded(mesh, cameras[i], s);
    set.views.push_back(std::move(view));
  }
  return set;
}

}  // namespace visgrasp::scene
