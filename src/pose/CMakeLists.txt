evmocap_add_stage(pose
  SOURCES
    src/ippe.cpp
    src/pnp.cpp
    src/pose_filter.cpp
    src/body_tracker.cpp
    src/held_observations.cpp
    src/intrinsics.cpp
    src/pose_smoother.cpp
  PUBLIC_DEPS evmocap::core
  PRIVATE_DEPS opencv_core opencv_calib3d Ceres::ceres)
target_include_directories(evmocap_pose SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})

if(EVMOCAP_BUILD_TESTS)
  evmocap_add_stage_tests(pose
    SOURCES
      test/test_ippe.cpp
      test/test_pnp.cpp
      test/test_body_tracker.cpp
      test/test_held_observations.cpp
      test/test_pose_filter.cpp
      test/test_pose_smoother.cpp
      test/test_calibration.cpp
    DEPS opencv_core opencv_calib3d)
  target_include_directories(evmocap_pose_tests SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
endif()
