evmocap_add_stage(sim
  SOURCES
    src/motion.cpp
    src/scenario.cpp
    src/scenario_yaml.cpp
    src/scene.cpp
    src/simulator.cpp
    src/tracker_faults.cpp
    src/tracker_flight.cpp
  PUBLIC_DEPS evmocap::core evmocap::io)

if(EVMOCAP_BUILD_TESTS)
  evmocap_add_stage_tests(sim
    SOURCES
      test/test_pixel_model.cpp
      test/test_simulator.cpp
      test/test_motion_scenario.cpp
      test/test_tracker_faults.cpp
    DEPS evmocap::markers)
  target_compile_definitions(evmocap_sim_tests PRIVATE
    EVMOCAP_SCENARIO_DIR="${PROJECT_SOURCE_DIR}/scenarios")
endif()
