evmocap_add_stage(detect
  SOURCES
    src/event_frames.cpp
    src/rotor_detector.cpp
  PUBLIC_DEPS evmocap::core)

if(EVMOCAP_BUILD_TESTS)
  evmocap_add_stage_tests(detect
    SOURCES
      test/test_event_frames.cpp
      test/test_rotor_detector.cpp
    DEPS evmocap::sim)
  target_compile_definitions(evmocap_detect_tests PRIVATE
    EVMOCAP_SCENARIO_DIR="${PROJECT_SOURCE_DIR}/scenarios")
endif()
