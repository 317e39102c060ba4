smarl_test_binary(smarl_models_tests
  agent_rows_test.cc
  bias_message_relu_test.cc
  gather_rows_test.cc
  graph_layers_test.cc
  layer_norm_test.cc
  network_outputs_test.cc
  networks_test.cc
  policy_description_test.cc
  policy_test.cc
  rnn_test.cc
  slot_attention_test.cc
)
target_link_libraries(smarl_models_tests PRIVATE smarl_models)
