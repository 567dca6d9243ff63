cmake_minimum_required(VERSION 3.25)
project(triax VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(TRIAX_BUILD_TESTS "Build the GoogleTest suite" ON)
option(TRIAX_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(TRIAX_WERROR "Treat warnings as errors" ON)
option(TRIAX_NATIVE "Tune for the build machine (-march=native)" OFF)
option(TRIAX_FUZZ "Build the libFuzzer target spec_campaign_fuzz (clang; deploy/fuzz.sh)" OFF)

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
endif()

add_compile_options(-Wall -Wextra)
if(TRIAX_WERROR)
  add_compile_options(-Werror)
endif()
if(CMAKE_BUILD_TYPE STREQUAL "Release")
  # -O3 for the hot loops; no -ffast-math: results must be bit-reproducible and NaN checks must work.
  add_compile_options(-O3)
endif()
if(TRIAX_NATIVE)
  add_compile_options(-march=native)
endif()
if(TRIAX_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
  # GCC 12's flow analysis under the sanitizers flags std::regex's own std::function moves
  # (libstdc++ regex_automaton.h) as maybe-uninitialized: a known false positive, an error
  # with -Werror; the sanitizers check the real thing at run time.
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    add_compile_options(-Wno-maybe-uninitialized)
  endif()
endif()

if(TRIAX_FUZZ)
  # Coverage for libFuzzer in everything the target links, plus ASan and UBSan.
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer
                      -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Threads REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(spdlog CONFIG REQUIRED)
find_package(CLI11 CONFIG REQUIRED)
find_package(Protobuf REQUIRED)   # module mode: Debian ships no protobuf-config.cmake
find_package(gRPC CONFIG REQUIRED)
find_package(SQLite3 REQUIRED)

add_subdirectory(proto)
add_subdirectory(src)
add_subdirectory(server)
add_subdirectory(client)
add_subdirectory(worker)

if(TRIAX_BUILD_TESTS)
  find_package(GTest CONFIG REQUIRED)
  enable_testing()
  include(GoogleTest)
  add_subdirectory(tests)
endif()
