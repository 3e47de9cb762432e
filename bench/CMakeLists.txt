# Google Benchmark suites: bench_<stage>, BM_<Unit>_<Case>. Not part of ctest; see docs/performance.md.
add_executable(bench_io bench_io.cpp)
target_link_libraries(bench_io PRIVATE evmocap::io benchmark::benchmark PkgConfig::LZ4)
target_compile_definitions(bench_io PRIVATE EVMOCAP_REAL_DATA_DIR="${EVMOCAP_REAL_DATA_DIR}")
evmocap_target_flags(bench_io)

add_executable(bench_sim bench_sim.cpp)
target_link_libraries(bench_sim PRIVATE evmocap::sim benchmark::benchmark)
target_compile_definitions(bench_sim PRIVATE EVMOCAP_SCENARIO_DIR="${PROJECT_SOURCE_DIR}/scenarios")
evmocap_target_flags(bench_sim)

add_executable(bench_markers bench_markers.cpp)
target_link_libraries(bench_markers PRIVATE evmocap::sim evmocap::markers evmocap::pose benchmark::benchmark)
target_compile_definitions(bench_markers PRIVATE EVMOCAP_SCENARIO_DIR="${PROJECT_SOURCE_DIR}/scenarios")
evmocap_target_flags(bench_markers)

add_executable(bench_eval bench_eval.cpp)
target_link_libraries(bench_eval PRIVATE evmocap::eval benchmark::benchmark)
evmocap_target_flags(bench_eval)

add_executable(bench_detect bench_detect.cpp)
target_link_libraries(bench_detect PRIVATE evmocap::sim evmocap::detect benchmark::benchmark)
target_compile_definitions(bench_detect PRIVATE EVMOCAP_SCENARIO_DIR="${PROJECT_SOURCE_DIR}/scenarios"
  EVMOCAP_MODEL_DIR="${PROJECT_SOURCE_DIR}/models")
if(EVMOCAP_WITH_TORCH)
  add_dependencies(bench_detect evmocap_detect_cnn)
  target_compile_definitions(bench_detect PRIVATE EVMOCAP_WITH_TORCH)
endif()
evmocap_target_flags(bench_detect)

add_executable(bench_mot bench_mot.cpp)
target_link_libraries(bench_mot PRIVATE evmocap::mot benchmark::benchmark)
target_include_directories(bench_mot PRIVATE ${PROJECT_SOURCE_DIR}/src/mot/test)
evmocap_target_flags(bench_mot)

add_executable(bench_plan bench_plan.cpp)
target_link_libraries(bench_plan PRIVATE evmocap::plan evmocap::fleet benchmark::benchmark)
evmocap_target_flags(bench_plan)
