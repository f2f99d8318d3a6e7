cmake_minimum_required(VERSION 3.22)
project(m3p VERSION 0.1.0 LANGUAGES CXX)

# m3p: multi-modal motion planning (NBM3P) for a kidnapped robot.
# Layout: core/ (single-threaded deterministic library), parallel/ (the only TBB user),
# bench/ (the m3p command and the Google Benchmark micro-benchmarks), tests/ (GoogleTest).

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(M3P_BUILD_TESTS "Build the GoogleTest suite" ON)
option(M3P_BUILD_BENCHMARKS "Build the Google Benchmark micro-benchmarks" ON)
option(M3P_NATIVE "Compile with -march=native (not portable; off by default so results are comparable)" OFF)
option(M3P_SANITIZE "AddressSanitizer + UndefinedBehaviorSanitizer, every report fatal (profiles/HARDENING.md)" OFF)
option(M3P_FUZZ "Build the libFuzzer targets of the loaders (clang; implies M3P_SANITIZE)" OFF)

add_compile_options(-Wall -Wextra -Wpedantic)
if(M3P_NATIVE)
  add_compile_options(-march=native)
endif()
if(M3P_FUZZ)
  set(M3P_SANITIZE ON)
endif()
if(M3P_SANITIZE)
  # ThreadSanitizer is not offered: Debian's libtbb is not instrumented, so TSan reports races inside the
  # TBB headers; the serial-versus-parallel identity tests are m3p's race check (profiles/HARDENING.md).
  set(M3P_SANITIZER_FLAGS -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_compile_options(${M3P_SANITIZER_FLAGS})
  add_link_options(${M3P_SANITIZER_FLAGS})
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(TBB REQUIRED)
find_package(ompl REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Ceres REQUIRED)
find_package(Boost REQUIRED)
find_package(SQLite3 REQUIRED)
if(M3P_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
endif()

add_subdirectory(core)
add_subdirectory(parallel)
add_subdirectory(reports)
add_subdirectory(bench)

if(M3P_BUILD_TESTS)
  find_package(GTest REQUIRED)
  enable_testing()
  add_subdirectory(tests)
endif()
if(M3P_FUZZ)
  enable_testing()
  add_subdirectory(tests/fuzz)
endif()
