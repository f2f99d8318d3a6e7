# The m3p command line and the Google Benchmark micro-benchmarks.
add_executable(m3p m3p_main.cpp report_text.cpp)
target_link_libraries(m3p PRIVATE m3p_core m3p_parallel m3p_render CLI11::CLI11)
set_target_properties(m3p PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})

if(M3P_BUILD_BENCHMARKS)
  file(GLOB M3P_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/micro/*.cpp)
  if(M3P_BENCH_SOURCES)
    add_executable(m3p_bench ${M3P_BENCH_SOURCES})
    target_link_libraries(m3p_bench PRIVATE m3p_core m3p_parallel benchmark::benchmark)
    target_include_directories(m3p_bench PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
    set_target_properties(m3p_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
  endif()
endif()
