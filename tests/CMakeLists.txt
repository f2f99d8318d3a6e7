# GoogleTest suite: one executable per test source, each test registered with CTest. The tests read their
# fixtures from the source tree (M3P_SOURCE_DIR); the library and the programs do not know it.
add_compile_definitions(M3P_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
include(GoogleTest)

# m3p_add_test(name source...): builds `name` from the sources, linked to m3p_core, m3p_parallel and gtest_main.
# Under the sanitizers, LeakSanitizer reads the suppressions of the one known leak outside m3p (fontconfig's,
# under --render; .ci/lsan-suppressions.txt) and UBSan prints stacks.
set(M3P_TEST_ENVIRONMENT)
if(M3P_SANITIZE)
  set(M3P_LSAN_OPTIONS "LSAN_OPTIONS=suppressions=${PROJECT_SOURCE_DIR}/.ci/lsan-suppressions.txt:print_suppressions=0")
  set(M3P_TEST_ENVIRONMENT
      "${M3P_LSAN_OPTIONS}"
      "UBSAN_OPTIONS=print_stacktrace=1"
      # the long end-to-end loops run on a few seeds (robust_recovery_test: Seeds)
      "M3P_SANITIZED=1")
endif()

# gtest_discover_tests passes PROPERTIES on as one flat list, so an ENVIRONMENT of several variables
# would give the tests only the first (the others are read as property names: CMake issues 17812 and
# 23120). Its tests get one variable, LeakSanitizer's suppressions; M3P_SANITIZED and UBSan's options are
# compiled into every test instead (the definition below, tests/sanitizer_options.cpp).
set(M3P_DISCOVERED_TEST_ENVIRONMENT)
set(M3P_SANITIZER_OPTIONS_SOURCE)
if(M3P_SANITIZE)
  set(M3P_DISCOVERED_TEST_ENVIRONMENT "${M3P_LSAN_OPTIONS}")
  add_compile_definitions(M3P_SANITIZED=1)
  set(M3P_SANITIZER_OPTIONS_SOURCE ${CMAKE_CURRENT_SOURCE_DIR}/sanitizer_options.cpp)
endif()

function(m3p_add_test name)
  add_executable(${name} ${ARGN} ${M3P_SANITIZER_OPTIONS_SOURCE})
  target_link_libraries(${name} PRIVATE m3p_core m3p_parallel GTest::gtest_main)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES ENVIRONMENT "${M3P_DISCOVERED_TEST_ENVIRONMENT}")
endfunction()

m3p_add_test(scenario_test scenario_test.cpp)
m3p_add_test(recovery_test recovery_test.cpp)
m3p_add_test(geometry_test geometry_test.cpp)
m3p_add_test(models_test models_test.cpp)
m3p_add_test(ekf_test ekf_test.cpp)
m3p_add_test(gmm_test gmm_test.cpp)
m3p_add_test(planning_test planning_test.cpp)
m3p_add_test(lost_detector_test lost_detector_test.cpp)
m3p_add_test(rooms_test rooms_test.cpp)
m3p_add_test(office_test office_test.cpp)
m3p_add_test(scaling_test scaling_test.cpp)
m3p_add_test(particle_filter_test particle_filter_test.cpp)
m3p_add_test(visibility_grid_test visibility_grid_test.cpp)
m3p_add_test(fast_likelihood_test fast_likelihood_test.cpp)
if(M3P_HAVE_MRPT)
  m3p_add_test(mrpt_peer_test mrpt_peer_test.cpp)
  target_link_libraries(mrpt_peer_test PRIVATE m3p_peers)
endif()
m3p_add_test(particle_recovery_test particle_recovery_test.cpp)

# The command-line tests run the real m3p binary.
m3p_add_test(cli_test cli_test.cpp)
target_link_libraries(cli_test PRIVATE nlohmann_json::nlohmann_json)
target_compile_definitions(cli_test PRIVATE M3P_CLI="$<TARGET_FILE:m3p>")
add_dependencies(cli_test m3p)
m3p_add_test(firm_test firm_test.cpp)
m3p_add_test(mission_test mission_test.cpp)

# Studies end to end with the real binary. One CTest test for the whole executable: its tests share
# one study run straight through (a static fixture) that the others compare against.
add_executable(study_test study_test.cpp)
target_link_libraries(study_test PRIVATE m3p_study m3p_core m3p_parallel GTest::gtest_main SQLite::SQLite3)
target_compile_definitions(study_test PRIVATE M3P_CLI="$<TARGET_FILE:m3p>")
add_dependencies(study_test m3p)
add_test(NAME study_test COMMAND study_test)
set_tests_properties(study_test PROPERTIES TIMEOUT 900 ENVIRONMENT "${M3P_TEST_ENVIRONMENT}")
m3p_add_test(smoothing_test smoothing_test.cpp)
target_link_libraries(smoothing_test PRIVATE nlohmann_json::nlohmann_json)
m3p_add_test(hardening_test hardening_test.cpp)
target_link_libraries(hardening_test PRIVATE nlohmann_json::nlohmann_json)
target_include_directories(hardening_test PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/fuzz)
target_link_libraries(hardening_test PRIVATE m3p_study)

