// The slot attention's per-receiver loops (models/slot_attention.h) on raw arrays. The same loops
// are compiled twice: for the x86-64 baseline (SSE2, slot_attention_loops_baseline.cc) and with
// AVX2 (slot_attention_loops_avx2.cc, -mavx2 and no FMA, so every product is rounded before its
// sum as in the baseline: the same bits); models/slot_attention.cc picks the AVX2 copy where the
// CPU has it. No LibTorch here: the AVX2 file is compiled without the project's precompiled
// header (whose flags differ).
#pragma once

#include <cstdint>

namespace smarl::models::slot_loops {

// H heads, K slots per receiver, F features per slot row, E edge features.
struct Sizes {
  int64_t H, K, F, E;
  int64_t C() const { return F + E + 1; }  // a pooled row: [Σ α x | Σ α e | Σ α]
};

// Where receiver r's slot rows lie: x_{r,k} = table[(r / N)·V + senders[r·K + k]], each row F
// wide. The receivers of one group (N of them, e.g. one graph's agents) read only their group's V
// rows, so groups never share a row.
template <typename T>
struct SlotRows {
  const T* table;
  const int64_t* senders;  // [R,K], local to the group: in [0, V)
  int64_t N, V;
  const T* group(int64_t r, int64_t F) const { return table + (r / N) * V * F; }
};

// queries [R,H,F], edges [R,K,E], mask [R,K] -> alpha [R,H,K], pooled [R,H,C].
template <typename T>
struct ForwardArrays {
  const T* queries;
  SlotRows<T> rows;
  const T* edges;
  const bool* mask;
  T* alpha;
  T* pooled;
};

// grad [R,H,C] (of pooled), queries, rows, edges, mask, alpha as saved by the forward ->
// grad_queries [R,H,F], grad_table [G,V,F], grad_edges [R,K,E] (null: not wanted).
template <typename T>
struct BackwardArrays {
  const T* grad;
  const T* queries;
  SlotRows<T> rows;
  const T* edges;
  const bool* mask;
  const T* alpha;
  T* grad_queries;
  T* grad_table;
  T* grad_edges;
};

// How the loops run, each form the same sums in the same order (the same bits): heads_in_lanes
// lets a layer of narrow rows (F = 7, E = 4, float, H <= 4) put its heads in the lanes of one
// vector instead of running over the heads one by one; rows_in_registers sums a head's pooled row
// and query gradient (float, F a multiple of 8 up to 32, E = 4) in registers instead of in memory.
struct LoopChoice {
  bool heads_in_lanes = true;
  bool rows_in_registers = true;
};

// Receivers [begin, end), whole groups (multiples of rows.N). One set per instruction set.
#define SMARL_SLOT_LOOPS_DECLARE(isa)                                                              \
  namespace isa {                                                                                  \
  void forward(const ForwardArrays<float>& a, const Sizes& s, const LoopChoice& c, int64_t begin,  \
               int64_t end);                                                                       \
  void forward(const ForwardArrays<double>& a, const Sizes& s, const LoopChoice& c, int64_t begin, \
               int64_t end);                                                                       \
  void backward(const BackwardArrays<float>& a, const Sizes& s, const LoopChoice& c,               \
                int64_t begin, int64_t end);                                                       \
  void backward(const BackwardArrays<double>& a, const Sizes& s, const LoopChoice& c,              \
                int64_t begin, int64_t end);                                                       \
  }
SMARL_SLOT_LOOPS_DECLARE(baseline)
SMARL_SLOT_LOOPS_DECLARE(avx2)
#undef SMARL_SLOT_LOOPS_DECLARE

}  // namespace smarl::models::slot_loops
