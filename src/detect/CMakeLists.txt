evmocap_add_stage(detect
  SOURCES
    src/event_frames.cpp
  PUBLIC_DEPS evmocap::core)

if(EVMOCAP_BUILD_TESTS)
  evmocap_add_stage_tests(detect
    SOURCES
      test/test_event_frames.cpp)
endif()
