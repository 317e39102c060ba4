add_library(smarl_models
  agent_value_net.cc
  attention_aggregation.cc
  global_value_net.cc
  gnn.cc
  graph_transformer.cc
  gru_cell.cc
  init.cc
  lstm_cell.cc
  masked_softmax.cc
  mlp.cc
  policy.cc
  rnn.cc
  tanh_normal.cc
)
target_link_libraries(smarl_models PUBLIC smarl_core)
smarl_target_settings(smarl_models)
