find_package(benchmark REQUIRED)
add_executable(visgrasp_bench scene_bench.cpp vision_bench.cpp recon_bench.cpp hand_bench.cpp plan_bench.cpp physics_bench.cpp)
target_compile_options(visgrasp_bench PRIVATE -Wall -Wextra -Wpedantic)
target_link_libraries(visgrasp_bench PRIVATE visgrasp::visgrasp benchmark::benchmark benchmark::benchmark_main
  opencv::imgcodecs opencv::imgproc opencv::core)
