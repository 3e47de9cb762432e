# FlatBuffers code for the AEDAT 4 tables, generated from our schemas at build time.
set(EVMOCAP_FBS_DIR ${CMAKE_CURRENT_SOURCE_DIR}/schemas)
set(EVMOCAP_FBS_OUT ${CMAKE_CURRENT_BINARY_DIR}/generated)
set(EVMOCAP_FBS_OUT ${EVMOCAP_FBS_OUT} PARENT_SCOPE)
set(EVMOCAP_FBS_SCHEMAS aedat4_ioheader aedat4_events aedat4_triggers aedat4_file_data_table)
set(EVMOCAP_FBS_HEADERS)
foreach(schema ${EVMOCAP_FBS_SCHEMAS})
  set(header ${EVMOCAP_FBS_OUT}/${schema}_generated.h)
  add_custom_command(OUTPUT ${header}
    COMMAND ${EVMOCAP_FLATC} --cpp --scoped-enums -o ${EVMOCAP_FBS_OUT} ${EVMOCAP_FBS_DIR}/${schema}.fbs
    DEPENDS ${EVMOCAP_FBS_DIR}/${schema}.fbs
    COMMENT "flatc ${schema}.fbs")
  list(APPEND EVMOCAP_FBS_HEADERS ${header})
endforeach()
add_custom_target(evmocap_io_flatbuffers DEPENDS ${EVMOCAP_FBS_HEADERS})

evmocap_add_stage(io
  SOURCES
    src/aedat2_reader.cpp
    src/aedat3_reader.cpp
    src/aedat4_reader.cpp
    src/aedat_writers.cpp
    src/byte_writer.cpp
    src/event_writer.cpp
    src/evt3_avx2.cpp
    src/evt3_avx512.cpp
    src/byte_reader.cpp
    src/camera_yaml.cpp
    src/compression.cpp
    src/decompress_ahead.cpp
    src/dat_reader.cpp
    src/event_reader.cpp
    src/file_format.cpp
    src/raw_reader.cpp
    src/reader_base.cpp
    src/reorder_reader.cpp
    src/ros_messages.cpp
    src/ros_reader_base.cpp
    src/rosbag1_reader.cpp
    src/rosbag2_sqlite_reader.cpp
    src/mcap_reader.cpp
    src/text_reader.cpp
    src/text_file.cpp
    src/tum.cpp
    src/marker_yaml.cpp
    src/observations_csv.cpp
    src/boxes_csv.cpp
    src/yaml_fields.cpp
  PUBLIC_DEPS evmocap::core yaml-cpp
  PRIVATE_DEPS flatbuffers::flatbuffers zstd::libzstd_shared PkgConfig::LZ4 SQLite::SQLite3
    BZip2::BZip2 pugixml::pugixml Threads::Threads)
add_dependencies(evmocap_io evmocap_io_flatbuffers)
# Generated code is not ours: include it as a system header so our warnings do not apply.
target_include_directories(evmocap_io SYSTEM PRIVATE ${EVMOCAP_FBS_OUT})
target_include_directories(evmocap_io PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)

if(EVMOCAP_BUILD_TESTS)
  evmocap_add_stage_tests(io
    SOURCES
      test/test_aedat.cpp
      test/test_bad_input.cpp
      test/test_byte_reader.cpp
      test/test_camera_yaml.cpp
      test/test_dat.cpp
      test/test_evt_formats.cpp
      test/test_real_files.cpp
      test/test_ros_containers.cpp
      test/test_round_trip.cpp
      test/test_text_reader.cpp
      test/test_trajectory_markers.cpp
      test/test_observations_csv.cpp
      test/test_boxes_csv.cpp
      test/test_text_file.cpp
    DEPS flatbuffers::flatbuffers zstd::libzstd_shared PkgConfig::LZ4 SQLite::SQLite3 BZip2::BZip2)
  target_include_directories(evmocap_io_tests SYSTEM PRIVATE ${EVMOCAP_FBS_OUT})
  add_dependencies(evmocap_io_tests evmocap_io_flatbuffers)
endif()
