#include "models/slot_attention.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include <ATen/Parallel.h>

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

// <a, b> over n values with eight partial sums, so that the compiler keeps them in vector
// registers (a single running sum is one long chain of dependent additions).
template <typename T>
inline T dot(const T* a, const T* b, int64_t n) {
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

template <typename T>
void attend_rows(const T* q, const T* x, const T* e, const bool* mask, T* alpha, T* pooled,
                 const Sizes& s, int64_t begin, int64_t end) {
  const int64_t H = s.H, K = s.K, F = s.F, E = s.E, C = s.C();
  for (int64_t r = begin; r < end; ++r) {
    const T* xr = x + r * K * F;
    const T* er = e + r * K * E;
    const bool* mr = mask + r * K;
    for (int64_t h = 0; h < H; ++h) {
      const T* qh = q + (r * H + h) * F;
      T* ah = alpha + (r * H + h) * K;
      T* ph = pooled + (r * H + h) * C;
      std::fill(ph, ph + C, T(0));
      bool any = false;
      T top = -std::numeric_limits<T>::infinity();
      for (int64_t k = 0; k < K; ++k) {
        ah[k] = T(0);
        if (!mr[k]) continue;
        const T logit = dot(qh, xr + k * F, F);
        ah[k] = logit;
        top = any ? std::max(top, logit) : logit;
        any = true;
      }
      if (!any) continue;
      T sum = T(0);
      for (int64_t k = 0; k < K; ++k) {
        if (!mr[k]) continue;
        ah[k] = std::exp(ah[k] - top);
        sum += ah[k];
      }
      for (int64_t k = 0; k < K; ++k) {
        if (!mr[k]) continue;
        const T a = ah[k] / sum;
        ah[k] = a;
        const T* xk = xr + k * F;
        const T* ek = er + k * E;
        for (int64_t f = 0; f < F; ++f) ph[f] += a * xk[f];
        for (int64_t j = 0; j < E; ++j) ph[F + j] += a * ek[j];
        ph[F + E] += a;
      }
    }
  }
}

// With g = ∂L/∂pooled: ∂L/∂α_k = <g, [x_k | e_k | 1]>; the softmax takes it to
// ∂L/∂logit_k = α_k (∂L/∂α_k − Σ_j α_j ∂L/∂α_j); then ∂L/∂q_h = Σ_k ∂L/∂logit_k x_k,
// ∂L/∂x_k = Σ_h (α_{h,k} g_h[0:F] + ∂L/∂logit_{h,k} q_h), ∂L/∂e_k = Σ_h α_{h,k} g_h[F:F+E].
template <typename T>
void attend_rows_backward(const T* grad, const T* q, const T* x, const T* e, const bool* mask,
                          const T* alpha, T* grad_q, T* grad_x, T* grad_e, const Sizes& s,
                          int64_t begin, int64_t end) {
  const int64_t H = s.H, K = s.K, F = s.F, E = s.E, C = s.C();
  std::vector<T> grad_logit(K);
  for (int64_t r = begin; r < end; ++r) {
    const T* xr = x + r * K * F;
    const T* er = e + r * K * E;
    const bool* mr = mask + r * K;
    T* gxr = grad_x + r * K * F;
    std::fill(gxr, gxr + K * F, T(0));
    T* ger = grad_e ? grad_e + r * K * E : nullptr;
    if (ger) std::fill(ger, ger + K * E, T(0));
    for (int64_t h = 0; h < H; ++h) {
      const T* gh = grad + (r * H + h) * C;
      const T* qh = q + (r * H + h) * F;
      const T* ah = alpha + (r * H + h) * K;
      T* gqh = grad_q + (r * H + h) * F;
      std::fill(gqh, gqh + F, T(0));
      T weighted = T(0);
      for (int64_t k = 0; k < K; ++k) {
        grad_logit[k] = T(0);
        if (!mr[k]) continue;
        const T* xk = xr + k * F;
        const T* ek = er + k * E;
        const T g_alpha = dot(gh, xk, F) + dot(gh + F, ek, E) + gh[F + E];
        grad_logit[k] = g_alpha;
        weighted += ah[k] * g_alpha;
      }
      for (int64_t k = 0; k < K; ++k) {
        if (!mr[k]) continue;
        const T a = ah[k];
        const T gl = a * (grad_logit[k] - weighted);
        const T* xk = xr + k * F;
        T* gxk = gxr + k * F;
        for (int64_t f = 0; f < F; ++f) {
          gqh[f] += gl * xk[f];
          gxk[f] += a * gh[f] + gl * qh[f];
        }
        if (ger) {
          T* gek = ger + k * E;
          for (int64_t j = 0; j < E; ++j) gek[j] += a * gh[F + j];
        }
      }
    }
  }
}

Sizes sizes_of(const torch::Tensor& q, const torch::Tensor& x, const torch::Tensor& e) {
  return {q.size(1), x.size(1), x.size(2), e.size(2)};
}

class SlotAttentionFunction : public torch::autograd::Function<SlotAttentionFunction> {
 public:
  static variable_list forward(AutogradContext* ctx, const torch::Tensor& queries,
                               const torch::Tensor& slots, const torch::Tensor& edges,
                               const torch::Tensor& mask) {
    const auto q = queries.contiguous(), x = slots.contiguous(), e = edges.contiguous();
    const auto m = mask.contiguous();
    const Sizes s = sizes_of(q, x, e);
    const int64_t R = q.size(0);
    auto pooled = torch::empty({R, s.H, s.C()}, q.options());
    auto alpha = torch::empty({R, s.H, s.K}, q.options());
    AT_DISPATCH_FLOATING_TYPES(q.scalar_type(), "slot_attention", [&] {
      const scalar_t *qp = q.data_ptr<scalar_t>(), *xp = x.data_ptr<scalar_t>(),
                     *ep = e.data_ptr<scalar_t>();
      const bool* mp = m.data_ptr<bool>();
      scalar_t *ap = alpha.data_ptr<scalar_t>(), *pp = pooled.data_ptr<scalar_t>();
      at::parallel_for(0, R, kGrain, [&](int64_t begin, int64_t end) {
        attend_rows(qp, xp, ep, mp, ap, pp, s, begin, end);
      });
    });
    ctx->save_for_backward({q, x, e, m, alpha});
    ctx->mark_non_differentiable({alpha});
    return {pooled, alpha};
  }

  static variable_list backward(AutogradContext* ctx, variable_list grads) {
    const auto saved = ctx->get_saved_variables();
    const auto &q = saved[0], &x = saved[1], &e = saved[2], &m = saved[3], &alpha = saved[4];
    if (!grads[0].defined()) return {torch::Tensor(), torch::Tensor(), torch::Tensor(), {}};
    const auto grad = grads[0].contiguous();
    const Sizes s = sizes_of(q, x, e);
    const int64_t R = q.size(0);
    auto grad_q = torch::empty_like(q), grad_x = torch::empty_like(x);
    const bool want_e = ctx->needs_input_grad(2);
    auto grad_e = want_e ? torch::empty_like(e) : torch::Tensor();
    AT_DISPATCH_FLOATING_TYPES(q.scalar_type(), "slot_attention_backward", [&] {
      const scalar_t *gp = grad.data_ptr<scalar_t>(), *qp = q.data_ptr<scalar_t>(),
                     *xp = x.data_ptr<scalar_t>(), *ep = e.data_ptr<scalar_t>(),
                     *ap = alpha.data_ptr<scalar_t>();
      const bool* mp = m.data_ptr<bool>();
      scalar_t *gqp = grad_q.data_ptr<scalar_t>(), *gxp = grad_x.data_ptr<scalar_t>();
      scalar_t* gep = want_e ? grad_e.data_ptr<scalar_t>() : nullptr;
      at::parallel_for(0, R, kGrain, [&](int64_t begin, int64_t end) {
        attend_rows_backward(gp, qp, xp, ep, mp, ap, gqp, gxp, gep, s, begin, end);
      });
    });
    return {grad_q, grad_x, grad_e, torch::Tensor()};
  }
};

}  // namespace

SlotAttention slot_attention_unfused(const torch::Tensor& queries, const torch::Tensor& slots,
                                     const torch::Tensor& edges, const torch::Tensor& mask) {
  const auto logits = torch::bmm(queries, slots.transpose(1, 2));  // [R,H,K]
  const auto alpha = masked_softmax(logits, mask.unsqueeze(1), 2);
  const auto values = torch::cat({slots, edges, torch::ones_like(slots.narrow(2, 0, 1))}, 2);
  return {torch::bmm(alpha, values), alpha.detach()};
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
  // Off the CPU, batched products are one kernel launch: the fused loop is a CPU kernel.
  if (!queries.device().is_cpu()) return slot_attention_unfused(queries, slots, edges, mask);
  const auto outputs = SlotAttentionFunction::apply(queries, slots, edges, mask);
  return {outputs[0], outputs[1]};
}

}  // namespace smarl::models
