find_package(GTest REQUIRED)
include(GoogleTest)

set(VISGRASP_TESTS
  core/error_test.cpp
  camera/camera_test.cpp
  camera/view_set_test.cpp
  mesh/mesh_test.cpp
  scene/objects_test.cpp
  scene/render_test.cpp
  vision/silhouette_test.cpp
  vision/segmentation_test.cpp
  recon/preshape_test.cpp
  recon/surface_test.cpp
  hand/hand_model_test.cpp
  hand/kinematics_test.cpp
  grasp/planner_test.cpp
  grasp/hand_barrier_test.cpp
  grasp/hand_first_test.cpp
  physics/physics_test.cpp
  physics/hand_physics_test.cpp
  traj/trajectory_test.cpp
  eval/grasp_quality_test.cpp
  eval/oracle_test.cpp
  viz/figures_test.cpp
  pipeline/plan_test.cpp
  pipeline/run_test.cpp
  pipeline/gate_test.cpp
)
add_executable(visgrasp_tests ${VISGRASP_TESTS} test_main.cpp)
# ${PROJECT_SOURCE_DIR}/src: the mesh tests compare visgrasp's readers with assimp's (internal/).
target_include_directories(visgrasp_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/src)
target_compile_options(visgrasp_tests PRIVATE -Wall -Wextra -Wpedantic)
target_compile_definitions(visgrasp_tests PRIVATE
  VISGRASP_SHARED_DATA="${VISGRASP_SHARED_DATA}"
  VISGRASP_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  VISGRASP_CLI="$<TARGET_FILE:visgrasp_cli>")
target_link_libraries(visgrasp_tests PRIVATE visgrasp::visgrasp GTest::gtest
  opencv::core opencv::calib3d opencv::imgproc opencv::imgcodecs ZLIB::ZLIB
  PkgConfig::QHULL)  # GraspQuality compares with qhull's merged hull itself
add_dependencies(visgrasp_tests visgrasp_cli)
gtest_discover_tests(visgrasp_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)

# The command-line contract: exit codes and one-line errors.
add_executable(visgrasp_cli_tests cli/cli_test.cpp test_main.cpp)
target_include_directories(visgrasp_cli_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(visgrasp_cli_tests PRIVATE
  VISGRASP_SHARED_DATA="${VISGRASP_SHARED_DATA}"
  VISGRASP_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  VISGRASP_CLI="$<TARGET_FILE:visgrasp_cli>")
target_link_libraries(visgrasp_cli_tests PRIVATE visgrasp::visgrasp GTest::gtest)
add_dependencies(visgrasp_cli_tests visgrasp_cli)
gtest_discover_tests(visgrasp_cli_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)

# The installed package: a consumer built with find_package and with pkg-config (not in the
# sanitizer builds, whose library a plain consumer cannot link).
if(VISGRASP_SANITIZE STREQUAL "")
  add_test(NAME Install.ConsumerBuildsWithFindPackageAndPkgConfig
    COMMAND ${CMAKE_COMMAND} -DBUILD_DIR=${CMAKE_BINARY_DIR} -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
            -DCXX=${CMAKE_CXX_COMPILER} -P ${PROJECT_SOURCE_DIR}/tests/cmake_export/run.cmake)
  set_tests_properties(Install.ConsumerBuildsWithFindPackageAndPkgConfig PROPERTIES TIMEOUT 300)
endif()

# The Python package (python/, docs/python.md), with pytest.
if(VISGRASP_BUILD_PYTHON)
  add_test(NAME Python.pytest
    COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider -W ignore::DeprecationWarning
      ${CMAKE_CURRENT_SOURCE_DIR}/python)
  set_tests_properties(Python.pytest PROPERTIES TIMEOUT 300 ENVIRONMENT
    "PYTHONPATH=${CMAKE_BINARY_DIR}/python;PYTHONDONTWRITEBYTECODE=1;VISGRASP_CLI=$<TARGET_FILE:visgrasp_cli>")
endif()

# The browser viewer in Debian's headless chromium, driven by playwright-core from build/web
# (docs/viewer.md), and the GLB scene checked by the Khronos validator (npm gltf-validator):
# skipped (exit 77) when chromium or the npm packages are absent.
find_program(VISGRASP_NODE node)
if(VISGRASP_NODE)
  add_test(NAME Viewer.HeadlessChromium
    COMMAND ${VISGRASP_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/viewer/viewer_test.mjs
      $<TARGET_FILE:visgrasp_cli> ${VISGRASP_WEB_DIR} ${CMAKE_CURRENT_BINARY_DIR}/viewer_test
      ${CMAKE_CURRENT_BINARY_DIR}/viewer_test_screenshot.png)
  set_tests_properties(Viewer.HeadlessChromium PROPERTIES TIMEOUT 300 SKIP_RETURN_CODE 77)
  add_test(NAME Formats.GlbIsValidGltf
    COMMAND ${VISGRASP_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/viewer/glb_test.mjs
      $<TARGET_FILE:visgrasp_cli> ${VISGRASP_WEB_DIR} ${CMAKE_CURRENT_BINARY_DIR}/glb_test)
  set_tests_properties(Formats.GlbIsValidGltf PROPERTIES TIMEOUT 300 SKIP_RETURN_CODE 77)
else()
  message(STATUS "node not found: the browser viewer's test (Viewer.HeadlessChromium) is not registered")
endif()

# The readers' fuzz harnesses: their seeds and every input a fuzzer found, replayed here; the
# libFuzzer executables themselves in the fuzz build (tests/fuzz/CMakeLists.txt).
add_subdirectory(fuzz)
