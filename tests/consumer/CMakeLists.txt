# A user's project: m3p found as an installed CMake package (.ci/install-check builds it against a
# temporary prefix: cmake -S tests/consumer -B B -DCMAKE_PREFIX_PATH=P). Not part of m3p's own build.
cmake_minimum_required(VERSION 3.22)
project(m3p_consumer LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(m3p 0.1 CONFIG REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE m3p::core)
