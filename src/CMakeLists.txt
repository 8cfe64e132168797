add_library(visgrasp
  core/error.cpp
  core/log.cpp
  core/image.cpp
  camera/camera.cpp
  camera/view_set.cpp
  mesh/mesh.cpp
  mesh/implicit.cpp
  mesh/distance.cpp
  scene/objects.cpp
  scene/cameras.cpp
  scene/render.cpp
  vision/silhouette.cpp
  recon/preshape.cpp
  recon/surface.cpp
  hand/hand_model.cpp
  hand/kinematics.cpp
  grasp/planner.cpp
  grasp/hand_barrier.cpp
  traj/trajectory.cpp
  viz/figures.cpp
  pipeline/scene_input.cpp
  pipeline/config.cpp
  pipeline/result.cpp
  pipeline/plan.cpp
  pipeline/run.cpp
  pipeline/batch.cpp
  eval/reconstruction.cpp
  eval/grasp_quality.cpp
)
add_library(visgrasp::visgrasp ALIAS visgrasp)
target_include_directories(visgrasp PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
  PRIVATE ${PROJECT_SOURCE_DIR}/src)
# -Wno-restrict: GCC 12 reports a false positive inside std::string concatenation (GCC bug 105329).
target_compile_options(visgrasp PRIVATE -Wall -Wextra -Wpedantic $<$<CXX_COMPILER_ID:GNU>:-Wno-restrict>)
target_link_libraries(visgrasp
  PUBLIC Eigen3::Eigen Threads::Threads
  PRIVATE opencv::core opencv::imgproc opencv::imgcodecs
          yaml-cpp nlohmann_json::nlohmann_json spdlog::spdlog
          assimp::assimp CGAL::CGAL PkgConfig::CDD PkgConfig::QHULL PkgConfig::URDFDOM
          PkgConfig::KDL)
target_compile_definitions(visgrasp PRIVATE VISGRASP_DEFAULT_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
# CGAL's headers are heavy and warn under -Wpedantic: keep the one file that needs them quiet.
set_source_files_properties(mesh/implicit.cpp mesh/distance.cpp PROPERTIES COMPILE_OPTIONS "-Wno-pedantic")
