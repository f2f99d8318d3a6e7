# bench/: the framework's front end.
#   study/  the study runner (profiles -> trials -> child processes), machine description
#   store/  the results database (SQLite) and its OMPL benchmark-log export
#   cli/    the m3p command (thin commands over the libraries)
#   micro/  the Google Benchmark micro-benchmarks (m3p_bench)


# Built-in study profiles: every profiles/studies/*.yaml, embedded like the built-in scenarios.
file(GLOB M3P_BUILTIN_STUDIES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/profiles/studies/*.yaml)
set(M3P_BUILTIN_STUDIES_CPP ${CMAKE_CURRENT_BINARY_DIR}/generated/builtin_studies.cpp)
string(REPLACE ";" "|" M3P_BUILTIN_STUDIES_ARG "${M3P_BUILTIN_STUDIES}")
add_custom_command(
  OUTPUT ${M3P_BUILTIN_STUDIES_CPP}
  COMMAND ${CMAKE_COMMAND} -DOUT=${M3P_BUILTIN_STUDIES_CPP} "-DINPUTS=${M3P_BUILTIN_STUDIES_ARG}" -DFUNCTION=BuiltinStudyTexts
          -P ${PROJECT_SOURCE_DIR}/core/embed_scenarios.cmake
  DEPENDS ${M3P_BUILTIN_STUDIES} ${PROJECT_SOURCE_DIR}/core/embed_scenarios.cmake
  COMMENT "Embedding built-in study profiles"
  VERBATIM)

# The git commit and dirty flag, refreshed at every build (the file changes only when they do).
set(M3P_GIT_VERSION_CPP ${CMAKE_CURRENT_BINARY_DIR}/generated/git_version.cpp)
add_custom_target(m3p_git_version
  COMMAND ${CMAKE_COMMAND} -DSRC=${PROJECT_SOURCE_DIR} -DOUT=${M3P_GIT_VERSION_CPP}
          -P ${PROJECT_SOURCE_DIR}/cmake/git_version.cmake
  BYPRODUCTS ${M3P_GIT_VERSION_CPP}
  COMMENT "Reading the git commit")

file(GLOB M3P_STUDY_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/study/*.cpp
     ${CMAKE_CURRENT_SOURCE_DIR}/store/*.cpp)
add_library(m3p_study STATIC ${M3P_STUDY_SOURCES} ${M3P_BUILTIN_STUDIES_CPP} ${M3P_GIT_VERSION_CPP})
add_dependencies(m3p_study m3p_git_version)
target_include_directories(m3p_study PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(m3p_study PUBLIC m3p_core m3p_parallel m3p_render SQLite::SQLite3 nlohmann_json::nlohmann_json
                                PRIVATE yaml-cpp ZLIB::ZLIB)
target_compile_definitions(m3p_study PRIVATE M3P_VERSION="${PROJECT_VERSION}" M3P_BUILD_TYPE="${CMAKE_BUILD_TYPE}")

file(GLOB M3P_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/*.cpp)
add_executable(m3p ${M3P_CLI_SOURCES})
target_include_directories(m3p PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(m3p PRIVATE m3p_study m3p_core m3p_parallel m3p_render CLI11::CLI11)
# The report script is found relative to the executable (cli/data_dir.hpp; cmake/install.cmake).
set_source_files_properties(cli/data_dir.cpp PROPERTIES COMPILE_DEFINITIONS M3P_BIN_TO_DATA="${M3P_BIN_TO_DATA}")
set_target_properties(m3p PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})

# The MRPT particle-filter peer (peers/mrpt_mcl.hpp) and the comparison tool on the same episodes.
if(M3P_HAVE_MRPT)
  add_library(m3p_peers STATIC peers/mrpt_mcl.cpp peers/episode_data.cpp)
  target_include_directories(m3p_peers PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/peers)
  target_link_libraries(m3p_peers PUBLIC m3p_core m3p_parallel PRIVATE mrpt::slam)
  target_compile_definitions(m3p_peers PUBLIC M3P_HAVE_MRPT=1)
  add_executable(m3p_pf_peers peers/pf_peers.cpp)
  target_link_libraries(m3p_pf_peers PRIVATE m3p_peers CLI11::CLI11 nlohmann_json::nlohmann_json)
  set_target_properties(m3p_pf_peers PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
endif()

if(M3P_BUILD_BENCHMARKS)
  # The soak benchmark: many recoveries in one process, watching the resident memory (profiles/HARDENING.md).
  add_executable(m3p_soak soak/recovery_soak.cpp)
  target_link_libraries(m3p_soak PRIVATE m3p_core m3p_parallel CLI11::CLI11)
  set_target_properties(m3p_soak PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})

  file(GLOB M3P_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/micro/*.cpp)
  if(M3P_BENCH_SOURCES)
    add_executable(m3p_bench ${M3P_BENCH_SOURCES})
    target_link_libraries(m3p_bench PRIVATE m3p_core m3p_parallel benchmark::benchmark)
    target_include_directories(m3p_bench PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
    target_compile_definitions(m3p_bench PRIVATE M3P_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
    set_target_properties(m3p_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
  endif()
endif()

