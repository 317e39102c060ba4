#include "models/agent_rows.h"

#include <ATen/Parallel.h>

#include <type_traits>

#include "core/errors.h"
#include "models/avx2_clones.h"

namespace smarl::models {

namespace {

using torch::autograd::AutogradContext;
using torch::autograd::variable_list;

// grad_x[b,v] = grad_agents[b,v] + grad_table[b,v] for v < N, 0 + grad_table[b,v] for v >= N,
// graphs [begin, end).
template <typename T>
inline void sum_graph_gradients(const T* agents, const T* table, T* out, int64_t V, int64_t N,
                                int64_t F, int64_t begin, int64_t end) {
  for (int64_t b = begin; b < end; ++b) {
    const T* a = agents + b * N * F;
    const T* t = table + b * V * F;
    T* o = out + b * V * F;
    for (int64_t i = 0; i < N * F; ++i) o[i] = a[i] + t[i];
    for (int64_t i = N * F; i < V * F; ++i) o[i] = T(0) + t[i];
  }
}

// The float loop compiled for the baseline and for AVX2 (models/avx2_clones.h).
SMARL_AVX2_CLONES void sum_graph_gradients_float(const float* agents, const float* table,
                                                 float* out, int64_t V, int64_t N, int64_t F,
                                                 int64_t begin, int64_t end) {
  sum_graph_gradients(agents, table, out, V, N, F, begin, end);
}

template <typename T>
void sum_row_gradients(const T* agents, const T* table, T* out, int64_t B, int64_t V, int64_t N,
                       int64_t F) {
  at::parallel_for(0, B, 64, [&](int64_t begin, int64_t end) {
    if constexpr (std::is_same_v<T, float>) {
      sum_graph_gradients_float(agents, table, out, V, N, F, begin, end);
    } else {
      sum_graph_gradients(agents, table, out, V, N, F, begin, end);
    }
  });
}

class SplitAgentRows : public torch::autograd::Function<SplitAgentRows> {
 public:
  static variable_list forward(AutogradContext* ctx, const torch::Tensor& x, int64_t N) {
    ctx->saved_data["N"] = N;
    ctx->saved_data["V"] = x.size(1);
    // An unused output's gradient comes as undefined, not as zeros: 0 + (−0) would be +0 where
    // the views alone pass the table's −0 through.
    ctx->set_materialize_grads(false);
    return {x.narrow(1, 0, N), x.view(x.sizes())};
  }

  static variable_list backward(AutogradContext* ctx, variable_list grads) {
    const int64_t N = ctx->saved_data["N"].toInt(), V = ctx->saved_data["V"].toInt();
    const auto& grad_agents = grads[0];
    const auto& grad_table = grads[1];
    // One of the two undefined: what autograd gives through the views alone (no sum).
    if (!grad_agents.defined() && !grad_table.defined()) return {torch::Tensor(), torch::Tensor()};
    if (!grad_agents.defined()) return {grad_table, torch::Tensor()};
    if (!grad_table.defined()) {
      auto padded =
          torch::zeros({grad_agents.size(0), V, grad_agents.size(2)}, grad_agents.options());
      padded.narrow(1, 0, N).copy_(grad_agents);
      return {padded, torch::Tensor()};
    }
    const auto a = grad_agents.contiguous(), t = grad_table.contiguous();
    const int64_t B = t.size(0), F = t.size(2);
    auto out = torch::empty_like(t);
    AT_DISPATCH_FLOATING_TYPES(t.scalar_type(), "split_agent_rows_backward", [&] {
      sum_row_gradients(a.data_ptr<scalar_t>(), t.data_ptr<scalar_t>(), out.data_ptr<scalar_t>(), B,
                        V, N, F);
    });
    return {out, torch::Tensor()};
  }
};

}  // namespace

AgentRows split_agent_rows(const torch::Tensor& x, int64_t N) {
  SMARL_CHECK(x.dim() == 3 && N >= 0 && N <= x.size(1),
              "split_agent_rows expects x [B,V,F] and N <= V; got " << x.sizes() << ", N " << N);
  if (!x.requires_grad() || !torch::GradMode::is_enabled() || !x.device().is_cpu()) {
    return {x.narrow(1, 0, N), x};
  }
  const auto outputs = SplitAgentRows::apply(x, N);
  return {outputs[0], outputs[1]};
}

}  // namespace smarl::models
