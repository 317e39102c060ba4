# The install / find_package / plugin template / deployment path, as a user takes it
# (install_test.sh). It compiles the template (two LibTorch translation units per core), so it
# carries the "slow" label and a longer limit than the unit tests.
add_test(NAME install.PluginTemplateAndDeployment
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/install_test.sh ${CMAKE_BINARY_DIR})
set_tests_properties(install.PluginTemplateAndDeployment PROPERTIES TIMEOUT 900 LABELS slow)
