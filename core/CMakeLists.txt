# m3p_core: the single-threaded, deterministic library. No TBB here (see parallel/).

file(GLOB_RECURSE M3P_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/m3p/*.cpp)

# Built-in scenarios: every profiles/scenarios/*.yaml is embedded into the library, so that
# `m3p run --scenario six_corridor` works from any directory.
file(GLOB M3P_BUILTIN_SCENARIOS CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/profiles/scenarios/*.yaml)
set(M3P_BUILTIN_CPP ${CMAKE_CURRENT_BINARY_DIR}/generated/builtin_scenarios.cpp)
string(REPLACE ";" "|" M3P_BUILTIN_SCENARIOS_ARG "${M3P_BUILTIN_SCENARIOS}")
add_custom_command(
  OUTPUT ${M3P_BUILTIN_CPP}
  COMMAND ${CMAKE_COMMAND} -DOUT=${M3P_BUILTIN_CPP} "-DINPUTS=${M3P_BUILTIN_SCENARIOS_ARG}"
          -P ${CMAKE_CURRENT_SOURCE_DIR}/embed_scenarios.cmake
  DEPENDS ${M3P_BUILTIN_SCENARIOS} ${CMAKE_CURRENT_SOURCE_DIR}/embed_scenarios.cmake
  COMMENT "Embedding built-in scenarios"
  VERBATIM)

# A shared library (M3P_SHARED; static in fuzz builds), installed and exported as m3p::core (cmake/install.cmake);
# the Python module links it.
# Its public headers need Eigen and Boost's headers only: OMPL, Ceres, yaml-cpp and nlohmann_json stay
# private (no public header includes them; common/yaml_paths.hpp is internal and not installed).
add_library(m3p_core ${M3P_LIBRARY_TYPE} ${M3P_CORE_SOURCES} ${M3P_BUILTIN_CPP})
add_library(m3p::core ALIAS m3p_core)
target_include_directories(m3p_core PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}>
                                           $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_include_directories(m3p_core SYSTEM PRIVATE ${OMPL_INCLUDE_DIRS})
target_link_libraries(m3p_core PUBLIC Eigen3::Eigen Boost::headers
                               PRIVATE ${OMPL_LIBRARIES} yaml-cpp nlohmann_json::nlohmann_json Ceres::ceres)
set_target_properties(m3p_core PROPERTIES EXPORT_NAME core VERSION ${PROJECT_VERSION}
                                          SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR})