# Studies on Slurm: the scripts `m3p study --slurm` writes and its checks (always run), and a real
# one-node Slurm cluster started by the test (skipped, saying why, only where its daemons cannot
# start, and failed instead in CI: CI=true, tests/ci_support.hpp). Two CTest tests of one executable; the cluster's tests share one cluster and one study.
add_executable(slurm_test slurm_test.cpp)
target_link_libraries(slurm_test PRIVATE m3p_study GTest::gtest_main SQLite::SQLite3)
target_compile_definitions(slurm_test PRIVATE M3P_CLI="$<TARGET_FILE:m3p>")
add_dependencies(slurm_test m3p)
add_test(NAME slurm_scripts_test COMMAND slurm_test --gtest_filter=SlurmScripts.*)
add_test(NAME slurm_cluster_test COMMAND slurm_test --gtest_filter=SlurmCluster.*)
set_tests_properties(slurm_scripts_test PROPERTIES TIMEOUT 300 ENVIRONMENT "${M3P_TEST_ENVIRONMENT}")
set_tests_properties(slurm_cluster_test PROPERTIES TIMEOUT 900 SKIP_REGULAR_EXPRESSION "\\[  SKIPPED \\]"
                                                   ENVIRONMENT "${M3P_TEST_ENVIRONMENT}")
m3p_add_test(robust_recovery_test robust_recovery_test.cpp)
# The layers of the source tree (allowed include edges between core/m3p folders, no cycles).
m3p_add_test(layers_test layers_test.cpp)
# Every registered belief through the same properties (belief/belief.hpp).
m3p_add_test(belief_test belief_test.cpp)
# Every parameter against the parts that read it: refused where nothing reads it, changing a record of
# the probe corpus where something does (one CTest test per part combination, each a few minutes).
add_executable(param_registry_test param_registry_test.cpp ${M3P_SANITIZER_OPTIONS_SOURCE})
target_link_libraries(param_registry_test PRIVATE m3p_core m3p_parallel GTest::gtest_main nlohmann_json::nlohmann_json)
gtest_discover_tests(param_registry_test DISCOVERY_TIMEOUT 60
                     PROPERTIES TIMEOUT 1800 ENVIRONMENT "${M3P_DISCOVERED_TEST_ENVIRONMENT}")
# Algorithm 3's replan trigger, rule by rule.
m3p_add_test(recovery_loop_test recovery_loop_test.cpp)

# The study report's statistics against known answers, and the report of a results database of known
# contents (damaged copies included): pytest under the interpreter `m3p report` uses (M3P_PYTHON, else
# Debian's /usr/bin/python3: bench/cli/db_commands.cpp), which has python3-pytest (.ci/setup-debian.sh).
if(DEFINED ENV{M3P_PYTHON})
  set(M3P_REPORT_PYTHON "$ENV{M3P_PYTHON}")
elseif(EXISTS /usr/bin/python3)
  set(M3P_REPORT_PYTHON /usr/bin/python3)
else()
  find_program(M3P_REPORT_PYTHON python3 REQUIRED)
endif()
set(M3P_PY_TEST_ENVIRONMENT ${M3P_TEST_ENVIRONMENT} "M3P_CLI=$<TARGET_FILE:m3p>")
foreach(name study_stats_test study_report_test readme_example_test)
  add_test(NAME ${name} COMMAND ${M3P_REPORT_PYTHON} -B -m pytest -q -p no:cacheprovider
                                ${CMAKE_CURRENT_SOURCE_DIR}/${name}.py)
  set_tests_properties(${name} PROPERTIES TIMEOUT 600 ENVIRONMENT "${M3P_PY_TEST_ENVIRONMENT}")
endforeach()
# The active-localization baselines (issue 21) and their hypothesis-relative search.
m3p_add_test(baselines_test baselines_test.cpp)
# Task traces (issue 18).
m3p_add_test(trace_test trace_test.cpp)
target_link_libraries(trace_test PRIVATE nlohmann_json::nlohmann_json)
# Damaged results databases and faults during a study (issue 23): each damaged file given to report,
# export, merge and study --resume, a full disk, SIGTERM and Ctrl-C, a trial's memory limit, with the
# real binary.
add_executable(faults_test faults_test.cpp)
target_link_libraries(faults_test PRIVATE m3p_study GTest::gtest_main SQLite::SQLite3)
target_compile_definitions(faults_test PRIVATE M3P_CLI="$<TARGET_FILE:m3p>")
add_dependencies(faults_test m3p)
add_test(NAME faults_test COMMAND faults_test)
set_tests_properties(faults_test PROPERTIES TIMEOUT 600 ENVIRONMENT "${M3P_TEST_ENVIRONMENT}")
m3p_add_test(oracle_test oracle_test.cpp)
