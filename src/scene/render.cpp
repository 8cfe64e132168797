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

core::Image RenderShaded(const mesh::TriangleMesh& mesh, const camera::Camera& cam,
                         const ShadingOptions& o) {
  const int W = cam.width, H = cam.height;
  core::Image img(W, H, 3, 0);
  // Background first: a dark plain one, or the table z = 0 in wood with 5 cm tiles.
  for (int v = 0; v < H; ++v) {
    for (int u = 0; u < W; ++u) {
      Eigen::Vector3d rgb(0.07, 0.07, 0.08);
      if (o.background == Background::kTable) {
        const camera::Ray ray = cam.BackProject({double(u), double(v)});
        if (ray.direction.z() < -1e-9) {
          const double s = -ray.origin.z() / ray.direction.z();
          const Eigen::Vector3d p = ray.origin + s * ray.direction;
          const bool tile = (static_cast<long>(std::floor(p.x() / 0.05)) +
                             static_cast<long>(std::floor(p.y() / 0.05))) %
                                2 ==
                            0;
          rgb = tile ? Eigen::Vector3d(0.45, 0.33, 0.22) : Eigen::Vector3d(0.40, 0.29, 0.19);
        } else {
          rgb = Eigen::Vector3d(0.55, 0.58, 0.62);
        }
      }
      for (int c = 0; c < 3; ++c)
        img.at(u, v, c) = static_cast<std::uint8_t>(std::lround(255 * rgb[c]));
    }
  }
  const Projected pr = ProjectVertices(mesh, cam);
  std::vector<double> zbuf(static_cast<size_t>(W) * H, std::numeric_limits<double>::infinity());
  const Eigen::Vector3d light = o.light_dir_world.normalized();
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
    RasteriseTriangle(pr.uv[t[0]], pr.uv[t[1]], pr.uv[t[2]], W, H,
                      [&](int u, int v, double w0, double w1, double w2) {
                        // Perspective-correct depth: 1/z is affine in the image.
                        const double z = 1.0 / (w0 / z0 + w1 / z1 + w2 / z2);
                        double& zb = zbuf[static_cast<size_t>(v) * W + u];
                        if (z >= zb) return;
                        zb = z;
                        for (int c = 0; c < 3; ++c) {
                          img.at(u, v, c) = static_cast<std::uint8_t>(
                              std::lround(std::clamp(255 * lambert * o.object_rgb[c], 0.0, 255.0)));
                        }
                      });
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
