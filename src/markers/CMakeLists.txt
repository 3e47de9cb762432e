# Header-only so far: the per-event loops are templates inlined into their callers.
add_library(evmocap_markers INTERFACE)
add_library(evmocap::markers ALIAS evmocap_markers)
target_include_directories(evmocap_markers INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(evmocap_markers INTERFACE evmocap::core)
install(TARGETS evmocap_markers EXPORT evmocapTargets)
install(DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})

if(EVMOCAP_BUILD_TESTS)
  evmocap_add_stage_tests(markers
    SOURCES
      test/test_transitions.cpp)
endif()
