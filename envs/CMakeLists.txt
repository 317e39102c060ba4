add_library(smarl_envs
  builtin_envs.cc
)
target_link_libraries(smarl_envs PUBLIC smarl_core smarl_bullet Eigen3::Eigen PkgConfig::CAIRO)
smarl_target_settings(smarl_envs)
