#include "models/rnn.h"

#include "core/errors.h"

namespace smarl::models {

RnnImpl::RnnImpl(const RnnConfig& config, int64_t width) : config_(config), width_(width) {
  SMARL_CHECK(config.enabled, "an Rnn module is only built when the RNN is enabled");
  SMARL_CHECK(config.cell == "gru" || config.cell == "lstm", "unknown RNN cell " << config.cell);
  for (int l = 0; l < config.layers; ++l) {
    const std::string name = "cell" + std::to_string(l);
    if (config.cell == "gru") {
      gru_.push_back(register_module(name, GruCell(width, width)));
    } else {
      lstm_.push_back(register_module(name, LstmCell(width, width)));
    }
  }
}

std::pair<torch::Tensor, torch::Tensor> RnnImpl::run_layer(size_t l, const torch::Tensor& x,
                                                           const torch::Tensor& carry) {
  const int64_t T = x.size(0);
  std::vector<torch::Tensor> outputs;
  outputs.reserve(T);
  if (!gru_.empty()) {
    auto& cell = gru_[l];
    const auto gates = cell->input_gates(x);  // [T,M,3W]
    auto h = carry.select(1, 0);
    for (int64_t t = 0; t < T; ++t) outputs.push_back(h = cell->step(gates[t], h));
    return {torch::stack(outputs), h.unsqueeze(1)};
  }
  auto& cell = lstm_[l];
  const auto gates = cell->input_gates(x);  // [T,M,4W]
  auto c = carry.select(1, 0), h = carry.select(1, 1);
  for (int64_t t = 0; t < T; ++t) {
    std::tie(c, h) = cell->step(gates[t], c, h);
    outputs.push_back(h);
  }
  return {torch::stack(outputs), torch::stack({c, h}, 1)};
}

RnnOutput RnnImpl::step(const torch::Tensor& x, const torch::Tensor& state) {
  auto out = scan(x.unsqueeze(0), state);
  return {out.output.squeeze(0), out.state};
}

RnnOutput RnnImpl::scan(const torch::Tensor& x, const torch::Tensor& state, int64_t chunk_len) {
  SMARL_CHECK(x.dim() >= 2 && state.dim() == x.dim() + 1,
              "Rnn expects x [T,R...,W] and state [R...,L,C,W], got " << x.sizes() << " and "
                                                                      << state.sizes());
  const int64_t T = x.size(0);
  auto out =
      scan_rows(x.reshape({T, -1, x.size(-1)}),
                state.reshape({-1, state.size(-3), state.size(-2), state.size(-1)}), chunk_len);
  return {out.output.reshape(x.sizes()), out.state.reshape(state.sizes())};
}

RnnOutput RnnImpl::scan_rows(const torch::Tensor& x, const torch::Tensor& state,
                             int64_t chunk_len) {
  const int64_t T = x.size(0), M = x.size(1);
  SMARL_CHECK(x.dim() == 3 && x.size(2) == width_,
              "Rnn expects x [T,M," << width_ << "], got " << x.sizes());
  SMARL_CHECK(state.dim() == 4 && state.size(0) == M && state.size(1) == config_.layers &&
                  state.size(2) == config_.carries() && state.size(3) == width_,
              "Rnn state must be [M=" << M << ", L=" << config_.layers
                                      << ", C=" << config_.carries() << ", W=" << width_
                                      << "], got " << state.sizes());
  if (chunk_len > 0 && chunk_len < T) {
    SMARL_CHECK(T % chunk_len == 0, "T=" << T << " is not a multiple of chunk_len=" << chunk_len);
    const int64_t chunks = T / chunk_len;
    // [T,M,W] -> [chunk_len, chunks·M, W]: chunk c of row m becomes row c·M + m.
    const auto rows = x.reshape({chunks, chunk_len, M, width_})
                          .transpose(0, 1)
                          .reshape({chunk_len, chunks * M, width_});
    const auto start =
        torch::cat({state, torch::zeros({(chunks - 1) * M, state.size(1), state.size(2), width_},
                                        state.options())});
    auto out = scan_rows(rows, start, 0);
    const auto output =
        out.output.view({chunk_len, chunks, M, width_}).transpose(0, 1).reshape({T, M, width_});
    return {output, out.state.narrow(0, (chunks - 1) * M, M)};
  }
  auto input = x;
  std::vector<torch::Tensor> carries;
  for (int l = 0; l < config_.layers; ++l) {
    auto [output, carry] = run_layer(l, input, state.select(1, l));
    carries.push_back(carry);
    input = output;
  }
  return {input, torch::stack(carries, 1)};
}

int64_t RnnImpl::macs(int64_t rows) const {
  int64_t total = 0;
  for (const auto& cell : gru_) total += cell->macs(rows);
  for (const auto& cell : lstm_) total += cell->macs(rows);
  return total;
}

torch::Tensor zero_rnn_state(const RnnConfig& config, int64_t width, torch::IntArrayRef rows,
                             const torch::TensorOptions& options) {
  std::vector<int64_t> shape(rows.begin(), rows.end());
  shape.insert(shape.end(), {config.layers, config.carries(), width});
  return torch::zeros(shape, options);
}

}  // namespace smarl::models
