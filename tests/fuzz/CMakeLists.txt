# libFuzzer targets of the loaders (M3P_FUZZ=ON, clang; profiles/HARDENING.md says how to run them).
#
# Only the loader sources are compiled with coverage instrumentation (-fsanitize=fuzzer-no-link), into
# m3p_loaders_fuzz, which the targets link before m3p_core: the linker takes these objects from it and
# everything else (FirmRoadmap::Index, the built-in scenarios ...) from m3p_core, so the test suite of the
# same build directory runs without the coverage overhead.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "M3P_FUZZ needs clang (libFuzzer): configure with -DCMAKE_CXX_COMPILER=clang++-14")
endif()

add_compile_definitions(M3P_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
set(M3P_CORE_DIR ${PROJECT_SOURCE_DIR}/core/m3p)
add_library(m3p_loaders_fuzz STATIC
  ${M3P_CORE_DIR}/common/tolerant_xml.cpp
  ${M3P_CORE_DIR}/common/output_file.cpp
  ${M3P_CORE_DIR}/scenario/scenario_yaml.cpp
  ${M3P_CORE_DIR}/scenario/firm_xml.cpp
  ${M3P_CORE_DIR}/scenario/validate.cpp
  ${M3P_CORE_DIR}/scenario/footprint.cpp
  ${M3P_CORE_DIR}/geometry/world.cpp
  ${M3P_CORE_DIR}/geometry/collision_map.cpp
  ${M3P_CORE_DIR}/firm/firm_io.cpp)
target_compile_options(m3p_loaders_fuzz PRIVATE -fsanitize=fuzzer-no-link)
target_link_libraries(m3p_loaders_fuzz PUBLIC m3p_core PRIVATE yaml-cpp nlohmann_json::nlohmann_json)
# The study-profile loader (bench/study), likewise, before m3p_study.
add_library(m3p_study_fuzz STATIC ${PROJECT_SOURCE_DIR}/bench/study/profile.cpp)
target_compile_options(m3p_study_fuzz PRIVATE -fsanitize=fuzzer-no-link)
target_link_libraries(m3p_study_fuzz PUBLIC m3p_study m3p_loaders_fuzz PRIVATE yaml-cpp)

# Seeds of each target, assembled at configure time under <build>/fuzz/seeds/<target>: the shipped files,
# every bad input of the tests (tests/data, tests/fuzz/seeds) and the regressions (tests/fuzz/regressions:
# every crash or hang fuzzing found). The authors' files are used when ../shared/data/firm-ompl exists.
set(M3P_AUTHORS_DIR ${PROJECT_SOURCE_DIR}/../shared/data/firm-ompl)
set(M3P_DATA_DIR ${PROJECT_SOURCE_DIR}/tests/data)
set(seeds_scenario_yaml ${PROJECT_SOURCE_DIR}/profiles/scenarios/*.yaml ${M3P_DATA_DIR}/scenarios/*.yaml)
set(seeds_setup_xml ${M3P_DATA_DIR}/firm/*.xml ${M3P_AUTHORS_DIR}/Setup*.xml)
set(seeds_obj_world ${M3P_DATA_DIR}/firm/Models/*.obj ${M3P_AUTHORS_DIR}/*.obj)
set(seeds_roadmap_json ${M3P_DATA_DIR}/roadmaps/*.json)
set(seeds_roadmap_xml ${M3P_DATA_DIR}/roadmaps/*.xml ${M3P_AUTHORS_DIR}/FIRMRoadMap*.xml)
set(seeds_study_profile ${PROJECT_SOURCE_DIR}/profiles/studies/*.yaml ${M3P_DATA_DIR}/studies/*.yaml)

set(M3P_FUZZ_TARGETS scenario_yaml setup_xml obj_world roadmap_json roadmap_xml study_profile)
set(M3P_FUZZ_TARGET_FILES)
foreach(t ${M3P_FUZZ_TARGETS})
  add_executable(fuzz_${t} fuzz_${t}.cpp)
  target_compile_options(fuzz_${t} PRIVATE -fsanitize=fuzzer)
  target_link_options(fuzz_${t} PRIVATE -fsanitize=fuzzer)
  target_link_libraries(fuzz_${t} PRIVATE m3p_study_fuzz m3p_loaders_fuzz)
  set_target_properties(fuzz_${t} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/fuzz)
  list(APPEND M3P_FUZZ_TARGET_FILES fuzz_${t})

  set(seed_dir ${PROJECT_BINARY_DIR}/fuzz/seeds/${t})
  file(REMOVE_RECURSE ${seed_dir})
  file(GLOB files CONFIGURE_DEPENDS ${seeds_${t}} ${CMAKE_CURRENT_SOURCE_DIR}/seeds/${t}/*
       ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${t}/*)
  foreach(f ${files})
    get_filename_component(parent ${f} DIRECTORY)
    get_filename_component(parent ${parent} NAME)
    get_filename_component(name ${f} NAME)
    configure_file(${f} ${seed_dir}/${parent}_${name} COPYONLY)
  endforeach()

  # The test suite replays every seed and regression once (no fuzzing): a regression stays fixed.
  add_test(NAME fuzz_replay_${t} COMMAND ${CMAKE_COMMAND} -DFUZZER=$<TARGET_FILE:fuzz_${t}> -DDIR=${seed_dir}
                                         -P ${CMAKE_CURRENT_SOURCE_DIR}/replay.cmake)
endforeach()
add_custom_target(m3p_fuzzers DEPENDS ${M3P_FUZZ_TARGET_FILES})
