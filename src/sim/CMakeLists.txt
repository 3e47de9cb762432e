evmocap_add_stage(sim
  SOURCES
    src/motion.cpp
    src/scenario.cpp
    src/scenario_yaml.cpp
    src/scene.cpp
    src/simulator.cpp
  PUBLIC_DEPS evmocap::core evmocap::io)

if(EVMOCAP_BUILD_TESTS)
  evmocap_add_stage_tests(sim
    SOURCES
      test/test_pixel_model.cpp)
endif()
