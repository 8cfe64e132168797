find_package(benchmark REQUIRED)
add_executable(visgrasp_bench scene_bench.cpp vision_bench.cpp recon_bench.cpp hand_bench.cpp plan_bench.cpp physics_bench.cpp)
target_compile_options(visgrasp_bench PRIVATE -Wall -Wextra -Wpedantic)
# internal/: BM_LoadMesh compares visgrasp's mesh readers with assimp's.
target_include_directories(visgrasp_bench PRIVATE ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(visgrasp_bench PRIVATE visgrasp::visgrasp benchmark::benchmark benchmark::benchmark_main
  opencv::imgcodecs opencv::imgproc opencv::core)
