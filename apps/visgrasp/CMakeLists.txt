add_executable(visgrasp_cli
  main.cpp
  options.cpp
  report.cpp
  yaml_config.cpp
  scene_commands.cpp
  stage_commands.cpp
  hand_command.cpp
  eval_command.cpp
  simulate_command.cpp)
set_target_properties(visgrasp_cli PROPERTIES OUTPUT_NAME visgrasp)
target_compile_options(visgrasp_cli PRIVATE -Wall -Wextra -Wpedantic)
target_link_libraries(visgrasp_cli PRIVATE visgrasp::visgrasp CLI11::CLI11 nlohmann_json::nlohmann_json)
install(TARGETS visgrasp_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
