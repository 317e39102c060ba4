#include "models/slot_attention.h"

#include <atomic>

#include <ATen/Parallel.h>

#include "core/errors.h"
#include "models/masked_softmax.h"
#include "models/slot_attention_loops.h"

namespace smarl::models {

namespace {

using torch::autograd::AutogradContext;
using torch::autograd::variable_list;

namespace loops = slot_loops;

// Receivers per task when LibTorch runs the loop on several threads.
constexpr int64_t kGrain = 128;

// Groups per task when LibTorch runs the loop on several threads (about kGrain receivers).
int64_t group_grain(int64_t N) { return std::max<int64_t>(1, kGrain / std::max<int64_t>(N, 1)); }

bool cpu_has_avx2() {
#if SMARL_SLOT_LOOPS_AVX2
  static const bool has = __builtin_cpu_supports("avx2");
  return has;
#else
  return false;
#endif
}

// The loops that run (set_slot_attention_loops), as bits: 1 avx2, 2 heads in lanes, 4 rows in
// registers.
std::atomic<int> chosen_loops{-1};  // -1: not chosen yet, the default

SlotAttentionLoops current_loops() {
  const int bits = chosen_loops.load(std::memory_order_relaxed);
  if (bits < 0) return {cpu_has_avx2(), true, true};
  return {(bits & 1) != 0, (bits & 2) != 0, (bits & 4) != 0};
}

// Runs the forward or backward loops over receivers [begin, end) of the chosen copy.
template <typename Arrays>
void run_forward(const Arrays& arrays, const loops::Sizes& s, int64_t begin, int64_t end) {
  const SlotAttentionLoops chosen = current_loops();
  const loops::LoopChoice choice{chosen.heads_in_lanes, chosen.rows_in_registers};
#if SMARL_SLOT_LOOPS_AVX2
  if (chosen.avx2) return loops::avx2::forward(arrays, s, choice, begin, end);
#endif
  loops::baseline::forward(arrays, s, choice, begin, end);
}

template <typename Arrays>
void run_backward(const Arrays& arrays, const loops::Sizes& s, int64_t begin, int64_t end) {
  const SlotAttentionLoops chosen = current_loops();
  const loops::LoopChoice choice{chosen.heads_in_lanes, chosen.rows_in_registers};
#if SMARL_SLOT_LOOPS_AVX2
  if (chosen.avx2) return loops::avx2::backward(arrays, s, choice, begin, end);
#endif
  loops::baseline::backward(arrays, s, choice, begin, end);
}

// Inputs: queries [R,H,F], table [G,V,F], senders [R,K] int64 in [0,V), edges [R,K,E], mask
// [R,K] bool, with R = G·N; N travels in ctx->saved_data.
class SlotAttentionFunction : public torch::autograd::Function<SlotAttentionFunction> {
 public:
  static variable_list forward(AutogradContext* ctx, const torch::Tensor& queries,
                               const torch::Tensor& table, const torch::Tensor& senders,
                               const torch::Tensor& edges, const torch::Tensor& mask, int64_t N) {
    const auto q = queries.contiguous(), x = table.contiguous(), e = edges.contiguous();
    const auto idx = senders.contiguous(), m = mask.contiguous();
    const int64_t V = x.size(1);
    const loops::Sizes s{q.size(1), idx.size(1), x.size(2), e.size(2)};
    const int64_t R = q.size(0), G = R / N;
    auto pooled = torch::empty({R, s.H, s.C()}, q.options());
    auto alpha = torch::empty({R, s.H, s.K}, q.options());
    AT_DISPATCH_FLOATING_TYPES(q.scalar_type(), "slot_attention", [&] {
      const loops::ForwardArrays<scalar_t> arrays{
          q.data_ptr<scalar_t>(),     {x.data_ptr<scalar_t>(), idx.data_ptr<int64_t>(), N, V},
          e.data_ptr<scalar_t>(),     m.data_ptr<bool>(),
          alpha.data_ptr<scalar_t>(), pooled.data_ptr<scalar_t>()};
      at::parallel_for(0, G, group_grain(N), [&](int64_t begin, int64_t end) {
        run_forward(arrays, s, begin * N, end * N);
      });
    });
    ctx->save_for_backward({q, x, idx, e, m, alpha});
    ctx->saved_data["N"] = N;
    ctx->mark_non_differentiable({alpha});
    return {pooled, alpha};
  }

