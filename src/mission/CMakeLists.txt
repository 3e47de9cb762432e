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
endif()
