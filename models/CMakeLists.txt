# Filled by the models issue; an INTERFACE library until it has sources.
add_library(smarl_models INTERFACE)
target_link_libraries(smarl_models INTERFACE smarl_core)
