# libFuzzer targets (clang only): one per reader, differential ones for the vectorised paths and
# the LED pipeline's batching, the ROS message layer, calibration files, the pose stage, the Tello protocol and
# mission files.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "EVMOCAP_BUILD_FUZZERS needs clang (libFuzzer); use the 'asan' preset")
endif()

set(EVMOCAP_FUZZ_READERS
  text:kText aedat2:kAedat2 aedat3:kAedat3 aedat4:kAedat4 evt2:kEvt2 evt21:kEvt21 evt3:kEvt3
  dat:kDat rosbag1:kRosbag1 rosbag2:kRosbag2Sqlite mcap:kRosbag2Mcap)
set(EVMOCAP_FUZZ_TARGETS)
foreach(entry ${EVMOCAP_FUZZ_READERS})
  string(REPLACE ":" ";" parts ${entry})
  list(GET parts 0 name)
  list(GET parts 1 format)
  add_executable(fuzz_${name} fuzz_reader.cpp)
  target_compile_definitions(fuzz_${name} PRIVATE EVMOCAP_FUZZ_FORMAT=${format})
  target_link_libraries(fuzz_${name} PRIVATE evmocap::io)
  list(APPEND EVMOCAP_FUZZ_TARGETS fuzz_${name})
endforeach()

add_executable(fuzz_ros_messages fuzz_ros_messages.cpp)
target_link_libraries(fuzz_ros_messages PRIVATE evmocap::io)
target_include_directories(fuzz_ros_messages PRIVATE ${PROJECT_SOURCE_DIR}/src/io/src)
foreach(entry evt3:kEvt3 text:kText)
  string(REPLACE ":" ";" parts ${entry})
  list(GET parts 0 name)
  list(GET parts 1 format)
  add_executable(fuzz_${name}_simd fuzz_simd.cpp)
  target_compile_definitions(fuzz_${name}_simd PRIVATE EVMOCAP_FUZZ_FORMAT=${format})
  target_link_libraries(fuzz_${name}_simd PRIVATE evmocap::io)
endforeach()
add_executable(fuzz_camera_yaml fuzz_camera_yaml.cpp)
target_link_libraries(fuzz_camera_yaml PRIVATE evmocap::io)
add_executable(fuzz_scenario fuzz_scenario.cpp)
target_link_libraries(fuzz_scenario PRIVATE evmocap::sim)
add_executable(fuzz_tracker fuzz_tracker.cpp)
target_link_libraries(fuzz_tracker PRIVATE evmocap::markers)
add_executable(fuzz_pose fuzz_pose.cpp)
target_link_libraries(fuzz_pose PRIVATE evmocap::io evmocap::pose)
add_executable(fuzz_detect fuzz_detect.cpp)
target_link_libraries(fuzz_detect PRIVATE evmocap::io evmocap::detect evmocap::mot evmocap::eval)
add_executable(fuzz_tello fuzz_tello.cpp)
target_link_libraries(fuzz_tello PRIVATE evmocap::fleet)
add_executable(fuzz_mission fuzz_mission.cpp)
target_link_libraries(fuzz_mission PRIVATE evmocap::mission evmocap::plan)
list(APPEND EVMOCAP_FUZZ_TARGETS fuzz_ros_messages fuzz_camera_yaml fuzz_evt3_simd
  fuzz_text_simd fuzz_scenario fuzz_tracker fuzz_pose fuzz_detect fuzz_tello fuzz_mission)

foreach(target ${EVMOCAP_FUZZ_TARGETS})
  evmocap_target_flags(${target})
  target_compile_options(${target} PRIVATE -fsanitize=fuzzer)
  target_link_options(${target} PRIVATE -fsanitize=fuzzer)
endforeach()

# Seed inputs, written by evmocap's own writers and the test builders.
add_executable(evmocap_fuzz_seeds make_seeds.cpp)
target_link_libraries(evmocap_fuzz_seeds PRIVATE evmocap::io flatbuffers::flatbuffers zstd::libzstd_shared SQLite::SQLite3)
target_include_directories(evmocap_fuzz_seeds PRIVATE ${PROJECT_SOURCE_DIR}/src/io/test)
target_include_directories(evmocap_fuzz_seeds SYSTEM PRIVATE ${EVMOCAP_FBS_OUT})
add_dependencies(evmocap_fuzz_seeds evmocap_io_flatbuffers)
target_compile_definitions(evmocap_fuzz_seeds PRIVATE
  EVMOCAP_SCENARIO_DIR="${PROJECT_SOURCE_DIR}/scenarios"
  EVMOCAP_MISSION_DIR="${PROJECT_SOURCE_DIR}/missions")
evmocap_target_flags(evmocap_fuzz_seeds)
target_compile_definitions(evmocap_fuzz_seeds PRIVATE EVMOCAP_REAL_DATA_DIR="${EVMOCAP_REAL_DATA_DIR}")
