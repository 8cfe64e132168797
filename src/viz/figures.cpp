#include "visgrasp/viz/figures.hpp"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

#include "internal/opencv_image.hpp"
#include "visgrasp/core/error.hpp"
#include "visgrasp/scene/render.hpp"

namespace visgrasp::viz {
namespace {

using Eigen::Vector3d;
using internal::FromMat;
using internal::Wrap;

// The shaded surface blended over `base` where its mask covers, with opacity `alpha`.
void Overlay(cv::Mat& base, const mesh::TriangleMesh& m, const camera::Camera& cam,
             const Eigen::Vector3d& rgb, double alpha) {
  if (m.empty()) return;
  scene::ShadingOptions o;
  o.object_rgb = rgb;
  o.ambient = 0.35;
  const core::Image shaded = scene::RenderShaded(m, cam, o);
  const core::Image mask = scene::RenderMask(m, cam);
  const cv::Mat s = Wrap(shaded), k = Wrap(mask);
  for (int v = 0; v < base.rows; ++v)
    for (int u = 0; u < base.cols; ++u) {
      if (k.at<std::uint8_t>(v, u) == 0) continue;
      cv::Vec3b& b = base.at<cv::Vec3b>(v, u);
      const cv::Vec3b& c = s.at<cv::Vec3b>(v, u);
      for (int ch = 0; ch < 3; ++ch)
        b[ch] = static_cast<std::uint8_t>(std::lround((1 - alpha) * b[ch] + alpha * c[ch]));
    }
}

cv::Mat Background(const camera::Camera& cam, const mesh::TriangleMesh* truth) {
  cv::Mat base(cam.height, cam.width, CV_8UC3, cv::Scalar(250, 250, 250));
  if (truth != nullptr) Overlay(base, *truth, cam, {0.7, 0.7, 0.7}, 1.0);
  return base;
}

bool Pixel(const camera::Camera& cam, const Vector3d& p, cv::Point* out) {
  Eigen::Vector2d uv;
  if (!cam.Project(p, &uv)) return false;
  *out = cv::Point(static_cast<int>(std::lround(uv.x())), static_cast<int>(std::lround(uv.y())));
  return true;
}

void Polyline(cv::Mat& img, const camera::Camera& cam, const std::vector<Vector3d>& pts,
              const cv::Scalar& colour, int thickness) {
  std::vector<cv::Point> px;
  for (const auto& p : pts) {
    cv::Point q;
    if (Pixel(cam, p, &q)) px.push_back(q);
  }
  if (px.size() >= 2)
    cv::polylines(img, std::vector<std::vector<cv::Point>>{px}, false, colour, thickness,
                  cv::LINE_AA);
}

void Label(cv::Mat& img, const std::string& text, cv::Point at, double scale = 0.6) {
  cv::putText(img, text, at, cv::FONT_HERSHEY_SIMPLEX, scale, cv::Scalar(20, 20, 20), 1,
              cv::LINE_AA);
}

}  // namespace

camera::Camera FigureCamera(const Vector3d& centre, const Vector3d& view_dir, double radius,
                            int width, int height) {
  camera::Camera c;
  c.width = width;
  c.height = height;
  const double hfov = 40 * M_PI / 180;
  const double f = camera::FocalFromHorizontalFov(width, hfov);
  c.K << f, 0, width / 2.0, 0, f, height / 2.0, 0, 0, 1;
  const double vfov = 2 * std::atan(height / (2 * f));
  const double distance = 1.15 * radius / std::sin(0.5 * std::min(hfov, vfov));
  Vector3d d = view_dir.normalized();
  if (!(d.squaredNorm() > 0.5)) d = Vector3d(1, -1, 0.8).normalized();
  Vector3d up = Vector3d::UnitZ();
  if (std::abs(d.dot(up)) > 0.95) up = Vector3d::UnitY();
  c.T_world_cam = camera::LookAt(centre + distance * d, centre, up);
  return c;
}

core::Image EvolutionFigure(const camera::Camera& cam,
                            const std::vector<std::shared_ptr<const recon::Snapshot>>& snaps,
                            const mesh::TriangleMesh* truth) {
  if (snaps.empty()) {
    core::ThrowInvalid("", "snapshots", "0", "the evolution figure needs the kept snapshots");
  }
  const size_t n = snaps.size();
  const size_t picks[4] = {0, n / 3, (2 * n) / 3, n - 1};
  const cv::Mat bg = Background(cam, truth);
  cv::Mat sheet(2 * cam.height, 2 * cam.width, CV_8UC3, cv::Scalar(255, 255, 255));
  for (int k = 0; k < 4; ++k) {
    const recon::Snapshot& s = *snaps[picks[k]];
    cv::Mat panel = bg.clone();
    Overlay(panel, recon::GridMesh(s.grid, s.positions), cam, {0.35, 0.55, 0.95}, 0.55);
    Label(panel,
          (s.final ? "final surface, step " : "step ") + std::to_string(s.step) +
              (truth != nullptr ? " (grey: the true object)" : ""),
          {12, 28});
    panel.copyTo(sheet(cv::Rect((k % 2) * cam.width, (k / 2) * cam.height, cam.width, cam.height)));
  }
  return FromMat(sheet);
}

core::Image GraspFigure(const camera::Camera& cam, const mesh::TriangleMesh& surface,
                        const mesh::TriangleMesh* truth, const GraspDrawing& g) {
  cv::Mat img = Background(cam, truth);
  Overlay(img, surface, cam, {0.35, 0.55, 0.95}, truth != nullptr ? 0.5 : 1.0);
  Overlay(img, g.hand, cam, {0.85, 0.65, 0.45}, 0.6);
  // Colours are RGB (our images are RGB).
  const cv::Scalar yellow(235, 200, 0), cyan(0, 170, 220), red(220, 30, 30), green(20, 160, 40),
      magenta(200, 0, 200), orange(255, 130, 0);
  for (const auto& p : g.floating_paths) Polyline(img, cam, p, yellow, 2);
  for (const auto& p : g.approach_paths) Polyline(img, cam, p, cyan, 2);
  if (g.contacts.size() >= 3) {
    std::vector<Vector3d> loop = g.contacts;
    loop.push_back(g.contacts.front());
    Polyline(img, cam, loop, magenta, 1);
  }
  double scale = 0;
  for (size_t i = 1; i < g.contacts.size(); ++i)
    scale = std::max(scale, (g.contacts[i] - g.contacts[0]).norm());
  for (size_t i = 0; i < g.contacts.size(); ++i) {
    cv::Point c;
    if (!Pixel(cam, g.contacts[i], &c)) continue;
    if (i < g.normals.size())
      Polyline(img, cam, {g.contacts[i], g.contacts[i] + 0.15 * scale * g.normals[i]}, red, 1);
    cv::circle(img, c, 6, red, cv::FILLED, cv::LINE_AA);
  }
  for (const auto& t : g.true_contacts) {
    cv::Point c;
    if (Pixel(cam, t, &c)) cv::circle(img, c, 4, orange, 2, cv::LINE_AA);
  }
  cv::Point com;
  if (Pixel(cam, g.centre_of_mass, &com)) {
    cv::drawMarker(img, com, green, cv::MARKER_CROSS, 18, 2, cv::LINE_AA);
  }
  // The caption over as many lines as it needs (split at "; ").
  int y = 26;
  for (size_t start = 0; start < g.caption.size();) {
    size_t end = g.caption.find("; ", start);
    if (end == std::string::npos) end = g.caption.size();
    Label(img, g.caption.substr(start, end - start), {12, y}, 0.55);
    y += 24;
    start = end + 2;
  }
  Label(img, "yellow: floating grasp points   cyan: approach   red: contacts and normals",
        {12, cam.height - 34}, 0.45);
  Label(img,
        std::string("magenta: grasp polygon   green: centre of mass   orange: contacts on the true "
                    "object") +
            (g.hand.empty() ? "" : "   tan: the hand"),
        {12, cam.height - 12}, 0.45);
  return FromMat(img);
}

core::Image ContactSheet(const std::vector<core::Image>& tiles, int columns, int tile_width) {
  if (tiles.empty()) core::ThrowInvalid("", "tiles", "0", "a contact sheet needs images");
  const cv::Mat first = Wrap(tiles[0]);
  const int tile_height = std::max(1, first.rows * tile_width / std::max(1, first.cols));
  const int rows = (static_cast<int>(tiles.size()) + columns - 1) / columns;
  cv::Mat sheet(rows * tile_height, columns * tile_width, CV_8UC3, cv::Scalar(255, 255, 255));
  for (size_t i = 0; i < tiles.size(); ++i) {
    cv::Mat t = Wrap(tiles[i]), rgb, small;
    if (t.channels() == 1) {
      cv::cvtColor(t, rgb, cv::COLOR_GRAY2RGB);
    } else {
      rgb = t;
    }
    cv::resize(rgb, small, cv::Size(tile_width, tile_height), 0, 0, cv::INTER_AREA);
    const int c = static_cast<int>(i) % columns, r = static_cast<int>(i) / columns;
    small.copyTo(sheet(cv::Rect(c * tile_width, r * tile_height, tile_width, tile_height)));
  }
  return FromMat(sheet);
}

core::Image PhysicsFigure(const physics::PhysicsResult& r) {
  const int w = 720, h = 360, top = 50, bottom = 300;
  cv::Mat img(h, w, CV_8UC3, cv::Scalar(250, 250, 250));
  std::string title = std::string("physics (") + physics::ToString(r.model) + ", mu " +
                      core::ToText(r.mu) + ", " + core::ToText(r.mass_kg) +
                      " kg): " + physics::ToString(r.verdict);
  Label(img, title, cv::Point(12, 24), 0.55);
  // Two panels: translation (limit 20 mm) and rotation (limit 15 deg), each scaled to 1.5 times
  // its limit or to the largest value.
  const double limits[2] = {1e3 * 0.02, 15.0};
  // One bar per push direction, and the lift-and-shake's largest motion when it ran.
  std::vector<physics::DirectionResult> bars = r.directions;
  if (r.shake)
    bars.push_back({"shake", r.shake->translation_m, r.shake->rotation_deg, r.shake->held});
  const int step = bars.size() > 6 ? 290 / static_cast<int>(bars.size()) : 48;
  const char* units[2] = {"translation (mm)", "rotation (deg)"};
  for (int panel = 0; panel < 2; ++panel) {
    const int x0 = 40 + panel * 350, x1 = x0 + 300;
    double top_value = 1.5 * limits[panel];
    for (const auto& d : bars)
      top_value = std::max(top_value, panel == 0 ? 1e3 * d.translation_m : d.rotation_deg);
    auto y_of = [&](double v) {
      return static_cast<int>(std::lround(bottom - (bottom - top) * v / top_value));
    };
    cv::line(img, cv::Point(x0, bottom), cv::Point(x1, bottom), cv::Scalar(60, 60, 60), 1);
    cv::line(img, cv::Point(x0, y_of(limits[panel])), cv::Point(x1, y_of(limits[panel])),
             cv::Scalar(220, 40, 40), 1, cv::LINE_AA);
    Label(img, std::string(units[panel]) + ", limit " + core::ToText(limits[panel]),
          cv::Point(x0, bottom + 45), 0.45);
    for (size_t k = 0; k < bars.size(); ++k) {
      const auto& d = bars[k];
      const double v = panel == 0 ? 1e3 * d.translation_m : d.rotation_deg;
      const int bx = x0 + 10 + static_cast<int>(k) * step;
      cv::rectangle(img, cv::Point(bx, y_of(v)), cv::Point(bx + 30, bottom),
                    d.held ? cv::Scalar(40, 120, 170) : cv::Scalar(200, 40, 40), cv::FILLED);
      Label(img, d.axis, cv::Point(bx + 2, bottom + 20), 0.45);
    }
  }
  if (r.directions.empty()) Label(img, r.reason.substr(0, 90), cv::Point(12, 180), 0.45);
  return FromMat(img);
}

}  // namespace visgrasp::viz
