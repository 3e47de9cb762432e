evmocap_add_stage(detect
  SOURCES
    src/event_frames.cpp
    src/rotor_detector.cpp
    src/cnn_input.cpp
    src/cnn_model_file.cpp
    src/cnn_dataset.cpp
  PUBLIC_DEPS evmocap::core
  PRIVATE_DEPS nlohmann_json::nlohmann_json)

# The CNN detector and its training: the only code that includes libtorch, kept in a library of
# its own so that the rest of the stage (and everything that links it) builds without it.
if(EVMOCAP_WITH_TORCH)
  add_library(evmocap_detect_cnn STATIC
    cnn/network.cpp
    cnn/cnn_detector.cpp
    cnn/cnn_training.cpp)
  add_library(evmocap::detect_cnn ALIAS evmocap_detect_cnn)
  target_link_libraries(evmocap_detect_cnn PUBLIC evmocap::detect
    PRIVATE ${TORCH_LIBRARIES} nlohmann_json::nlohmann_json)
  set_target_properties(evmocap_detect_cnn PROPERTIES POSITION_INDEPENDENT_CODE ON)
  evmocap_target_flags(evmocap_detect_cnn)
  install(TARGETS evmocap_detect_cnn EXPORT evmocapTargets)
endif()

if(EVMOCAP_BUILD_TESTS)
  set(cnn_tests)
  if(EVMOCAP_WITH_TORCH)
    set(cnn_tests test/test_cnn_detector.cpp)
  endif()
  evmocap_add_stage_tests(detect
    SOURCES
      test/test_event_frames.cpp
      test/test_rotor_detector.cpp
      test/test_cnn_input.cpp
      ${cnn_tests}
    DEPS evmocap::sim $<$<BOOL:${EVMOCAP_WITH_TORCH}>:evmocap::detect_cnn>)
  target_compile_definitions(evmocap_detect_tests PRIVATE
    EVMOCAP_SCENARIO_DIR="${PROJECT_SOURCE_DIR}/scenarios"
    EVMOCAP_MODEL_DIR="${PROJECT_SOURCE_DIR}/models")
endif()
