evmocap_add_stage(core
  SOURCES
    src/assignment.cpp
    src/camera_model.cpp
    src/error.cpp
    src/event_merge.cpp
    src/rigid_transform.cpp
    src/trajectory.cpp
  PUBLIC_DEPS Eigen3::Eigen)
target_include_directories(evmocap_core SYSTEM PRIVATE ${EVMOCAP_DLIB_INCLUDE_DIR})

if(EVMOCAP_BUILD_TESTS)
  evmocap_add_stage_tests(core
    SOURCES
      test/test_assignment.cpp
      test/test_camera_model.cpp
      test/test_error.cpp
      test/test_event.cpp
      test/test_event_merge.cpp
      test/test_event_slicing.cpp
      test/test_event_statistics.cpp
      test/test_rigid_transform.cpp
      test/test_time.cpp)
endif()
