evmocap_add_stage(detect
  SOURCES
    src/event_frames.cpp
    src/rotor_detector.cpp
    src/hidden_drones.cpp
    src/blade_pass.cpp
    src/cnn_input.cpp
    src/cnn_model_file.cpp
    src/cnn_dataset.cpp
    src/cnn_plugin.cpp
  PUBLIC_DEPS evmocap::core
  PRIVATE_DEPS nlohmann_json::nlohmann_json ${CMAKE_DL_LIBS})

# The CNN detector's network and its training: the only code that includes libtorch, a module
# that detect loads with dlopen when a model is first loaded (src/cnn_plugin.hpp says why).
if(EVMOCAP_WITH_TORCH)
  add_library(evmocap_detect_cnn MODULE
    cnn/network.cpp
    cnn/plugin.cpp
    cnn/cnn_training.cpp)
  target_link_libraries(evmocap_detect_cnn PRIVATE evmocap::detect ${TORCH_LIBRARIES}
    nlohmann_json::nlohmann_json)
  evmocap_target_flags(evmocap_detect_cnn)
  install(TARGETS evmocap_detect_cnn LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
  target_compile_definitions(evmocap_detect PRIVATE
    EVMOCAP_CNN_PLUGIN_PATH="$<TARGET_FILE:evmocap_detect_cnn>")
else()
  target_compile_definitions(evmocap_detect PRIVATE EVMOCAP_CNN_PLUGIN_PATH="")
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
      test/test_hidden_drones.cpp
      test/test_cnn_input.cpp
      ${cnn_tests}
    DEPS evmocap::sim evmocap::eval)
  if(EVMOCAP_WITH_TORCH)
    add_dependencies(evmocap_detect_tests evmocap_detect_cnn)
  endif()
  target_compile_definitions(evmocap_detect_tests PRIVATE
    EVMOCAP_SCENARIO_DIR="${PROJECT_SOURCE_DIR}/scenarios"
    EVMOCAP_MODEL_DIR="${PROJECT_SOURCE_DIR}/models")
endif()
