# End-to-end tests that run the evmocap binary.
add_executable(evmocap_integration_tests test_cli.cpp)
target_link_libraries(evmocap_integration_tests PRIVATE GTest::gtest GTest::gtest_main nlohmann_json::nlohmann_json)
target_compile_definitions(evmocap_integration_tests PRIVATE
  EVMOCAP_BINARY="$<TARGET_FILE:evmocap>"
  EVMOCAP_REAL_DATA_DIR="${EVMOCAP_REAL_DATA_DIR}"
  EVMOCAP_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  EVMOCAP_SCENARIO_DIR="${PROJECT_SOURCE_DIR}/scenarios")
add_dependencies(evmocap_integration_tests evmocap)
if(EVMOCAP_WITH_TORCH)
  target_compile_definitions(evmocap_integration_tests PRIVATE EVMOCAP_WITH_TORCH)
endif()
evmocap_target_flags(evmocap_integration_tests)
gtest_discover_tests(evmocap_integration_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS integration)

# A 2.1 GB file through `evmocap info`: memory stays constant. Label "large": not run under the
# sanitizers.
add_executable(evmocap_large_file_test test_large_file.cpp)
target_link_libraries(evmocap_large_file_test PRIVATE evmocap::io GTest::gtest GTest::gtest_main nlohmann_json::nlohmann_json)
target_compile_definitions(evmocap_large_file_test PRIVATE EVMOCAP_BINARY="$<TARGET_FILE:evmocap>")
add_dependencies(evmocap_large_file_test evmocap)
evmocap_target_flags(evmocap_large_file_test)
gtest_discover_tests(evmocap_large_file_test DISCOVERY_TIMEOUT 60 PROPERTIES LABELS large TIMEOUT 900)

# The LED pipeline on simulated scenarios, scored against ground truth (libraries, no CLI).
add_executable(evmocap_pipeline_tests test_pipeline.cpp)
target_link_libraries(evmocap_pipeline_tests PRIVATE evmocap::sim evmocap::markers evmocap::pose
  GTest::gtest GTest::gtest_main)
target_compile_definitions(evmocap_pipeline_tests PRIVATE
  EVMOCAP_SCENARIO_DIR="${PROJECT_SOURCE_DIR}/scenarios")
evmocap_target_flags(evmocap_pipeline_tests)
gtest_discover_tests(evmocap_pipeline_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS pipeline)

# The pose stage on a real tracker's kind of observations (generator and faults from sim).
add_executable(evmocap_real_tracker_tests test_real_tracker.cpp)
target_link_libraries(evmocap_real_tracker_tests PRIVATE evmocap::sim evmocap::pose
  GTest::gtest GTest::gtest_main)
target_compile_definitions(evmocap_real_tracker_tests PRIVATE
  EVMOCAP_SCENARIO_DIR="${PROJECT_SOURCE_DIR}/scenarios")
evmocap_target_flags(evmocap_real_tracker_tests)
gtest_discover_tests(evmocap_real_tracker_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS pose_accuracy)
