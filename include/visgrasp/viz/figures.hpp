// Figures of a run, rendered headlessly by our own rasteriser (scene/render) with OpenCV drawing
// on top: the paper's Fig. 6 (the elastic surface at several steps, over the object), Fig. 7
// (the final grasp: surface, the floating grasp points' paths, the approach paths, the
// contacts, the grasp plane, the centre of mass), and a contact sheet of the silhouettes.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

#include "visgrasp/camera/camera.hpp"
#include "visgrasp/core/image.hpp"
#include "visgrasp/mesh/mesh.hpp"
#include "visgrasp/physics/physics.hpp"
#include "visgrasp/recon/surface.hpp"

namespace visgrasp::viz {

/// A camera for figures: looking at `centre` from the side `view_dir` points to, at a distance
/// that frames a sphere of `radius`, with the world's z up in the image.
camera::Camera FigureCamera(const Eigen::Vector3d& centre, const Eigen::Vector3d& view_dir,
                            double radius, int width = 800, int height = 600);

/// \brief Fig. 6: 2 x 2 panels with the surface at four snapshots (first, two intermediate, the
/// final), shaded in blue over the true object (grey) when known, each labelled with its step.
core::Image EvolutionFigure(const camera::Camera& camera,
                            const std::vector<std::shared_ptr<const recon::Snapshot>>& snapshots,
                            const mesh::TriangleMesh* truth);

struct GraspDrawing {
  std::vector<std::vector<Eigen::Vector3d>> floating_paths;  ///< per finger (yellow)
  std::vector<std::vector<Eigen::Vector3d>> approach_paths;  ///< per finger (cyan)
  std::vector<Eigen::Vector3d> contacts, normals;            ///< final contacts (red), normals
  std::vector<Eigen::Vector3d> true_contacts;                ///< on the true object (orange)
  /// The hand at the grasp (viz::HandSurface), drawn half transparent in tan; may be empty.
  mesh::TriangleMesh hand;
  Eigen::Vector3d centre_of_mass = Eigen::Vector3d::Zero();  ///< (green)
  std::string caption;
};

/// \brief Fig. 7: the final surface shaded (the true object in grey behind it when known) with
/// the grasp drawn over it: the hand at its final configuration (half transparent, when given),
/// floating paths, approach paths, contacts with their normals, the grasp polygon, the centre of
/// mass.
core::Image GraspFigure(const camera::Camera& camera, const mesh::TriangleMesh& surface,
                        const mesh::TriangleMesh* truth, const GraspDrawing& grasp);

/// The silhouette overlays (one per view) tiled in a sheet `columns` wide, each scaled to
/// `tile_width` pixels.
core::Image ContactSheet(const std::vector<core::Image>& tiles, int columns = 4,
                         int tile_width = 320);

/// The object's displacement under each disturbance of a physics run (physics/physics.hpp):
/// per direction its translation (mm) and rotation (deg) as bars, the limits as lines, the
/// verdict as the title.
core::Image PhysicsFigure(const physics::PhysicsResult& result);

}  // namespace visgrasp::viz
