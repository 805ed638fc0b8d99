# Installation: the cagemark CLI, the public library libcagemark.so with its headers
# (include/cagemark/), a CMake package (find_package(cagemark) -> cagemark::cagemark) and a
# pkg-config file. examples/consumer/ is a project built against the installed tree.
include(CMakePackageConfigHelpers)

install(TARGETS cagemark RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(TARGETS cagemark_shared EXPORT cagemarkTargets
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
        INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY ${PROJECT_SOURCE_DIR}/include/cagemark DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})

set(CAGEMARK_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/cagemark)
install(EXPORT cagemarkTargets NAMESPACE cagemark:: DESTINATION ${CAGEMARK_CMAKE_DIR})
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/cagemarkConfig.cmake.in
                              ${PROJECT_BINARY_DIR}/cagemarkConfig.cmake
                              INSTALL_DESTINATION ${CAGEMARK_CMAKE_DIR})
write_basic_package_version_file(${PROJECT_BINARY_DIR}/cagemarkConfigVersion.cmake
                                 COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/cagemarkConfig.cmake ${PROJECT_BINARY_DIR}/cagemarkConfigVersion.cmake
        DESTINATION ${CAGEMARK_CMAKE_DIR})

configure_file(${PROJECT_SOURCE_DIR}/cmake/cagemark.pc.in ${PROJECT_BINARY_DIR}/cagemark.pc @ONLY)
install(FILES ${PROJECT_BINARY_DIR}/cagemark.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)
