// The loops of models/slot_attention_loops.h, for the two files that compile them (each defines
// SMARL_SLOT_LOOPS_ISA, the namespace of its copy, before including this: the two copies are
// different functions, never merged by the linker). Include nowhere else.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <type_traits>
#include <vector>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif
#if defined(__AVX__)
#include <immintrin.h>
#endif

#include "models/slot_attention_loops.h"

#ifndef SMARL_SLOT_LOOPS_ISA
#error "define SMARL_SLOT_LOOPS_ISA (the namespace of this copy of the loops) before including"
#endif

namespace smarl::models::slot_loops::SMARL_SLOT_LOOPS_ISA {

// <a, b> over n values (kN when it is a compile-time width, > 0) with eight partial sums
// (a single running sum is one long chain of dependent additions).
template <int64_t kN = 0, typename T>
inline T dot(const T* __restrict a, const T* __restrict b, int64_t n) {
  if (kN > 0) n = kN;
  T partial[8] = {};
  int64_t i = 0;
  for (; i + 8 <= n; i += 8) {
    for (int j = 0; j < 8; ++j) partial[j] += a[i + j] * b[i + j];
  }
  T rest = T(0);
  for (; i < n; ++i) rest += a[i] * b[i];
  return ((partial[0] + partial[4]) + (partial[1] + partial[5])) +
         ((partial[2] + partial[6]) + (partial[3] + partial[7])) + rest;
}

#if defined(__AVX__)
// The same sums for float in one 8-lane register: lanes 0-3 are partial[0..3] above, lanes 4-7
// partial[4..7], each product rounded and then added (no FMA in this build), the same reduction
// order, so the same bits as the loop above and the SSE2 form below.
template <int64_t kN = 0>
inline float dot(const float* __restrict a, const float* __restrict b, int64_t n) {
  if (kN > 0) n = kN;
  __m256 partial = _mm256_setzero_ps();
  int64_t i = 0;
  for (; i + 8 <= n; i += 8) {
    partial = _mm256_add_ps(partial, _mm256_mul_ps(_mm256_loadu_ps(a + i), _mm256_loadu_ps(b + i)));
  }
  float rest = 0.0f;
  for (; i < n; ++i) rest += a[i] * b[i];
  float pair[4];  // partial[j] + partial[j + 4]
  _mm_storeu_ps(pair,
                _mm_add_ps(_mm256_castps256_ps128(partial), _mm256_extractf128_ps(partial, 1)));
  return ((pair[0] + pair[1]) + (pair[2] + pair[3])) + rest;
}
#elif defined(__SSE2__)
// The same sums for float in two 4-lane registers: partial[0..3] and partial[4..7] above, each
// product rounded and then added, the same reduction order, so the same bits. GCC compiled the
// loop above to scalar mulss/addss (perf annotate of the Vl benchmark: the F = 32 dot was a third
// of the forward kernel's samples).
template <int64_t kN = 0>
inline float dot(const float* __restrict a, const float* __restrict b, int64_t n) {
  if (kN > 0) n = kN;
  __m128 low = _mm_setzero_ps(), high = _mm_setzero_ps();
  int64_t i = 0;
  for (; i + 8 <= n; i += 8) {
    low = _mm_add_ps(low, _mm_mul_ps(_mm_loadu_ps(a + i), _mm_loadu_ps(b + i)));
    high = _mm_add_ps(high, _mm_mul_ps(_mm_loadu_ps(a + i + 4), _mm_loadu_ps(b + i + 4)));
  }
  float rest = 0.0f;
  for (; i < n; ++i) rest += a[i] * b[i];
  float pair[4];  // partial[j] + partial[j + 4]
  _mm_storeu_ps(pair, _mm_add_ps(low, high));
  return ((pair[0] + pair[1]) + (pair[2] + pair[3])) + rest;
}
#endif

// Vectors of GCC's vector extension (elementwise IEEE operations, as wide as this build's
// registers allow): one lane per head (HeadLanes), or eight features of a row.
using HeadLanes = float __attribute__((vector_size(16)));
using Lanes8 = float __attribute__((vector_size(32)));

// A row of kF floats (a multiple of 8) summed in registers over a receiver's slots: the row in
// memory was a load and a store per slot, each sum waiting for the last store (perf annotate of
// the F = 32 forward: a fifth of its samples). add_scaled is y += a·x per element, as
// add_scaled's loop below, so the same bits.
template <int64_t kF>
struct RegisterRow {
  static_assert(kF > 0 && kF % 8 == 0, "a whole number of 8-float blocks");
  static constexpr int64_t kBlocks = kF / 8;
  Lanes8 block[kBlocks] = {};
  void add_scaled(float a, const float* x) {
    for (int64_t b = 0; b < kBlocks; ++b) {
      Lanes8 v;
      std::memcpy(&v, x + 8 * b, sizeof v);
      block[b] = block[b] + a * v;
    }
  }
  // += a·x + b·z per element, the sum a·x + b·z first (as add_scaled_pair below).
  void add_scaled_pair(float a, const float* x, float b, const float* z) {
    for (int64_t i = 0; i < kBlocks; ++i) {
      Lanes8 u, v;
      std::memcpy(&u, x + 8 * i, sizeof u);
      std::memcpy(&v, z + 8 * i, sizeof v);
      block[i] = block[i] + (a * u + b * v);
    }
  }
  // y += the row, per element.
  void add_to(float* y) const {
    for (int64_t b = 0; b < kBlocks; ++b) {
      Lanes8 v;
      std::memcpy(&v, y + 8 * b, sizeof v);
      v = v + block[b];
      std::memcpy(y + 8 * b, &v, sizeof v);
    }
  }
  void store(float* y) const {
    for (int64_t b = 0; b < kBlocks; ++b) std::memcpy(y + 8 * b, &block[b], sizeof(Lanes8));
  }
};

// Rows of this width are summed in registers: float, F a multiple of 8 up to 32 (8 registers of
// eight floats at most, beside the other operands), E = 4 (one HeadLanes).
template <typename T, int64_t kF, int64_t kE>
constexpr bool kRowsInRegisters =
    std::is_same_v<T, float>&& kF > 0 && kF % 8 == 0 && kF <= 32 && kE == 4;

// y += a x over n values. The rows never overlap; __restrict says so, which lets the compiler
// vectorise (without it every store may alias the next load).
template <int64_t kN = 0, typename T>
inline void add_scaled(T a, const T* __restrict x, T* __restrict y, int64_t n) {
  if (kN > 0) n = kN;
  for (int64_t i = 0; i < n; ++i) y[i] += a * x[i];
}

// y += a x + b z over n values (the sum a x + b z first, as one expression).
template <int64_t kN = 0, typename T>
inline void add_scaled_pair(T a, const T* __restrict x, T b, const T* __restrict z, T* __restrict y,
                            int64_t n) {
  if (kN > 0) n = kN;
  for (int64_t i = 0; i < n; ++i) y[i] += a * x[i] + b * z[i];
}

// The indices of r's real slots, in increasing order, written without a branch per slot; the loops
// below then run over real slots only. With masks of unpredictable pattern (bench models' random
// ones at density 0.7) a test per slot in every loop mispredicted on about one slot in three.
// Returns their number.
inline int64_t real_slots(const bool* mask, int64_t K, int64_t* slots) {
  int64_t n = 0;
  for (int64_t k = 0; k < K; ++k) {
    slots[n] = k;
    n += mask[k] ? 1 : 0;
  }
  return n;
}

// At a group's first receiver: asks for the next group's rows (one contiguous block of V·F
// values), whose first reads were otherwise a cache miss each while this group is worked on.
template <typename T>
inline void prefetch_next_group(const SlotRows<T>& rows, int64_t r, int64_t F, int64_t end) {
  if (r % rows.N != 0 || r + rows.N >= end) return;
  const char* next = reinterpret_cast<const char*>(rows.group(r + rows.N, F));
  for (int64_t b = 0, n = rows.V * F * static_cast<int64_t>(sizeof(T)); b < n; b += 64) {
    __builtin_prefetch(next + b);
  }
}

template <typename T, int64_t kF, int64_t kE>
void attend_rows(const T* q, const SlotRows<T>& rows, const T* e, const bool* mask, T* alpha,
                 T* pooled, const Sizes& s, bool rows_in_registers, int64_t begin, int64_t end) {
  const int64_t H = s.H, K = s.K, F = kF > 0 ? kF : s.F, E = kE > 0 ? kE : s.E, C = F + E + 1;
  std::vector<int64_t> slots(K);
  std::vector<const T*> x(K);
  std::vector<T> weight(K);
  for (int64_t r = begin; r < end; ++r) {
    const T* group = rows.group(r, F);
    prefetch_next_group(rows, r, F, end);
    const int64_t* sender = rows.senders + r * K;
    const T* er = e + r * K * E;
    const int64_t n = real_slots(mask + r * K, K, slots.data());
    for (int64_t j = 0; j < n; ++j) x[j] = group + sender[slots[j]] * F;
    std::fill(alpha + r * H * K, alpha + (r + 1) * H * K, T(0));
    std::fill(pooled + r * H * C, pooled + (r + 1) * H * C, T(0));
    if (n == 0) continue;
    for (int64_t h = 0; h < H; ++h) {
      const T* qh = q + (r * H + h) * F;
      T* ah = alpha + (r * H + h) * K;
      T* ph = pooled + (r * H + h) * C;
      T top = -std::numeric_limits<T>::infinity();
      for (int64_t j = 0; j < n; ++j) {
        weight[j] = dot<kF>(qh, x[j], F);
        top = std::max(top, weight[j]);
      }
      T sum = T(0);
      for (int64_t j = 0; j < n; ++j) {
        weight[j] = std::exp(weight[j] - top);
        sum += weight[j];
      }
      if constexpr (kRowsInRegisters<T, kF, kE>) {
        if (rows_in_registers) {
          RegisterRow<kF> sum_x;
          HeadLanes sum_e = {};
          float sum_one = 0.0f;
          for (int64_t j = 0; j < n; ++j) {
            const int64_t k = slots[j];
            const float a = weight[j] / sum;
            ah[k] = a;
            sum_x.add_scaled(a, x[j]);
            HeadLanes ek;
            std::memcpy(&ek, er + k * E, sizeof ek);
            sum_e = sum_e + a * ek;
            sum_one += a;
          }
          sum_x.store(ph);
          std::memcpy(ph + F, &sum_e, sizeof sum_e);
          ph[F + E] = sum_one;
          continue;
        }
      }
      for (int64_t j = 0; j < n; ++j) {
        const int64_t k = slots[j];
        const T a = weight[j] / sum;
        ah[k] = a;
        const T* ek = er + k * E;
        add_scaled<kF>(a, x[j], ph, F);
        add_scaled<kE>(a, ek, ph + F, E);
        ph[F + E] += a;
      }
    }
  }
}

// With g = ∂L/∂pooled: ∂L/∂α_k = <g, [x_k | e_k | 1]>; the softmax takes it to
// ∂L/∂logit_k = α_k (∂L/∂α_k − Σ_j α_j ∂L/∂α_j); then ∂L/∂q_h = Σ_k ∂L/∂logit_k x_k,
// ∂L/∂x_k = Σ_h (α_{h,k} g_h[0:F] + ∂L/∂logit_{h,k} q_h), ∂L/∂e_k = Σ_h α_{h,k} g_h[F:F+E].
// Each slot's ∂L/∂x_k is summed over the heads in a scratch row and then added to its table row's
// gradient, receivers and slots in increasing order: the sums of gathering the rows first and
// adding the copy's gradient back row by row, in the same order, so the same bits. The receivers
// [begin, end) are whole groups; the kernel zeroes their groups' rows of grad_table.
template <typename T, int64_t kF, int64_t kE>
void attend_rows_backward(const T* grad, const T* q, const SlotRows<T>& rows, const T* e,
                          const bool* mask, const T* alpha, T* grad_q, T* grad_table, T* grad_e,
                          const Sizes& s, bool rows_in_registers, int64_t begin, int64_t end) {
  const int64_t H = s.H, K = s.K, F = kF > 0 ? kF : s.F, E = kE > 0 ? kE : s.E, C = F + E + 1;
  std::vector<int64_t> slots(K);
  std::vector<const T*> x(K);
  std::vector<T> grad_logit(K), gx(K * F), grad_logit_heads(H * K);
  for (int64_t r = begin; r < end; ++r) {
    const T* group = rows.group(r, F);
    prefetch_next_group(rows, r, F, end);
    T* grad_group = grad_table + (r / rows.N) * rows.V * F;
    // Zeroed at the group's first receiver, so that its rows are in cache for the sums below.
    if (r % rows.N == 0) std::fill(grad_group, grad_group + rows.V * F, T(0));
    const int64_t* sender = rows.senders + r * K;
    const T* er = e + r * K * E;
    const int64_t n = real_slots(mask + r * K, K, slots.data());
    for (int64_t j = 0; j < n; ++j) x[j] = group + sender[slots[j]] * F;
    const bool in_registers = kRowsInRegisters<T, kF, kE> && rows_in_registers;
    if (!in_registers) std::fill(gx.begin(), gx.begin() + n * F, T(0));
    T* ger = grad_e ? grad_e + r * K * E : nullptr;
    if (ger) std::fill(ger, ger + K * E, T(0));
    for (int64_t h = 0; h < H; ++h) {
      const T* gh = grad + (r * H + h) * C;
      const T* qh = q + (r * H + h) * F;
      const T* ah = alpha + (r * H + h) * K;
      T* gqh = grad_q + (r * H + h) * F;
      std::fill(gqh, gqh + F, T(0));
      T weighted = T(0);
      for (int64_t j = 0; j < n; ++j) {
        const int64_t k = slots[j];
        const T g_alpha = dot<kF>(gh, x[j], F) + dot<kE>(gh + F, er + k * E, E) + gh[F + E];
        grad_logit[j] = g_alpha;
        weighted += ah[k] * g_alpha;
      }
      if constexpr (kRowsInRegisters<T, kF, kE>) {
        if (rows_in_registers) {
          // Each slot's ∂L/∂x is summed over the heads after this loop (gl kept per head).
          RegisterRow<kF> sum_q;
          for (int64_t j = 0; j < n; ++j) {
            const int64_t k = slots[j];
            const float a = ah[k];
            const float gl = a * (grad_logit[j] - weighted);
            grad_logit_heads[h * K + j] = gl;
            sum_q.add_scaled(gl, x[j]);
            if (ger) add_scaled<kE>(a, gh + F, ger + k * E, E);
          }
          sum_q.store(gqh);
          continue;
        }
      }
      for (int64_t j = 0; j < n; ++j) {
        const int64_t k = slots[j];
        const T a = ah[k];
        const T gl = a * (grad_logit[j] - weighted);
        add_scaled<kF>(gl, x[j], gqh, F);
        add_scaled_pair<kF>(a, gh, gl, qh, gx.data() + j * F, F);
        if (ger) add_scaled<kE>(a, gh + F, ger + k * E, E);
      }
    }
    if constexpr (kRowsInRegisters<T, kF, kE>) {
      if (rows_in_registers) {
        // Slot by slot, ∂L/∂x_k = Σ_h (α_{h,k} g_h[0:F] + ∂L/∂logit_{h,k} q_h) in registers, heads
        // in order (the sums of the scratch rows below), added to its table row's gradient.
        for (int64_t j = 0; j < n; ++j) {
          const int64_t k = slots[j];
          RegisterRow<kF> sum_x;
          for (int64_t h = 0; h < H; ++h) {
            sum_x.add_scaled_pair(alpha[(r * H + h) * K + k], grad + (r * H + h) * C,
                                  grad_logit_heads[h * K + j], q + (r * H + h) * F);
          }
          sum_x.add_to(grad_group + sender[k] * F);
        }
        continue;
      }
    }
    // A masked slot's gradient is 0, and adding +0 to a sum that started at +0 leaves its bits.
    for (int64_t j = 0; j < n; ++j) {
      T* dst = grad_group + sender[slots[j]] * F;
      const T* src = gx.data() + j * F;
      for (int64_t f = 0; f < F; ++f) dst[f] += src[f];
    }
  }
}

// Calls fn(kF, kE) with the row widths as compile-time constants (std::integral_constant) where
// they are the common ones (F = 7, the Lidar and MPE node features, or 32, the GNN's message
// width; E = 4), so that the loops over a row unroll; any other width passes 0, 0 and the kernel
// reads the widths at run time.
template <typename Fn>
void with_row_widths(const Sizes& s, Fn&& fn) {
  using std::integral_constant;
  if (s.E == 4 && s.F == 7)
    return fn(integral_constant<int64_t, 7>{}, integral_constant<int64_t, 4>{});
  if (s.E == 4 && s.F == 32)
    return fn(integral_constant<int64_t, 32>{}, integral_constant<int64_t, 4>{});
  fn(integral_constant<int64_t, 0>{}, integral_constant<int64_t, 0>{});
}

// Rows of F = 7 node features and E = 4 edge features (the first layer of the Lidar and MPE
// networks), float, H <= 4 heads: attend_rows with the heads in the lanes of one vector. A 7-wide
// dot is one running sum (below dot's 8-wide block), so three heads' dots were three serial
// chains of scalar products per slot; here one chain of vector products. Per head and slot the
// same operations in the same order as attend_rows, so the same bits: the logit as dot<7> (the
// running sum from +0, added to the empty blocks' +0), the softmax's max, exp, sum and division,
// and the pooled row's sums over the slots in increasing order (its last column adds α·1 = α).
constexpr int64_t kLaneF = 7, kLaneE = 4, kLaneC = kLaneF + kLaneE + 1, kMaxLaneHeads = 4;

inline bool fits_heads_in_lanes(const Sizes& s) {
  return s.F == kLaneF && s.E == kLaneE && s.H >= 1 && s.H <= kMaxLaneHeads;
}

// HeadLanes{lane(0), .., lane(H − 1), 0, ..}, built in registers: writing the lanes one by one
// into a vector in memory and then reading it whole stalls the read until the writes are done
// (a store-forwarding stall per slot: perf annotate put 13% of the forward's samples there).
template <typename Fn>
inline HeadLanes head_lanes(int64_t H, Fn&& lane) {
  return HeadLanes{lane(0), H > 1 ? lane(1) : 0.0f, H > 2 ? lane(2) : 0.0f, H > 3 ? lane(3) : 0.0f};
}

inline void attend_rows_heads_in_lanes(const ForwardArrays<float>& a, const Sizes& s, int64_t begin,
                                       int64_t end) {
  constexpr int64_t F = kLaneF, E = kLaneE, C = kLaneC;
  const int64_t H = s.H, K = s.K;
  std::vector<int64_t> slots(K);
  std::vector<const float*> x(K);
  std::vector<HeadLanes> weight(K);
  const HeadLanes zero = {};
  const HeadLanes empty_blocks = (zero + zero) + (zero + zero);  // dot's block sums when F < 8
  for (int64_t r = begin; r < end; ++r) {
    const float* group = a.rows.group(r, F);
    prefetch_next_group(a.rows, r, F, end);
    const int64_t* sender = a.rows.senders + r * K;
    const float* er = a.edges + r * K * E;
    const int64_t n = real_slots(a.mask + r * K, K, slots.data());
    for (int64_t j = 0; j < n; ++j) x[j] = group + sender[slots[j]] * F;
    float* alpha = a.alpha + r * H * K;
    float* pooled = a.pooled + r * H * C;
    std::fill(alpha, alpha + H * K, 0.0f);
    if (n == 0) {
      std::fill(pooled, pooled + H * C, 0.0f);
      continue;
    }
    HeadLanes q[F];  // q[f][h] = queries[r,h,f]; lanes past H are 0
    for (int64_t f = 0; f < F; ++f) {
      q[f] = head_lanes(H, [&](int64_t h) { return a.queries[(r * H + h) * F + f]; });
    }
    HeadLanes top = zero - std::numeric_limits<float>::infinity();
    for (int64_t j = 0; j < n; ++j) {
      HeadLanes run = zero;
      for (int64_t f = 0; f < F; ++f) run = run + q[f] * x[j][f];
      weight[j] = empty_blocks + run;
      top = top < weight[j] ? weight[j] : top;  // std::max(top, w)
    }
    HeadLanes sum = zero;
    for (int64_t j = 0; j < n; ++j) {
      const HeadLanes shifted = weight[j] - top;
      weight[j] = head_lanes(H, [&](int64_t h) { return std::exp(shifted[h]); });
      sum = sum + weight[j];
    }
    Lanes8 low[kMaxLaneHeads] = {};      // pooled[r,h,0:8]
    HeadLanes high[kMaxLaneHeads] = {};  // pooled[r,h,8:12]
    for (int64_t j = 0; j < n; ++j) {
      const int64_t k = slots[j];
      const HeadLanes alpha_j = weight[j] / sum;
      for (int64_t h = 0; h < H; ++h) alpha[h * K + k] = alpha_j[h];
      const float* xj = x[j];
      const float* ek = er + k * E;
      const Lanes8 row_low = {xj[0], xj[1], xj[2], xj[3], xj[4], xj[5], xj[6], ek[0]};
      const HeadLanes row_high = {ek[1], ek[2], ek[3], 1.0f};
      for (int64_t h = 0; h < H; ++h) {
        low[h] = low[h] + alpha_j[h] * row_low;
        high[h] = high[h] + alpha_j[h] * row_high;
      }
    }
    for (int64_t h = 0; h < H; ++h) {
      for (int64_t c = 0; c < 8; ++c) pooled[h * C + c] = low[h][c];
      for (int64_t c = 0; c < 4; ++c) pooled[h * C + 8 + c] = high[h][c];
    }
  }
}

// attend_rows_backward for the rows attend_rows_heads_in_lanes takes, heads in lanes where the
// sums run over slots (∂L/∂α, the softmax's weighted sum, ∂L/∂q) and row features in lanes where
// they run over heads (each slot's ∂L/∂x and ∂L/∂e): per element the same operations in the same
// order as attend_rows_backward, so the same bits.
inline void attend_rows_backward_heads_in_lanes(const BackwardArrays<float>& a, const Sizes& s,
                                                int64_t begin, int64_t end) {
  constexpr int64_t F = kLaneF, E = kLaneE, C = kLaneC;
  const int64_t H = s.H, K = s.K, N = a.rows.N, V = a.rows.V;
  std::vector<int64_t> slots(K);
  std::vector<const float*> x(K);
  std::vector<HeadLanes> grad_logit(K), alpha_at(K);
  const HeadLanes zero = {};
  const HeadLanes empty_blocks = (zero + zero) + (zero + zero);
  for (int64_t r = begin; r < end; ++r) {
    const float* group = a.rows.group(r, F);
    prefetch_next_group(a.rows, r, F, end);
    float* grad_group = a.grad_table + (r / N) * V * F;
    if (r % N == 0) std::fill(grad_group, grad_group + V * F, 0.0f);
    const int64_t* sender = a.rows.senders + r * K;
    const float* er = a.edges + r * K * E;
    const int64_t n = real_slots(a.mask + r * K, K, slots.data());
    for (int64_t j = 0; j < n; ++j) x[j] = group + sender[slots[j]] * F;
    float* ger = a.grad_edges ? a.grad_edges + r * K * E : nullptr;
    if (ger) std::fill(ger, ger + K * E, 0.0f);
    const float* grad = a.grad + r * H * C;
    const float* queries = a.queries + r * H * F;
    HeadLanes g[C];                        // g[c][h] = grad[r,h,c]
    Lanes8 grad_x[kMaxLaneHeads] = {};     // grad[r,h,0:8] (lane 7, an edge column, unused)
    HeadLanes grad_e[kMaxLaneHeads] = {};  // grad[r,h,7:11]
    Lanes8 query[kMaxLaneHeads] = {};      // queries[r,h,0:7] (lane 7: 0)
    for (int64_t c = 0; c < C; ++c) {
      g[c] = head_lanes(H, [&](int64_t h) { return grad[h * C + c]; });
    }
    for (int64_t h = 0; h < H; ++h) {
      std::memcpy(&grad_x[h], grad + h * C, sizeof(Lanes8));
      std::memcpy(&grad_e[h], grad + h * C + F, sizeof(HeadLanes));
      const float* qh = queries + h * F;  // 7 floats: the 8th lane stays 0
      query[h] = Lanes8{qh[0], qh[1], qh[2], qh[3], qh[4], qh[5], qh[6], 0.0f};
    }
    HeadLanes weighted = zero;
    for (int64_t j = 0; j < n; ++j) {
      const int64_t k = slots[j];
      alpha_at[j] = head_lanes(H, [&](int64_t h) { return a.alpha[(r * H + h) * K + k]; });
      const float* ek = er + k * E;
      HeadLanes run_x = zero, run_e = zero;
      for (int64_t f = 0; f < F; ++f) run_x = run_x + g[f] * x[j][f];
      for (int64_t i = 0; i < E; ++i) run_e = run_e + g[F + i] * ek[i];
      const HeadLanes g_alpha = ((empty_blocks + run_x) + (empty_blocks + run_e)) + g[F + E];
      grad_logit[j] = g_alpha;
      weighted = weighted + alpha_at[j] * g_alpha;
    }
    HeadLanes gq[F];
    for (int64_t f = 0; f < F; ++f) gq[f] = zero;
    for (int64_t j = 0; j < n; ++j) {
      const HeadLanes alpha_j = alpha_at[j];
      const HeadLanes gl = alpha_j * (grad_logit[j] - weighted);
      for (int64_t f = 0; f < F; ++f) gq[f] = gq[f] + gl * x[j][f];
      Lanes8 gx = {};
      for (int64_t h = 0; h < H; ++h) gx = gx + (alpha_j[h] * grad_x[h] + gl[h] * query[h]);
      float* dst = grad_group + sender[slots[j]] * F;
      for (int64_t f = 0; f < F; ++f) dst[f] += gx[f];
      if (ger) {
        float* gek = ger + slots[j] * E;
        HeadLanes sum_e = {gek[0], gek[1], gek[2], gek[3]};
        for (int64_t h = 0; h < H; ++h) sum_e = sum_e + alpha_j[h] * grad_e[h];
        for (int64_t i = 0; i < E; ++i) gek[i] = sum_e[i];
      }
    }
    float* grad_q = a.grad_queries + r * H * F;
    for (int64_t h = 0; h < H; ++h) {
      for (int64_t f = 0; f < F; ++f) grad_q[h * F + f] = gq[f][h];
    }
  }
}

template <typename T>
void forward_rows(const ForwardArrays<T>& a, const Sizes& s, const LoopChoice& c, int64_t begin,
                  int64_t end) {
  if constexpr (std::is_same_v<T, float>) {
    if (c.heads_in_lanes && fits_heads_in_lanes(s)) {
      return attend_rows_heads_in_lanes(a, s, begin, end);
    }
  }
  with_row_widths(s, [&](auto kF, auto kE) {
    attend_rows<T, decltype(kF)::value, decltype(kE)::value>(
        a.queries, a.rows, a.edges, a.mask, a.alpha, a.pooled, s, c.rows_in_registers, begin, end);
  });
}

template <typename T>
void backward_rows(const BackwardArrays<T>& a, const Sizes& s, const LoopChoice& c, int64_t begin,
                   int64_t end) {
  if constexpr (std::is_same_v<T, float>) {
    if (c.heads_in_lanes && fits_heads_in_lanes(s)) {
      return attend_rows_backward_heads_in_lanes(a, s, begin, end);
    }
  }
  with_row_widths(s, [&](auto kF, auto kE) {
    attend_rows_backward<T, decltype(kF)::value, decltype(kE)::value>(
        a.grad, a.queries, a.rows, a.edges, a.mask, a.alpha, a.grad_queries, a.grad_table,
        a.grad_edges, s, c.rows_in_registers, begin, end);
  });
}

void forward(const ForwardArrays<float>& a, const Sizes& s, const LoopChoice& c, int64_t begin,
             int64_t end) {
  forward_rows(a, s, c, begin, end);
}
void forward(const ForwardArrays<double>& a, const Sizes& s, const LoopChoice& c, int64_t begin,
             int64_t end) {
  forward_rows(a, s, c, begin, end);
}
void backward(const BackwardArrays<float>& a, const Sizes& s, const LoopChoice& c, int64_t begin,
              int64_t end) {
  backward_rows(a, s, c, begin, end);
}
void backward(const BackwardArrays<double>& a, const Sizes& s, const LoopChoice& c, int64_t begin,
              int64_t end) {
  backward_rows(a, s, c, begin, end);
}

}  // namespace smarl::models::slot_loops::SMARL_SLOT_LOOPS_ISA
