add_executable(evmocap
  main.cpp
  command_info.cpp
  command_convert.cpp
  command_simulate.cpp
  command_simulate_tracker.cpp
  command_render.cpp
  command_track.cpp
  command_detect.cpp
  command_mot.cpp
  command_pose.cpp
  command_calibrate.cpp
  command_eval.cpp
  command_eval_detections.cpp
  command_eval_tracks.cpp
  command_train_detector.cpp
  command_fly.cpp
  command_demo.cpp
  demo_markerless.cpp
  detector_run.cpp
  eval_report.cpp
  flight_outputs.cpp
  overlays.cpp
  pose_quality.cpp
  progress.cpp
  reader_options.cpp
  reporting.cpp)
target_link_libraries(evmocap PRIVATE glog::glog evmocap::core evmocap::io evmocap::sim evmocap::markers evmocap::pose evmocap::detect evmocap::mot evmocap::eval evmocap::mission CLI11::CLI11 nlohmann_json::nlohmann_json)
evmocap_target_flags(evmocap)
# CLI11 and nlohmann/json cost about 5 and 3 s to parse in each of the commands' files.
target_precompile_headers(evmocap PRIVATE <CLI/CLI.hpp> <nlohmann/json.hpp>)
if(EVMOCAP_WITH_TORCH)
  add_dependencies(evmocap evmocap_detect_cnn)
  target_compile_definitions(evmocap PRIVATE EVMOCAP_WITH_TORCH)
endif()
install(TARGETS evmocap)

target_compile_definitions(evmocap PRIVATE EVMOCAP_SCENARIO_DIR="${PROJECT_SOURCE_DIR}/scenarios"
  EVMOCAP_MODEL_DIR="${PROJECT_SOURCE_DIR}/models"
  EVMOCAP_MISSION_DIR="${PROJECT_SOURCE_DIR}/missions")
