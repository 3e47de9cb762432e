# Helpers shared by every evmocap target: one way to declare a stage library,
# its tests, and the warning and sanitizer flags that apply to our code only.

function(evmocap_target_flags target)
  target_compile_options(${target} PRIVATE
    -Wall -Wextra -Wpedantic -Wconversion -Wsign-conversion -Wshadow
    -Wnon-virtual-dtor -Wold-style-cast -Wcast-align -Woverloaded-virtual)
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
    # GCC 12 reports false -Wrestrict overlaps inside std::string concatenation at -O3
    # (GCC bug 105329).
    target_compile_options(${target} PRIVATE -Wno-restrict)
  endif()
  if(EVMOCAP_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
  if(EVMOCAP_SANITIZE)
    target_compile_options(${target} PRIVATE -fsanitize=address,undefined -fno-omit-frame-pointer
      -fno-sanitize-recover=undefined)
    target_link_options(${target} PRIVATE -fsanitize=address,undefined)
  endif()
  if(EVMOCAP_BUILD_FUZZERS)
    # Coverage instrumentation for libFuzzer in every library the fuzz targets link.
    target_compile_options(${target} PRIVATE -fsanitize=fuzzer-no-link)
  endif()
endfunction()

# evmocap_add_stage(<stage> SOURCES ... [PUBLIC_DEPS ...] [PRIVATE_DEPS ...])
# Creates evmocap_<stage> (alias evmocap::<stage>) with headers in
# src/<stage>/include/evmocap/<stage>/.
function(evmocap_add_stage stage)
  cmake_parse_arguments(ARG "" "" "SOURCES;PUBLIC_DEPS;PRIVATE_DEPS" ${ARGN})
  set(target evmocap_${stage})
  add_library(${target} STATIC ${ARG_SOURCES})
  add_library(evmocap::${stage} ALIAS ${target})
  target_include_directories(${target} PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_link_libraries(${target} PUBLIC ${ARG_PUBLIC_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
  target_compile_features(${target} PUBLIC cxx_std_20)
  set_target_properties(${target} PROPERTIES POSITION_INDEPENDENT_CODE ON)
  evmocap_target_flags(${target})
  install(TARGETS ${target} EXPORT evmocapTargets)
  install(DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
endfunction()

# evmocap_add_stage_tests(<stage> SOURCES ... [DEPS ...])
# One GoogleTest executable per stage, evmocap_<stage>_tests, registered with ctest.
function(evmocap_add_stage_tests stage)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  set(target evmocap_${stage}_tests)
  add_executable(${target} ${ARG_SOURCES})
  target_link_libraries(${target} PRIVATE evmocap::${stage} ${ARG_DEPS} GTest::gtest GTest::gmock GTest::gtest_main)
  target_compile_definitions(${target} PRIVATE
    EVMOCAP_REAL_DATA_DIR="${EVMOCAP_REAL_DATA_DIR}"
    EVMOCAP_TEST_DATA_DIR="${PROJECT_SOURCE_DIR}/tests/data")
  evmocap_target_flags(${target})
  gtest_discover_tests(${target} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS ${stage})
endfunction()
