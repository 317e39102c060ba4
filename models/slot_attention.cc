#include "models/slot_attention.h"

#include <algorithm>
#include <cmath>
#include <type_traits>
#include <vector>

#include <ATen/Parallel.h>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "core/errors.h"
#include "models/masked_softmax.h"

namespace smarl::models {

namespace {

using torch::autograd::AutogradContext;
using torch::autograd::variable_list;

// Receivers per task when LibTorch runs the loop on several threads.
constexpr int64_t kGrain = 128;

struct Sizes {
  int64_t H, K, F, E;
  int64_t C() const { return F + E + 1; }
};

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

#if defined(__SSE2__)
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

// Where receiver r's slot rows lie: x_{r,k} = table[(r / N)·V + senders[r·K + k]], each row F
// wide. The receivers of one group (N of them, e.g. one graph's agents) read only their group's V
// rows, so groups never share a row.
template <typename T>
struct SlotRows {
  const T* table;
  const int64_t* senders;  // [R,K], local to the group: in [0, V)
  int64_t N, V;
  const T* group(int64_t r, int64_t F) const { return table + (r / N) * V * F; }
  // At a group's first receiver: asks for the next group's rows (one contiguous block of V·F
  // values), whose first reads were otherwise a cache miss each while this group is worked on.
  void prefetch_next(int64_t r, int64_t F, int64_t end) const {
    if (r % N != 0 || r + N >= end) return;
    const char* next = reinterpret_cast<const char*>(group(r + N, F));
    for (int64_t b = 0, n = V * F * static_cast<int64_t>(sizeof(T)); b < n; b += 64) {
      __builtin_prefetch(next + b);
    }
  }
};

template <typename T, int64_t kF, int64_t kE>
void attend_rows(const T* q, const SlotRows<T>& rows, const T* e, const bool* mask, T* alpha,
                 T* pooled, const Sizes& s, int64_t begin, int64_t end) {
  const int64_t H = s.H, K = s.K, F = kF > 0 ? kF : s.F, E = kE > 0 ? kE : s.E, C = F + E + 1;
  std::vector<int64_t> slots(K);
  std::vector<const T*> x(K);
  std::vector<T> weight(K);
  for (int64_t r = begin; r < end; ++r) {
    const T* group = rows.group(r, F);
    rows.prefetch_next(r, F, end);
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
                          const Sizes& s, int64_t begin, int64_t end) {
  const int64_t H = s.H, K = s.K, F = kF > 0 ? kF : s.F, E = kE > 0 ? kE : s.E, C = F + E + 1;
  std::vector<int64_t> slots(K);
  std::vector<const T*> x(K);
  std::vector<T> grad_logit(K), gx(K * F);
  for (int64_t r = begin; r < end; ++r) {
    const T* group = rows.group(r, F);
    rows.prefetch_next(r, F, end);
    T* grad_group = grad_table + (r / rows.N) * rows.V * F;
    // Zeroed at the group's first receiver, so that its rows are in cache for the sums below.
    if (r % rows.N == 0) std::fill(grad_group, grad_group + rows.V * F, T(0));
    const int64_t* sender = rows.senders + r * K;
    const T* er = e + r * K * E;
    const int64_t n = real_slots(mask + r * K, K, slots.data());
    for (int64_t j = 0; j < n; ++j) x[j] = group + sender[slots[j]] * F;
    std::fill(gx.begin(), gx.begin() + n * F, T(0));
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
      for (int64_t j = 0; j < n; ++j) {
        const int64_t k = slots[j];
        const T a = ah[k];
        const T gl = a * (grad_logit[j] - weighted);
        add_scaled<kF>(gl, x[j], gqh, F);
        add_scaled_pair<kF>(a, gh, gl, qh, gx.data() + j * F, F);
        if (ger) add_scaled<kE>(a, gh + F, ger + k * E, E);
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

// Groups per task when LibTorch runs the loop on several threads (about kGrain receivers).
int64_t group_grain(int64_t N) { return std::max<int64_t>(1, kGrain / std::max<int64_t>(N, 1)); }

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
    const Sizes s{q.size(1), idx.size(1), x.size(2), e.size(2)};
    const int64_t R = q.size(0), G = R / N;
    auto pooled = torch::empty({R, s.H, s.C()}, q.options());
    auto alpha = torch::empty({R, s.H, s.K}, q.options());
    AT_DISPATCH_FLOATING_TYPES(q.scalar_type(), "slot_attention", [&] {
      const SlotRows<scalar_t> rows{x.data_ptr<scalar_t>(), idx.data_ptr<int64_t>(), N, V};
      const scalar_t *qp = q.data_ptr<scalar_t>(), *ep = e.data_ptr<scalar_t>();
      const bool* mp = m.data_ptr<bool>();
      scalar_t *ap = alpha.data_ptr<scalar_t>(), *pp = pooled.data_ptr<scalar_t>();
      at::parallel_for(0, G, group_grain(N), [&](int64_t begin, int64_t end) {
        with_row_widths(s, [&](auto kF, auto kE) {
          attend_rows<scalar_t, decltype(kF)::value, decltype(kE)::value>(qp, rows, ep, mp, ap, pp,
                                                                          s, begin * N, end * N);
        });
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
    const Sizes s{q.size(1), idx.size(1), x.size(2), e.size(2)};
    const int64_t R = q.size(0), G = R / N;
    auto grad_q = torch::empty_like(q), grad_table = torch::empty_like(x);
    const bool want_e = ctx->needs_input_grad(3);
    auto grad_e = want_e ? torch::empty_like(e) : torch::Tensor();
    AT_DISPATCH_FLOATING_TYPES(q.scalar_type(), "slot_attention_backward", [&] {
      const SlotRows<scalar_t> rows{x.data_ptr<scalar_t>(), idx.data_ptr<int64_t>(), N, V};
      const scalar_t *gp = grad.data_ptr<scalar_t>(), *qp = q.data_ptr<scalar_t>(),
                     *ep = e.data_ptr<scalar_t>(), *ap = alpha.data_ptr<scalar_t>();
      const bool* mp = m.data_ptr<bool>();
      scalar_t *gqp = grad_q.data_ptr<scalar_t>(), *gtp = grad_table.data_ptr<scalar_t>();
      scalar_t* gep = want_e ? grad_e.data_ptr<scalar_t>() : nullptr;
      // Whole groups per task: a group's table rows are written by its own receivers only.
      at::parallel_for(0, G, group_grain(N), [&](int64_t begin, int64_t end) {
        with_row_widths(s, [&](auto kF, auto kE) {
          attend_rows_backward<scalar_t, decltype(kF)::value, decltype(kE)::value>(
              gp, qp, rows, ep, mp, ap, gqp, gtp, gep, s, begin * N, end * N);
        });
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
