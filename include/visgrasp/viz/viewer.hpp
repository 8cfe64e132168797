// The browser viewer of a run (docs/viewer.md): RUN_DIR/viewer/ holds a static page that works
// from the run folder with no network (three.js 0.159 copied beside it): the true object, the
// reconstruction with a slider over its snapshots, the floating grasp points' traces, the
// approach paths, the contacts with their normals and friction cones, the grasp plane and the
// centre of mass, the hand (its collision geometry placed by forward kinematics) along the joint
// trajectory with play and pause, the cameras as frusta.
#pragma once

#include <string>

namespace visgrasp::viz {

struct ViewerOptions {
  /// The hand's URDF or a shipped name; empty: the one result.json names (grasp.hand.urdf).
  std::string hand;
};

struct ViewerReport {
  std::string index;  ///< RUN_DIR/viewer/index.html
  int snapshots = 0;  ///< surfaces on the slider (the snapshots, else the final surface)
  int frames = 0;     ///< hand poses (trajectory points, else 1 at the grasp, else 0)
  int hand_pieces = 0;
  int cameras = 0;
  bool truth = false;
  size_t scene_bytes = 0;  ///< scene.js
};

/// \brief Writes RUN_DIR/viewer/: index.html, viewer.js, three.min.js and scene.js (the run's
/// geometry as one script, so that the page opens from file:// without fetching). Reads
/// RUN_DIR/result.json and the files it names, views.yaml (in the run folder, else the run's
/// source) and the hand. Throws core::Error naming the file and field of what is missing or
/// malformed; nothing is written until every input has been read.
ViewerReport WriteViewer(const std::string& run_dir, const ViewerOptions& options = {});

/// \brief Writes the run as one binary glTF 2.0 file (assimp's glb2 exporter; docs/formats.md,
/// "GLB scene"): the true object (grey), the final reconstruction (blue), the hand at the grasp
/// (each finger at its contact; one node per piece of its collision geometry), the contacts as
/// 3 mm spheres (red); metres, and y up as glTF wants (the root node turns our z-up world). Reads
/// what WriteViewer reads; throws core::Error the same way and when the file cannot be written.
ViewerReport WriteGlb(const std::string& run_dir, const std::string& glb_path,
                      const ViewerOptions& options = {});

/// The page's static files, as the library carries them (web/viewer/ in the source tree;
/// three.js from web/package-lock.json).
const std::string& ViewerHtml();
const std::string& ViewerScript();
const std::string& ThreeJs();

}  // namespace visgrasp::viz
