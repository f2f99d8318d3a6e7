# Install rules: `cmake --install build --prefix P` gives
#   P/bin/m3p, P/bin/m3p_bench          the programs (RPATH $ORIGIN/../lib: they find P/lib's libraries)
#   P/lib/libm3p_core.so, libm3p_parallel.so   exported as m3p::core and m3p::parallel
#   P/lib/cmake/m3p/                    m3pConfig.cmake, its version file and the exported targets
#   P/include/m3p/                      the public headers
#   P/share/m3p/reports/, profiles/     the report scripts, the scenarios and the built-in study profiles
#   P/<python dir>/m3p/                 the Python module (python/CMakeLists.txt)
# The build tree mirrors share/m3p in ${M3P_BUILD_DATADIR} (links to the source tree), so that a program
# finds its data the same way from the build tree and from P (bench/cli/data_dir.cpp).
include(CMakePackageConfigHelpers)

# The build tree's share/m3p: links, so that an edited report script is used without a rebuild.
file(MAKE_DIRECTORY ${M3P_BUILD_DATADIR}/profiles)
foreach(link reports profiles/scenarios profiles/studies)
  if(NOT EXISTS ${M3P_BUILD_DATADIR}/${link})
    file(CREATE_LINK ${PROJECT_SOURCE_DIR}/${link} ${M3P_BUILD_DATADIR}/${link} SYMBOLIC)
  endif()
endforeach()

set(M3P_INSTALLED_PROGRAMS m3p)
if(TARGET m3p_bench)
  list(APPEND M3P_INSTALLED_PROGRAMS m3p_bench)
endif()
set_target_properties(${M3P_INSTALLED_PROGRAMS} PROPERTIES INSTALL_RPATH "$ORIGIN/${M3P_BIN_TO_LIB}")
set_target_properties(m3p_core m3p_parallel PROPERTIES INSTALL_RPATH "$ORIGIN")

install(TARGETS ${M3P_INSTALLED_PROGRAMS} RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(TARGETS m3p_core m3p_parallel EXPORT m3pTargets
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR} ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})

# Public headers: everything under core/m3p and parallel/m3p but the internal YAML helper (it includes
# yaml-cpp, a private dependency).
install(DIRECTORY core/m3p parallel/m3p DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}
        FILES_MATCHING PATTERN "*.hpp" PATTERN "yaml_paths.hpp" EXCLUDE)

install(DIRECTORY reports/ DESTINATION ${M3P_INSTALL_DATADIR}/reports FILES_MATCHING PATTERN "*.py"
        PATTERN "__pycache__" EXCLUDE PATTERN "m3p" EXCLUDE)
install(DIRECTORY profiles/scenarios profiles/studies DESTINATION ${M3P_INSTALL_DATADIR}/profiles
        FILES_MATCHING PATTERN "*.yaml")
install(FILES README.md DESTINATION ${CMAKE_INSTALL_DOCDIR})
install(DIRECTORY profiles/ DESTINATION ${CMAKE_INSTALL_DOCDIR} FILES_MATCHING PATTERN "*.md")

if(NOT M3P_SHARED)
  # Static libraries would carry their private dependencies into users' links: no package then.
  message(STATUS "m3p: M3P_SHARED is off: the CMake package (m3pConfig.cmake) is not installed")
  return()
endif()
install(EXPORT m3pTargets NAMESPACE m3p:: DESTINATION ${M3P_INSTALL_CMAKEDIR})
configure_package_config_file(cmake/m3pConfig.cmake.in ${PROJECT_BINARY_DIR}/m3pConfig.cmake
                              INSTALL_DESTINATION ${M3P_INSTALL_CMAKEDIR})
# 0.x: a minor version may break the interface.
write_basic_package_version_file(${PROJECT_BINARY_DIR}/m3pConfigVersion.cmake COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/m3pConfig.cmake ${PROJECT_BINARY_DIR}/m3pConfigVersion.cmake
        DESTINATION ${M3P_INSTALL_CMAKEDIR})

