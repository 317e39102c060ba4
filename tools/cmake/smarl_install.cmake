# `cmake --install build --prefix P` (docs/install.md):
#   P/bin/smarl                          the CLI
#   P/lib/libsmarl_*.so                  core, models, envs, algos, experiments
#   P/include/smarl/{core,models,...}/   the public headers
#   P/share/smarl/experiments/           the shipped experiment files (not results/)
#   P/share/smarl/tools/                 the plot scripts `smarl report` runs
#   P/share/smarl/plugin_template/       the out-of-tree plugin to start from
#   P/lib/cmake/smarl/                   smarlConfig.cmake, its version file, smarlTargets.cmake
include(CMakePackageConfigHelpers)

set(smarl_libraries smarl_core smarl_models smarl_envs smarl_algos smarl_experiments)
foreach(library ${smarl_libraries})
  string(REPLACE "smarl_" "" export_name ${library})
  set_target_properties(${library} PROPERTIES EXPORT_NAME ${export_name})
  add_library(smarl::${export_name} ALIAS ${library})
endforeach()

install(TARGETS ${smarl_libraries} EXPORT smarlTargets
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(TARGETS smarl RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(EXPORT smarlTargets NAMESPACE smarl:: DESTINATION ${SMARL_INSTALL_CMAKEDIR})

foreach(folder core models envs algos experiments)
  install(DIRECTORY ${CMAKE_SOURCE_DIR}/${folder}/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/smarl/${folder}
          FILES_MATCHING PATTERN "*.h" PATTERN "results" EXCLUDE)
endforeach()
install(DIRECTORY ${CMAKE_SOURCE_DIR}/experiments/ DESTINATION ${CMAKE_INSTALL_DATADIR}/smarl/experiments
        FILES_MATCHING PATTERN "*.json" PATTERN "results" EXCLUDE)
install(FILES ${CMAKE_SOURCE_DIR}/tools/report_plots.py ${CMAKE_SOURCE_DIR}/tools/plot.py
              ${CMAKE_SOURCE_DIR}/tools/scaling_plot.py
        DESTINATION ${CMAKE_INSTALL_DATADIR}/smarl/tools)
install(DIRECTORY ${CMAKE_SOURCE_DIR}/tools/plugin_template/
        DESTINATION ${CMAKE_INSTALL_DATADIR}/smarl/plugin_template)

configure_package_config_file(${CMAKE_SOURCE_DIR}/tools/cmake/smarlConfig.cmake.in
                              ${CMAKE_BINARY_DIR}/generated/cmake/smarlConfig.cmake
                              INSTALL_DESTINATION ${SMARL_INSTALL_CMAKEDIR}
                              PATH_VARS CMAKE_INSTALL_BINDIR CMAKE_INSTALL_DATADIR)
# 0.x: a new minor version may change the API, so only the same minor version is compatible.
write_basic_package_version_file(${CMAKE_BINARY_DIR}/generated/cmake/smarlConfigVersion.cmake
                                 VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_BINARY_DIR}/generated/cmake/smarlConfig.cmake
              ${CMAKE_BINARY_DIR}/generated/cmake/smarlConfigVersion.cmake
              ${CMAKE_SOURCE_DIR}/tools/cmake/smarl_dependencies.cmake
        DESTINATION ${SMARL_INSTALL_CMAKEDIR})
