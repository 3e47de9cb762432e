evmocap_add_stage(markers
  SOURCES
    src/blink_codes.cpp
    src/frequency_maps.cpp
    src/marker_tracker.cpp
    src/transitions_avx2.cpp
    src/transitions_avx512.cpp
  PUBLIC_DEPS evmocap::core)

if(EVMOCAP_BUILD_TESTS)
  evmocap_add_stage_tests(markers
    SOURCES
      test/test_transitions.cpp
      test/test_frequency_maps.cpp
      test/test_blink_codes.cpp
      test/test_marker_tracker.cpp
      test/test_timestamp_resolution.cpp
    DEPS evmocap::sim)
  target_compile_definitions(evmocap_markers_tests PRIVATE
    EVMOCAP_SCENARIO_DIR="${PROJECT_SOURCE_DIR}/scenarios")
endif()
