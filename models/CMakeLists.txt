add_library(smarl_models
  agent_rows.cc
  agent_value_net.cc
  attention_aggregation.cc
  bias_message_relu.cc
  flop_counter.cc
  gather_rows.cc
  global_value_net.cc
  gnn.cc
  graph_transformer.cc
  gru_cell.cc
  init.cc
  layer_norm.cc
  lstm_cell.cc
  masked_softmax.cc
  mlp.cc
  policy.cc
  policy_description.cc
  rnn.cc
  slot_attention.cc
  slot_attention_loops_baseline.cc
  tanh_normal.cc
)
target_link_libraries(smarl_models PUBLIC smarl_core)
smarl_target_settings(smarl_models)

# A second copy of the slot attention's loops for CPUs with AVX2, chosen at run time
# (models/slot_attention_loops.h). Without FMA: the same roundings, so the same bits, as the
# baseline copy. Not under the precompiled header, whose flags differ.
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$")
  target_sources(smarl_models PRIVATE slot_attention_loops_avx2.cc)
  set_source_files_properties(slot_attention_loops_avx2.cc PROPERTIES
    COMPILE_OPTIONS "-mavx2;-mno-fma;-ffp-contract=off" SKIP_PRECOMPILE_HEADERS ON)
  set_property(SOURCE slot_attention.cc APPEND PROPERTY COMPILE_DEFINITIONS SMARL_SLOT_LOOPS_AVX2=1)
endif()
