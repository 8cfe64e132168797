add_library(visgrasp SHARED
  core/error.cpp
  core/log.cpp
  core/image.cpp
  camera/camera.cpp
  camera/view_set.cpp
  mesh/mesh.cpp
  mesh/readers.cpp
  mesh/implicit.cpp
  mesh/distance.cpp
  scene/objects.cpp
  scene/cameras.cpp
  scene/render.cpp
  vision/silhouette.cpp
  vision/segment.cpp
  recon/preshape.cpp
  recon/surface.cpp
  hand/hand_model.cpp
  hand/kinematics.cpp
  grasp/planner.cpp
  grasp/hand_barrier.cpp
  grasp/search.cpp
  grasp/hand_first.cpp
  traj/ros.cpp
  traj/trajectory.cpp
  viz/figures.cpp
  viz/hand_mesh.cpp
  viz/viewer.cpp
  ${CMAKE_CURRENT_BINARY_DIR}/viewer_assets.cpp
  pipeline/scene_input.cpp
  pipeline/config.cpp
  pipeline/result.cpp
  pipeline/plan.cpp
  pipeline/run.cpp
  pipeline/batch.cpp
  eval/reconstruction.cpp
  eval/grasp_quality.cpp
  eval/oracle.cpp
  physics/decompose.cpp
  physics/hand_sim.cpp
  physics/squeeze.cpp
  physics/mujoco_model.cpp
  physics/simulate.cpp
  physics/vhacd.cpp
)
add_library(visgrasp::visgrasp ALIAS visgrasp)
# The browser viewer's page (web/viewer/) and three.js (npm, web/package-lock.json, installed by
# scripts/install-deps.sh into VISGRASP_WEB_DIR), carried inside the library.
set(VISGRASP_VIEWER_FILES ${PROJECT_SOURCE_DIR}/web/viewer/index.html
  ${PROJECT_SOURCE_DIR}/web/viewer/viewer.js ${VISGRASP_THREE_JS})
string(JOIN "|" VISGRASP_VIEWER_FILES_ARG ${VISGRASP_VIEWER_FILES})
add_custom_command(OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/viewer_assets.cpp
  COMMAND ${CMAKE_COMMAND} -DOUT=${CMAKE_CURRENT_BINARY_DIR}/viewer_assets.cpp
    "-DNAMES=ViewerHtml|ViewerScript|ThreeJs" "-DFILES=${VISGRASP_VIEWER_FILES_ARG}"
    -P ${PROJECT_SOURCE_DIR}/cmake/EmbedText.cmake
  DEPENDS ${VISGRASP_VIEWER_FILES} ${PROJECT_SOURCE_DIR}/cmake/EmbedText.cmake
  COMMENT "Embedding the viewer's page and three.js" VERBATIM)
target_include_directories(visgrasp PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
  PRIVATE ${PROJECT_SOURCE_DIR}/src)
set_target_properties(visgrasp PROPERTIES VERSION ${PROJECT_VERSION}
  SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR} EXPORT_NAME visgrasp)
# -Wno-restrict: GCC 12 reports a false positive inside std::string concatenation (GCC bug 105329).
target_compile_options(visgrasp PRIVATE -Wall -Wextra -Wpedantic $<$<CXX_COMPILER_ID:GNU>:-Wno-restrict>)
target_link_libraries(visgrasp
  PUBLIC Eigen3::Eigen Threads::Threads
  PRIVATE opencv::core opencv::imgproc ZLIB::ZLIB PNG::PNG JPEG::JPEG
          yaml-cpp nlohmann_json::nlohmann_json spdlog::spdlog
          assimp::assimp CGAL::CGAL PkgConfig::CDD PkgConfig::QHULL PkgConfig::URDFDOM PkgConfig::TINYXML
          PkgConfig::KDL mujoco::mujoco)
# The shipped data: beside the installed library (share/visgrasp), else the source tree's.
file(RELATIVE_PATH VISGRASP_LIB_TO_DATA "/${CMAKE_INSTALL_LIBDIR}" "/${CMAKE_INSTALL_DATADIR}/visgrasp")
file(RELATIVE_PATH VISGRASP_PC_TO_PREFIX "/${CMAKE_INSTALL_LIBDIR}/pkgconfig" "/")
target_compile_definitions(visgrasp PRIVATE VISGRASP_DEFAULT_DATA_DIR="${PROJECT_SOURCE_DIR}/data"
  VISGRASP_RELATIVE_DATA_DIR="${VISGRASP_LIB_TO_DATA}")
# The readers of a user's files carry libFuzzer's coverage instrumentation in the fuzz build
# (the rest of the library only the sanitizers, so the test suite runs at their speed).
if(VISGRASP_FUZZ)
  set_property(SOURCE core/image.cpp camera/camera.cpp camera/view_set.cpp mesh/mesh.cpp
    mesh/readers.cpp hand/hand_model.cpp pipeline/config.cpp traj/ros.cpp
    APPEND PROPERTY COMPILE_OPTIONS -fsanitize=fuzzer-no-link)
endif()
# CGAL's headers are heavy and warn under -Wpedantic: keep the one file that needs them quiet.
set_source_files_properties(mesh/implicit.cpp mesh/distance.cpp PROPERTIES COMPILE_OPTIONS "-Wno-pedantic")
# V-HACD's header: its own code, built without our warnings or the sanitizers (its arithmetic is
# its own business; the sanitizer jobs check ours).
target_include_directories(visgrasp SYSTEM PRIVATE ${VHACD_INCLUDE_DIR})
set_source_files_properties(physics/vhacd.cpp PROPERTIES COMPILE_OPTIONS "-w;-fno-sanitize=all")

# cmake --install: the library, its public headers, the CMake package (find_package(visgrasp)
# gives visgrasp::visgrasp and finds Eigen and Threads), a relocatable visgrasp.pc and the
# shipped hands.
install(TARGETS visgrasp EXPORT visgraspTargets
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY ${PROJECT_SOURCE_DIR}/include/visgrasp DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY ${PROJECT_SOURCE_DIR}/data/hands DESTINATION ${CMAKE_INSTALL_DATADIR}/visgrasp)
set(VISGRASP_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/visgrasp)
install(EXPORT visgraspTargets NAMESPACE visgrasp:: DESTINATION ${VISGRASP_CMAKE_DIR})
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/visgraspConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/visgraspConfig.cmake INSTALL_DESTINATION ${VISGRASP_CMAKE_DIR})
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/visgraspConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/visgraspConfig.cmake
  ${CMAKE_CURRENT_BINARY_DIR}/visgraspConfigVersion.cmake DESTINATION ${VISGRASP_CMAKE_DIR})
configure_file(${PROJECT_SOURCE_DIR}/cmake/visgrasp.pc.in ${CMAKE_CURRENT_BINARY_DIR}/visgrasp.pc @ONLY)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/visgrasp.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)
