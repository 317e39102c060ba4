// The recurrent core (spec/algos.md §1.4): `layers` GRU or LSTM cells stacked, the output of layer
// l the input of layer l+1, the weights shared by every row (agent).
//
// State layout, per row: [L, C, W] with L layers, C carries (1 for GRU: h; 2 for LSTM: c then h,
// as in the reference) and W the width. The networks keep a leading batch and row axis,
// [B, R, L, C, W] (R = N agents, or 1 for the global value), so that flattening B·R rows is a view.
// The initial state is zeros. A network built without RNN passes a zero [B, R, L, 1, W] state
// through unchanged, as the reference does with --no-rnn.
#pragma once

#include <cstdint>
#include <string>

#include <torch/torch.h>

#include "core/config.h"
#include "models/gru_cell.h"
#include "models/lstm_cell.h"

namespace smarl::models {

struct RnnConfig {
  bool enabled = true;       // false: no recurrence (--no-rnn)
  std::string cell = "gru";  // or "lstm" (--use-lstm)
  int layers = 1;            // rnn_layers

  int64_t carries() const { return enabled && cell == "lstm" ? 2 : 1; }

  template <class V>
  void visit(V& v) {
    v("enabled", enabled);
    v("cell", cell, core::OneOf{{"gru", "lstm"}});
    v("layers", layers, core::Range<int>{1, 16});
  }
};

struct RnnOutput {
  torch::Tensor output;  // [R...,W] for a step, [T,R...,W] for a sequence
  torch::Tensor state;   // [R...,L,C,W], after the last step
};

class RnnImpl : public torch::nn::Module {
 public:
  // The input of layer 0 and every carry have width `width`.
  RnnImpl(const RnnConfig& config, int64_t width);

  // R... are any leading row axes (e.g. B,N), flattened into independent rows.
  // One step: x [R...,W], state [R...,L,C,W].
  RnnOutput step(const torch::Tensor& x, const torch::Tensor& state);

  // T steps: x [T,R...,W], state [R...,L,C,W] (the state before step 0). With 0 < chunk_len < T the
  // state is reset to zero before steps chunk_len, 2·chunk_len, ... (T must be a multiple of it):
  // the reference's chunked recurrence of the updates (spec/algos.md §3.0, §6.15). The chunks are
  // run side by side as extra rows, so the sequential depth is chunk_len, not T. Each layer's input
  // half is computed for all steps in one matrix product.
  RnnOutput scan(const torch::Tensor& x, const torch::Tensor& state, int64_t chunk_len = 0);

  int64_t macs(int64_t rows) const;  // one step

  const RnnConfig& config() const { return config_; }
  int64_t width() const { return width_; }

 private:
  // x [T,M,W], state [M,L,C,W].
  RnnOutput scan_rows(const torch::Tensor& x, const torch::Tensor& state, int64_t chunk_len);
  // Layer l over a whole sequence: x [T,M,W], carry [M,C,W] -> (outputs [T,M,W], carry [M,C,W]).
  std::pair<torch::Tensor, torch::Tensor> run_layer(size_t l, const torch::Tensor& x,
                                                    const torch::Tensor& carry);

  RnnConfig config_;
  int64_t width_;
  std::vector<GruCell> gru_;
  std::vector<LstmCell> lstm_;
};
TORCH_MODULE(Rnn);

// A zero state [rows..., L, C, W] for `config` (C = 1 without RNN), e.g. rows = {B, N}.
torch::Tensor zero_rnn_state(const RnnConfig& config, int64_t width, torch::IntArrayRef rows,
                             const torch::TensorOptions& options);

}  // namespace smarl::models
