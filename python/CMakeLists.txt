# The Python package: build/<type>/python/visgrasp/ holds the compiled _visgrasp module and the
# pure-Python layer, so that PYTHONPATH=build/release/python /usr/bin/python3 -c "import
# visgrasp" works after `make demo`. Debian's Python 3 (with its numpy) is pinned: the python3
# on PATH may be another build without numpy.
set(Python3_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "the Python the module is built for")
find_package(Python3 REQUIRED COMPONENTS Interpreter Development.Module)
set(PYBIND11_FINDPYTHON ON)
find_package(pybind11 2.10 CONFIG REQUIRED)

set(VISGRASP_PYTHON_DIR ${CMAKE_BINARY_DIR}/python/visgrasp)
# NO_EXTRAS: no link-time optimisation (it would double the build time of a thin wrapper).
pybind11_add_module(_visgrasp NO_EXTRAS src/module.cpp)
target_link_libraries(_visgrasp PRIVATE visgrasp_cli_options visgrasp::visgrasp)
target_compile_options(_visgrasp PRIVATE -Wall -Wextra)
set_target_properties(_visgrasp PROPERTIES
  LIBRARY_OUTPUT_DIRECTORY ${VISGRASP_PYTHON_DIR}
  BUILD_RPATH "$<TARGET_FILE_DIR:visgrasp::visgrasp>"
  INSTALL_RPATH "$ORIGIN/../../../../${CMAKE_INSTALL_LIBDIR}")

# The pure-Python files, copied beside the module at build time.
set(VISGRASP_PY_SOURCES visgrasp/__init__.py visgrasp/batch.py)
set(copied)
foreach(f ${VISGRASP_PY_SOURCES})
  add_custom_command(OUTPUT ${CMAKE_BINARY_DIR}/python/${f}
    COMMAND ${CMAKE_COMMAND} -E copy ${CMAKE_CURRENT_SOURCE_DIR}/${f} ${CMAKE_BINARY_DIR}/python/${f}
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${f})
  list(APPEND copied ${CMAKE_BINARY_DIR}/python/${f})
endforeach()
add_custom_target(visgrasp_python ALL DEPENDS ${copied} _visgrasp)

# Installed in Debian's layout under the prefix: PREFIX/lib/python3/dist-packages/visgrasp (with
# PREFIX /usr, on Debian's python3 path; else PYTHONPATH=PREFIX/lib/python3/dist-packages).
set(VISGRASP_PYTHON_INSTALL_DIR "lib/python3/dist-packages/visgrasp")
install(TARGETS _visgrasp LIBRARY DESTINATION ${VISGRASP_PYTHON_INSTALL_DIR})
install(FILES ${CMAKE_CURRENT_SOURCE_DIR}/visgrasp/__init__.py ${CMAKE_CURRENT_SOURCE_DIR}/visgrasp/batch.py
  DESTINATION ${VISGRASP_PYTHON_INSTALL_DIR})
