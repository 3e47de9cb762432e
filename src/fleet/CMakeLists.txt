evmocap_add_stage(fleet
  SOURCES
    src/quadrotor.cpp
    src/tello_client.cpp
    src/tello_emulator.cpp
    src/tello_protocol.cpp
    src/udp_socket.cpp
  PUBLIC_DEPS evmocap::core Threads::Threads)

if(EVMOCAP_BUILD_TESTS)
  evmocap_add_stage_tests(fleet
    SOURCES
      test/test_quadrotor.cpp
      test/test_tello_link.cpp
      test/test_tello_protocol.cpp)
endif()
