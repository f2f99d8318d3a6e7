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
option(M3P_BUILD_PYTHON "Build the Python module m3p (pybind11; profiles/PYTHON.md)" ON)
option(M3P_SHARED "Build m3p_core and m3p_parallel as shared libraries (installed as m3p::core, m3p::parallel)" ON)

# Install layout (cmake/install.cmake): P/bin, P/lib, P/include, P/share/m3p. The programs find their data
# (the report scripts) relative to their own location: M3P_BIN_TO_DATA from the installed bin/ to share/m3p,
# and the build tree mirrors share/m3p in ${PROJECT_BINARY_DIR}/share/m3p beside the m3p binary.
include(GNUInstallDirs)
set(M3P_INSTALL_DATADIR ${CMAKE_INSTALL_DATADIR}/m3p)
set(M3P_INSTALL_CMAKEDIR ${CMAKE_INSTALL_LIBDIR}/cmake/m3p)
file(RELATIVE_PATH M3P_BIN_TO_DATA /${CMAKE_INSTALL_BINDIR} /${M3P_INSTALL_DATADIR})
file(RELATIVE_PATH M3P_BIN_TO_LIB /${CMAKE_INSTALL_BINDIR} /${CMAKE_INSTALL_LIBDIR})
set(M3P_BUILD_DATADIR ${PROJECT_BINARY_DIR}/share/m3p)

add_compile_options(-Wall -Wextra -Wpedantic)
if(M3P_NATIVE)
  add_compile_options(-march=native)
endif()
if(M3P_FUZZ)
  set(M3P_SANITIZE ON)
endif()
if(M3P_FUZZ AND M3P_SHARED)
  # The fuzz targets replace the loaders' objects of a static m3p_core with instrumented ones
  # (tests/fuzz/CMakeLists.txt); a shared m3p_core would keep its own copies (and ASan's ODR check fails).
  message(STATUS "m3p: M3P_FUZZ: m3p_core and m3p_parallel are static libraries")
  set(M3P_SHARED OFF)
endif()
if(M3P_SHARED)
  set(M3P_LIBRARY_TYPE SHARED)
else()
  set(M3P_LIBRARY_TYPE STATIC)
endif()
if(NOT M3P_SHARED AND M3P_BUILD_PYTHON)
  message(STATUS "m3p: M3P_SHARED is off: the Python module is not built")
  set(M3P_BUILD_PYTHON OFF)
endif()
if(M3P_SANITIZE AND M3P_BUILD_PYTHON)
  # A Python interpreter cannot load an ASan-instrumented module (the runtime must come first).
  message(STATUS "m3p: M3P_SANITIZE: the Python module is not built")
  set(M3P_BUILD_PYTHON OFF)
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
find_package(ZLIB REQUIRED)  # the study database's stored task traces
# MRPT's Monte Carlo localization: the independent particle-filter peer (bench/peers, issue 20).
# Optional: without it the peer, its benchmark and its test are not built (CI installs it and, with
# CI=true, the build fails without it).
option(M3P_WITH_MRPT "Build the MRPT particle-filter peer when mrpt-slam is found" ON)
if(M3P_WITH_MRPT AND NOT M3P_SANITIZE AND NOT M3P_FUZZ)  # MRPT's libraries are not instrumented
  find_package(mrpt-slam QUIET)
endif()
if(TARGET mrpt::slam)
  set(M3P_HAVE_MRPT ON)
  message(STATUS "m3p: MRPT ${mrpt-slam_VERSION} found: building the particle-filter peer (bench/peers)")
elseif(M3P_SANITIZE OR M3P_FUZZ)
  set(M3P_HAVE_MRPT OFF)
  message(STATUS "m3p: sanitizer or fuzz build: the MRPT particle-filter peer is not built (MRPT is not instrumented)")
else()
  set(M3P_HAVE_MRPT OFF)
  message(STATUS "m3p: MRPT (mrpt-slam) not found: the particle-filter peer is not built")
  if(DEFINED ENV{CI} AND "$ENV{CI}" STREQUAL "true" AND M3P_WITH_MRPT AND NOT M3P_FUZZ AND NOT M3P_SANITIZE)
    message(FATAL_ERROR "m3p: CI=true and mrpt-slam is not found: .ci/setup-debian.sh installs libmrpt-slam-dev")
  endif()
endif()
if(M3P_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
endif()

add_subdirectory(core)
add_subdirectory(parallel)
add_subdirectory(reports)
add_subdirectory(bench)
if(M3P_BUILD_PYTHON)
  add_subdirectory(python)
endif()

if(M3P_BUILD_TESTS)
  find_package(GTest REQUIRED)
  enable_testing()
  add_subdirectory(tests)
endif()
if(M3P_FUZZ)
  enable_testing()
  add_subdirectory(tests/fuzz)
endif()
if(M3P_BUILD_PYTHON AND M3P_BUILD_TESTS)
  add_subdirectory(tests/python)
endif()

include(cmake/install.cmake)
