evmocap_add_stage(plan
  SOURCES
    src/path.cpp
    src/planner.cpp
    src/response_identifier.cpp
    src/state_estimator.cpp
  PUBLIC_DEPS evmocap::core
  PRIVATE_DEPS NLopt::nlopt)
target_include_directories(evmocap_plan SYSTEM PRIVATE ${EVMOCAP_NLOPT_CXX_INCLUDE_DIR})

if(EVMOCAP_BUILD_TESTS)
  evmocap_add_stage_tests(plan
    SOURCES
      test/test_path.cpp
      test/test_planner.cpp
      test/test_response_identifier.cpp
      test/test_state_estimator.cpp
    DEPS evmocap::fleet)
endif()
