# m3p_parallel: TBB executors (the only TBB user in m3p).
add_library(m3p_parallel STATIC m3p/parallel/tbb_executor.cpp)
target_include_directories(m3p_parallel PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(m3p_parallel PUBLIC m3p_core PRIVATE TBB::tbb)