  static variable_list backward(AutogradContext* ctx, variable_list grads) {
    const auto saved = ctx->get_saved_variables();
    const auto &q = saved[0], &x = saved[1], &idx = saved[2], &e = saved[3], &m = saved[4],
               &alpha = saved[5];
    const int64_t N = ctx->saved_data["N"].toInt(), V = x.size(1);
    if (!grads[0].defined()) return variable_list(6);
    const auto grad = grads[0].contiguous();
    const loops::Sizes s{q.size(1), idx.size(1), x.size(2), e.size(2)};
    const int64_t R = q.size(0), G = R / N;
    auto grad_q = torch::empty_like(q), grad_table = torch::empty_like(x);
    const bool want_e = ctx->needs_input_grad(3);
    auto grad_e = want_e ? torch::empty_like(e) : torch::Tensor();
    AT_DISPATCH_FLOATING_TYPES(q.scalar_type(), "slot_attention_backward", [&] {
      const loops::BackwardArrays<scalar_t> arrays{
          grad.data_ptr<scalar_t>(),
          q.data_ptr<scalar_t>(),
          {x.data_ptr<scalar_t>(), idx.data_ptr<int64_t>(), N, V},
          e.data_ptr<scalar_t>(),
          m.data_ptr<bool>(),
          alpha.data_ptr<scalar_t>(),
          grad_q.data_ptr<scalar_t>(),
          grad_table.data_ptr<scalar_t>(),
          want_e ? grad_e.data_ptr<scalar_t>() : nullptr};
      // Whole groups per task: a group's table rows are written by its own receivers only.
      at::parallel_for(0, G, group_grain(N), [&](int64_t begin, int64_t end) {
        run_backward(arrays, s, begin * N, end * N);
      });
    });
    return {grad_q, grad_table, torch::Tensor(), grad_e, torch::Tensor(), torch::Tensor()};
  }
};

// Every sender in [0, V): the kernels read rows by these indices without checking.
void check_senders(const torch::Tensor& senders, int64_t V) {
  const auto idx = senders.contiguous();
  const int64_t* p = idx.data_ptr<int64_t>();
  bool bad = false;
  for (int64_t i = 0, n = idx.numel(); i < n; ++i) {
    bad |= static_cast<uint64_t>(p[i]) >= static_cast<uint64_t>(V);
  }
  SMARL_CHECK(!bad, "slot attention: a sender index outside [0, " << V << ")");
}

}  // namespace

bool slot_attention_avx2_available() { return cpu_has_avx2(); }

SlotAttentionLoops slot_attention_loops() { return current_loops(); }

void set_slot_attention_loops(const SlotAttentionLoops& loops) {
  SMARL_CHECK(!loops.avx2 || cpu_has_avx2(),
              "slot attention: AVX2 loops asked of a CPU or build without them");
  chosen_loops.store(
      (loops.avx2 ? 1 : 0) | (loops.heads_in_lanes ? 2 : 0) | (loops.rows_in_registers ? 4 : 0),
      std::memory_order_relaxed);
}

SlotAttention slot_attention_unfused(const torch::Tensor& queries, const torch::Tensor& slots,
                                     const torch::Tensor& edges, const torch::Tensor& mask) {
  const auto logits = torch::bmm(queries, slots.transpose(1, 2));  // [R,H,K]
  const auto alpha = masked_softmax(logits, mask.unsqueeze(1), 2);
  const auto values = torch::cat({slots, edges, torch::ones_like(slots.narrow(2, 0, 1))}, 2);
  return {torch::bmm(alpha, values), alpha.detach()};
}

SlotAttention graph_slot_attention(const torch::Tensor& queries, const torch::Tensor& nodes,
                                   const torch::Tensor& senders, const torch::Tensor& edges,
                                   const torch::Tensor& mask) {
  SMARL_CHECK(queries.dim() == 3 && nodes.dim() == 3 && senders.dim() == 3 && edges.dim() == 4 &&
                  mask.dim() == 3,
              "graph_slot_attention expects queries [B·N,H,F], nodes [B,V,F], senders [B,N,K], "
              "edges [B,N,K,E], mask [B,N,K]; got "
                  << queries.sizes() << ", " << nodes.sizes() << ", " << senders.sizes() << ", "
                  << edges.sizes() << ", " << mask.sizes());
  const int64_t B = nodes.size(0), V = nodes.size(1), F = nodes.size(2);
  const int64_t N = senders.size(1), K = senders.size(2), E = edges.size(3);
  SMARL_CHECK(senders.size(0) == B && queries.size(0) == B * N && queries.size(2) == F &&
                  edges.size(0) == B && edges.size(1) == N && edges.size(2) == K &&
                  mask.sizes() == senders.sizes(),
              "graph_slot_attention: mismatched shapes " << queries.sizes() << ", " << nodes.sizes()
                                                         << ", " << senders.sizes() << ", "
                                                         << edges.sizes() << ", " << mask.sizes());
  SMARL_CHECK(nodes.scalar_type() == queries.scalar_type() &&
                  edges.scalar_type() == queries.scalar_type() &&
                  senders.scalar_type() == torch::kInt64 && mask.scalar_type() == torch::kBool,
              "graph_slot_attention: queries, nodes and edges of one floating type, int64 "
              "senders and a bool mask");
  const auto flat_senders = senders.reshape({B * N, K});
  const auto flat_edges = edges.reshape({B * N, K, E});
  const auto flat_mask = mask.reshape({B * N, K});
  if (!queries.device().is_cpu() || N == 0) {
    // Off the CPU, batched products are one kernel launch: the fused loop is a CPU kernel.
    const auto offsets = torch::arange(B, senders.options()).mul_(V).view({B, 1, 1});
    const auto rows = (senders + offsets).view({-1});
    const auto slots = nodes.reshape({B * V, F}).index_select(0, rows).view({B * N, K, F});
    return slot_attention_unfused(queries, slots, flat_edges, flat_mask);
  }
  check_senders(flat_senders, V);
  const auto outputs =
      SlotAttentionFunction::apply(queries, nodes, flat_senders, flat_edges, flat_mask, N);
  return {outputs[0], outputs[1]};
}

SlotAttention slot_attention(const torch::Tensor& queries, const torch::Tensor& slots,
                             const torch::Tensor& edges, const torch::Tensor& mask) {
  SMARL_CHECK(
      queries.dim() == 3 && slots.dim() == 3 && edges.dim() == 3 && mask.dim() == 2,
      "slot_attention expects queries [R,H,F], slots [R,K,F], edges [R,K,E], mask [R,K]; got "
          << queries.sizes() << ", " << slots.sizes() << ", " << edges.sizes() << ", "
          << mask.sizes());
  const int64_t R = queries.size(0), K = slots.size(1), F = slots.size(2);
  SMARL_CHECK(queries.size(2) == F && slots.size(0) == R && edges.size(0) == R &&
                  edges.size(1) == K && mask.size(0) == R && mask.size(1) == K,
              "slot_attention: mismatched shapes " << queries.sizes() << ", " << slots.sizes()
                                                   << ", " << edges.sizes() << ", "
                                                   << mask.sizes());
  SMARL_CHECK(slots.scalar_type() == queries.scalar_type() &&
                  edges.scalar_type() == queries.scalar_type() &&
                  mask.scalar_type() == torch::kBool,
              "slot_attention: queries, slots and edges of one floating type and a bool mask");
  if (!queries.device().is_cpu() || R == 0) {
    return slot_attention_unfused(queries, slots, edges, mask);
  }
  // Each receiver its own group whose V = K rows are its slots, in order.
  const auto senders = torch::arange(K, torch::kInt64).expand({R, K});
  const auto outputs = SlotAttentionFunction::apply(queries, slots, senders, edges, mask, 1);
  return {outputs[0], outputs[1]};
}

}  // namespace smarl::models
