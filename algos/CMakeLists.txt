add_library(smarl_algos
  builtin_algos.cc
)
target_link_libraries(smarl_algos PUBLIC smarl_core smarl_models smarl_envs)
smarl_target_settings(smarl_algos)
