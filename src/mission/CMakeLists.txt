# The closed loop of `evmocap fly`: it joins the stages (simulated camera, mocap, planners,
# fleet), so it is a library of its own above them.
evmocap_add_stage(mission
  SOURCES
    src/closed_loop.cpp
    src/mission_yaml.cpp
  PUBLIC_DEPS evmocap::core evmocap::fleet evmocap::plan evmocap::sim evmocap::eval
  PRIVATE_DEPS evmocap::io evmocap::markers evmocap::pose evmocap::detect evmocap::mot)

if(EVMOCAP_BUILD_TESTS)
  evmocap_add_stage_tests(mission
    SOURCES
      test/test_mission_yaml.cpp
      test/test_closed_loop.cpp)
  target_compile_definitions(evmocap_mission_tests PRIVATE
    EVMOCAP_MODEL_DIR="${PROJECT_SOURCE_DIR}/models")
  if(EVMOCAP_WITH_TORCH)
    target_compile_definitions(evmocap_mission_tests PRIVATE EVMOCAP_WITH_TORCH)
    add_dependencies(evmocap_mission_tests evmocap_detect_cnn)
  endif()
endif()
