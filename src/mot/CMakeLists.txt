evmocap_add_stage(mot
  SOURCES
    src/box_to_world.cpp
    src/idtrack.cpp
    src/kalman_tracker.cpp
  PUBLIC_DEPS evmocap::core)
target_include_directories(evmocap_mot SYSTEM PRIVATE ${EVMOCAP_NANOFLANN_INCLUDE_DIR})

if(EVMOCAP_BUILD_TESTS)
  evmocap_add_stage_tests(mot
    SOURCES
      test/test_box_to_world.cpp
      test/test_idtrack.cpp
      test/test_kalman_tracker.cpp
    DEPS evmocap::eval)
endif()
