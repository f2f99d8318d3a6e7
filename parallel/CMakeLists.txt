# m3p_parallel: TBB executors (the only TBB user in m3p). Shared (M3P_SHARED), exported as m3p::parallel; its header
# hides TBB (pimpl), so TBB stays private.
add_library(m3p_parallel ${M3P_LIBRARY_TYPE} m3p/parallel/tbb_executor.cpp)
add_library(m3p::parallel ALIAS m3p_parallel)
target_include_directories(m3p_parallel PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}>
                                               $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(m3p_parallel PUBLIC m3p_core PRIVATE TBB::tbb)
set_target_properties(m3p_parallel PROPERTIES EXPORT_NAME parallel VERSION ${PROJECT_VERSION}
                                              SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR})
