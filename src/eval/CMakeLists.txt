evmocap_add_stage(eval
  SOURCES
    src/event_image.cpp
    src/trajectory_eval.cpp
    src/plot.cpp
  PUBLIC_DEPS evmocap::core
  PRIVATE_DEPS opencv_core opencv_imgproc opencv_imgcodecs)
target_include_directories(evmocap_eval SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})

if(EVMOCAP_BUILD_TESTS)
  evmocap_add_stage_tests(eval
    SOURCES
      test/test_event_image.cpp
      test/test_trajectory_eval.cpp)
endif()
