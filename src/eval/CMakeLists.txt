evmocap_add_stage(eval
  SOURCES
    src/event_image.cpp
    src/trajectory_eval.cpp
    src/detection_eval.cpp
    src/track_eval.cpp
    src/mission_eval.cpp
    src/plot.cpp
    src/video.cpp
  PUBLIC_DEPS evmocap::core evmocap::plan
  PRIVATE_DEPS opencv_core opencv_imgproc PNG::PNG ${CMAKE_DL_LIBS})
target_include_directories(evmocap_eval SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS} ${FFMPEG_INCLUDE_DIRS})

if(EVMOCAP_BUILD_TESTS)
  evmocap_add_stage_tests(eval
    SOURCES
      test/test_event_image.cpp
      test/test_trajectory_eval.cpp
      test/test_detection_eval.cpp
      test/test_track_eval.cpp
      test/test_mission_eval.cpp
      test/test_video.cpp
    DEPS PkgConfig::FFMPEG)
endif()
