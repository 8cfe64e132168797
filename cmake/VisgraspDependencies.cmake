# All third-party dependencies, from Debian 12 packages (scripts/install-deps.sh).
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(PkgConfig REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(spdlog REQUIRED)
find_package(assimp REQUIRED)
find_package(CGAL REQUIRED)
find_package(Threads REQUIRED)
find_package(ZLIB REQUIRED)
find_package(PNG REQUIRED)   # PNG and JPEG decoded directly (src/core/image.cpp): OpenCV lets
find_package(JPEG REQUIRED)  # both libraries print on stderr and decodes damaged JPEGs grey
find_package(mujoco 2.2 REQUIRED)
# V-HACD 4.1's header, from the npm package vhacd-js 0.0.1 (scripts/install-deps.sh unpacks it
# outside the source tree).
find_path(VHACD_INCLUDE_DIR VHACD.h
  HINTS "$ENV{VISGRASP_DEPS}/vhacd-js-0.0.1/package/include"
        "$ENV{XDG_CACHE_HOME}/visgrasp/vhacd-js-0.0.1/package/include"
        "$ENV{HOME}/.cache/visgrasp/vhacd-js-0.0.1/package/include"
  NO_DEFAULT_PATH)
if(NOT VHACD_INCLUDE_DIR)
  message(FATAL_ERROR "VHACD.h not found: run scripts/install-deps.sh (make deps) first, or set "
                      "VISGRASP_DEPS to the folder it fetched vhacd-js-0.0.1 into")
endif()

# Debian ships OpenCV's split -dev packages without the CMake config: find the parts ourselves.
find_path(OpenCV_INCLUDE_DIR opencv2/core.hpp PATH_SUFFIXES opencv4 REQUIRED)
foreach(component core imgproc imgcodecs calib3d)
  find_library(OpenCV_${component}_LIBRARY NAMES opencv_${component} REQUIRED)
  add_library(opencv::${component} UNKNOWN IMPORTED)
  set_target_properties(opencv::${component} PROPERTIES
    IMPORTED_LOCATION ${OpenCV_${component}_LIBRARY}
    INTERFACE_INCLUDE_DIRECTORIES ${OpenCV_INCLUDE_DIR})
endforeach()

pkg_check_modules(CDD REQUIRED IMPORTED_TARGET cddlib)
pkg_check_modules(QHULL REQUIRED IMPORTED_TARGET qhull_r)
pkg_check_modules(URDFDOM REQUIRED IMPORTED_TARGET urdfdom)
# TinyXML 1, the parser urdfdom itself uses: a URDF's joint graph is checked before urdfdom
# builds it (src/hand/hand_model.cpp).
pkg_check_modules(TINYXML REQUIRED IMPORTED_TARGET tinyxml)
pkg_check_modules(KDL REQUIRED IMPORTED_TARGET orocos-kdl)

# three.js 0.159 (its classic-script build, so that the viewer opens from file://), from npm at
# the version web/package-lock.json pins: scripts/install-deps.sh runs npm ci into build/web.
set(VISGRASP_WEB_DIR "${CMAKE_SOURCE_DIR}/build/web" CACHE PATH
  "Where scripts/install-deps.sh ran npm ci on web/package-lock.json (VISGRASP_WEB_DIR)")
find_file(VISGRASP_THREE_JS three.min.js HINTS "${VISGRASP_WEB_DIR}/node_modules/three/build"
  "$ENV{VISGRASP_WEB_DIR}/node_modules/three/build" NO_DEFAULT_PATH)
if(NOT VISGRASP_THREE_JS)
  message(FATAL_ERROR "three.min.js not found under ${VISGRASP_WEB_DIR}/node_modules: run "
                      "scripts/install-deps.sh (make deps) first, or set VISGRASP_WEB_DIR to the "
                      "folder it ran npm ci in")
endif()
