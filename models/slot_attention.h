// The attention step of a GraphTransformer layer (models/graph_transformer.h) over each receiver's
// K neighbour slots, as one fused op, forward and backward, that works on one receiver at a time
// while its rows are in cache. For receiver r, head h and slot k:
//   logit_{h,k} = <q_{r,h}, x_{r,k}>          q [R,H,F] (queries, already scaled), x [R,K,F]
//   α_{h,k}     = softmax of the logits over the real slots of r (mask [R,K]); 0 on masked slots,
//                 and 0 everywhere when r has no real slot
//   pooled_{r,h} = [Σ_k α_{h,k} x_{r,k} | Σ_k α_{h,k} e_{r,k} | Σ_k α_{h,k}]   e [R,K,E]
// The unfused form (bmm, masked softmax, two bmm) is three products of tiny matrices per receiver,
// which LibTorch's CPU bmm runs as one select and one gemm call per matrix above 400
// multiply-adds: at R = 3,072 that per-call overhead was most of a training iteration.
#pragma once

#include <torch/torch.h>

namespace smarl::models {

struct SlotAttention {
  torch::Tensor pooled;  // [R,H,F+E+1], differentiable in queries, slots and edges
  torch::Tensor alpha;   // [R,H,K], the attention weights (not differentiable)
};

// queries [R,H,F], slots [R,K,F], edges [R,K,E] of one floating type, mask [R,K] bool.
// On CPU the fused op; on other devices slot_attention_unfused.
SlotAttention slot_attention(const torch::Tensor& queries, const torch::Tensor& slots,
                             const torch::Tensor& edges, const torch::Tensor& mask);

// The same function on a graph's slots read in place: x_{r,k} = nodes[b, senders[b,i,k]] for
// receiver r = b·N + i, without the gathered copy [B·N,K,F] (written once and read back, it was
// the first touch of most cache lines in the forward), and the backward adds each slot's
// gradient into the nodes' gradient directly (the same sums in the same order as gathering with
// models/gather_rows.h first, so the same bits). queries [B·N,H,F], nodes [B,V,F], senders
// [B,N,K] int64 in [0,V), edges [B,N,K,E], mask [B,N,K] bool; alpha [B·N,H,K], pooled
// [B·N,H,F+E+1]. Off the CPU: gathered rows and slot_attention_unfused.
SlotAttention graph_slot_attention(const torch::Tensor& queries, const torch::Tensor& nodes,
                                   const torch::Tensor& senders, const torch::Tensor& edges,
                                   const torch::Tensor& mask);

// Which compiled loops the fused op runs (models/slot_attention_loops.h), process-wide: the AVX2
// copy or the x86-64 baseline one, the heads in vector lanes for rows of F = 7 (or one head at a
// time), and a head's pooled row summed in registers for F = 8, 16, 24, 32 (or in memory). All
// give the same bits; by default AVX2 where the CPU has it and the other two on. For tests and
// benchmarks that compare them.
struct SlotAttentionLoops {
  bool avx2;
  bool heads_in_lanes;
  bool rows_in_registers;
};
bool slot_attention_avx2_available();
SlotAttentionLoops slot_attention_loops();
// Throws when avx2 is asked of a CPU or build without it.
void set_slot_attention_loops(const SlotAttentionLoops& loops);

// The same function from LibTorch ops (bmm, masked softmax, bmm), differentiated by autograd.
SlotAttention slot_attention_unfused(const torch::Tensor& queries, const torch::Tensor& slots,
                                     const torch::Tensor& edges, const torch::Tensor& mask);

}  // namespace smarl::models
