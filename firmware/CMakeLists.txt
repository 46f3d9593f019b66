# GoogleTest units and the shared protocol vectors, run by ctest (make -C firmware test).
cmake_minimum_required(VERSION 3.16)
project(venus_firmware_tests CXX)

set(CMAKE_CXX_STANDARD 14)   # gtest 1.12 needs 14; the core itself is C++11 (checked by the AVR build)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
find_package(GTest REQUIRED)
find_package(Python3 REQUIRED COMPONENTS Interpreter)
include(GoogleTest)
enable_testing()

set(ROOT ${CMAKE_CURRENT_SOURCE_DIR}/..)
file(GLOB CORE_SRC ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)

# The shared vectors, turned into a C++ initializer at build time.
set(VEC_INC ${CMAKE_CURRENT_BINARY_DIR}/vectors.inc)
add_custom_command(
  OUTPUT ${VEC_INC}
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/tools/gen_protocol.py vectors ${VEC_INC}
  DEPENDS ${ROOT}/schemas/protocol/vectors.json ${CMAKE_CURRENT_SOURCE_DIR}/tools/gen_protocol.py
  COMMENT "vectors.json -> vectors.inc")

add_library(venus_core STATIC ${CORE_SRC} emu/boards.cpp test/fake_hal.cpp)
target_compile_options(venus_core PRIVATE -Wall -Wextra -Werror -Wpedantic)
target_include_directories(venus_core PUBLIC src)

file(GLOB TEST_SRC ${CMAKE_CURRENT_SOURCE_DIR}/test/test_*.cpp)
add_executable(venus_tests ${TEST_SRC} test/parse_ref.cpp ${VEC_INC})
target_include_directories(venus_tests PRIVATE ${CMAKE_CURRENT_BINARY_DIR} src test)
target_link_libraries(venus_tests venus_core GTest::gtest_main)
target_compile_options(venus_tests PRIVATE -Wall -Wextra)
gtest_discover_tests(venus_tests DISCOVERY_TIMEOUT 30)

# The reply-code header must be what protocol.json gives.
add_test(NAME proto_codes_h_matches_protocol_json
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/tools/gen_protocol.py check
          ${CMAKE_CURRENT_SOURCE_DIR}/src/proto_codes.h)
