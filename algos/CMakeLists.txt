add_library(smarl_algos
  advantage.cc
  builtin_algos.cc
  constraint_value.cc
  crpo/crpo.cc
  dec_ocp_gae.cc
  dgppo/dgppo.cc
  hcbfcrpo/hcbfcrpo.cc
  informarl/informarl.cc
  informarl_lagr/informarl_lagr.cc
  network_optimizer.cc
  on_policy_core.cc
  rollout.cc
  ppo_loss.cc
  schedule.cc
)
target_link_libraries(smarl_algos PUBLIC smarl_core smarl_models smarl_envs)
smarl_target_settings(smarl_algos)
