// Helpers shared by the tests: where the shared public data is, skipping when it is absent,
// and small scenes built in the test itself.
#pragma once

#include <gtest/gtest.h>

#include <unistd.h>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <cmath>

#include "visgrasp/core/error.hpp"
#include "visgrasp/mesh/mesh.hpp"
#include "visgrasp/pipeline/scene_input.hpp"
#include "visgrasp/vision/silhouette.hpp"

namespace visgrasp::testing {

/// A closed axis-aligned box, half extents `h`, centred at `c`, outward triangles.
inline mesh::TriangleMesh BoxMesh(const Eigen::Vector3d& h, const Eigen::Vector3d& c) {
  mesh::TriangleMesh m;
  for (int k = 0; k < 8; ++k)
    m.vertices.push_back(c + Eigen::Vector3d(k & 1 ? h.x() : -h.x(), k & 2 ? h.y() : -h.y(),
                                             k & 4 ? h.z() : -h.z()));
  const int faces[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4},
                           {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  for (const auto& f : faces) {
    m.triangles.emplace_back(f[0], f[1], f[2]);
    m.triangles.emplace_back(f[0], f[2], f[3]);
  }
  return m;
}

/// A closed upright prism of `sides` sides (a can): radius r, height h, standing on z = z0,
/// outward triangles.
inline mesh::TriangleMesh Prism(double r, double h, double z0 = 0, int sides = 48) {
  mesh::TriangleMesh m;
  for (int k = 0; k < sides; ++k) {
    const double a = 2 * M_PI * k / sides;
    m.vertices.emplace_back(r * std::cos(a), r * std::sin(a), z0);
    m.vertices.emplace_back(r * std::cos(a), r * std::sin(a), z0 + h);
  }
  m.vertices.emplace_back(0, 0, z0);
  m.vertices.emplace_back(0, 0, z0 + h);
  const int bottom = 2 * sides, top = 2 * sides + 1;
  for (int k = 0; k < sides; ++k) {
    const int a0 = 2 * k, a1 = 2 * k + 1, b0 = 2 * ((k + 1) % sides), b1 = b0 + 1;
    m.triangles.emplace_back(a0, b0, b1);
    m.triangles.emplace_back(a0, b1, a1);
    m.triangles.emplace_back(bottom, b0, a0);
    m.triangles.emplace_back(top, a1, b1);
  }
  return m;
}

/// The Middlebury dino's published silhouette recipe (docs/preshape.md): threshold 0.19, no
/// opening or closing, dilate 10, erode 7.
inline void UseMiddleburyRecipe(vision::SilhouetteOptions& o) {
  o.threshold = 0.19;
  o.mode = vision::ThresholdMode::kFixed;
  o.open_px = o.close_px = 0;
  o.dilate_px = 10;
  o.erode_px = 7;
}

inline std::string SharedData(const std::string& rel) {
  return (std::filesystem::path(VISGRASP_SHARED_DATA) / rel).string();
}

/// The Middlebury dino (../shared/data/views/dinoSparseRing) as a scene: 16 real views.
inline pipeline::Scene DinoScene() {
  pipeline::SceneSource source;
  source.views_dir = SharedData("views/dinoSparseRing");
  return pipeline::LoadScene(source);
}

/// Skips the current test, with a message, when the shared data is not there.
#define VISGRASP_REQUIRE_SHARED(rel)                                                 \
  do {                                                                               \
    if (!std::filesystem::exists(::visgrasp::testing::SharedData(rel))) {            \
      GTEST_SKIP() << "shared data absent: " << ::visgrasp::testing::SharedData(rel) \
                   << " (tests on real data skipped)";                               \
    }                                                                                \
  } while (false)

/// The checks of VISGRASP_EXPECT_ERROR on a caught error.
inline void ExpectError(const core::Error& error, const std::string& substring,
                        std::optional<core::ErrorKind> kind) {
  EXPECT_NE(std::string(error.what()).find(substring), std::string::npos)
      << "expected \"" << substring << "\" in the message: " << error.what();
  if (kind) {
    EXPECT_EQ(static_cast<int>(error.kind()), static_cast<int>(*kind)) << error.what();
  }
}

/// Expects `statement` to throw core::Error of `error_kind` (std::nullopt: any) whose message
/// contains `substring` (as Drake's DRAKE_EXPECT_THROWS_MESSAGE): the message is part of the
/// contract, not only the type.
#define VISGRASP_EXPECT_ERROR(statement, error_kind, substring)                     \
  do {                                                                              \
    SCOPED_TRACE(#statement);                                                       \
    bool visgrasp_thrown = false;                                                   \
    try {                                                                           \
      statement;                                                                    \
    } catch (const ::visgrasp::core::Error& visgrasp_error) {                       \
      visgrasp_thrown = true;                                                       \
      ::visgrasp::testing::ExpectError(visgrasp_error, substring, error_kind);      \
    }                                                                               \
    if (!visgrasp_thrown) ADD_FAILURE() << #statement " did not throw core::Error"; \
  } while (false)

/// As VISGRASP_EXPECT_ERROR, whatever the error's kind.
#define VISGRASP_EXPECT_THROW_MESSAGE(statement, substring) \
  VISGRASP_EXPECT_ERROR(statement, std::nullopt, substring)

/// A fresh, empty temporary folder for one test; removed when the test program exits.
inline std::string TempDir(const std::string& name) {
  struct Cleanup {
    std::vector<std::filesystem::path> dirs;
    ~Cleanup() {
      std::error_code ec;
      for (const auto& d : dirs) std::filesystem::remove_all(d, ec);
    }
  };
  static Cleanup cleanup;
  auto dir = std::filesystem::temp_directory_path() /
             ("visgrasp_test_" + name + "_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  cleanup.dirs.push_back(dir);
  return dir.string();
}

}  // namespace visgrasp::testing
