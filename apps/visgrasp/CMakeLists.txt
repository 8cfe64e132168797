# The command line's option sets (CLI11), shared with the Python module (python/), which takes
# the same option names as keywords.
add_library(visgrasp_cli_options STATIC options.cpp)
set_target_properties(visgrasp_cli_options PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_include_directories(visgrasp_cli_options PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_options(visgrasp_cli_options PRIVATE -Wall -Wextra -Wpedantic)
target_link_libraries(visgrasp_cli_options PUBLIC visgrasp::visgrasp CLI11::CLI11)

add_executable(visgrasp_cli
  main.cpp
  report.cpp
  yaml_config.cpp
  scene_commands.cpp
  stage_commands.cpp
  hand_command.cpp
  eval_command.cpp
  simulate_command.cpp
  view_command.cpp)
set_target_properties(visgrasp_cli PROPERTIES OUTPUT_NAME visgrasp)
target_compile_options(visgrasp_cli PRIVATE -Wall -Wextra -Wpedantic)
target_link_libraries(visgrasp_cli PRIVATE visgrasp_cli_options visgrasp::visgrasp CLI11::CLI11
  nlohmann_json::nlohmann_json)
install(TARGETS visgrasp_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
