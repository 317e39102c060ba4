#include "algos/ppo_loss.h"

#include "core/errors.h"

namespace smarl::algos {

PpoLoss ppo_policy_loss(const torch::Tensor& log_pi_new, const torch::Tensor& log_pi_old,
                        const torch::Tensor& advantage, const torch::Tensor& entropy,
                        const PpoLossConfig& config) {
  SMARL_CHECK(log_pi_new.sizes() == log_pi_old.sizes() && log_pi_new.sizes() == advantage.sizes() &&
                  log_pi_new.sizes() == entropy.sizes(),
              "PPO inputs must share a shape: new " << log_pi_new.sizes() << ", old "
                                                    << log_pi_old.sizes() << ", advantage "
                                                    << advantage.sizes() << ", entropy "
                                                    << entropy.sizes());
  const auto old = log_pi_old.detach();
  const auto adv = advantage.detach();
  const auto ratio = torch::exp(log_pi_new - old);
  const auto unclipped = -ratio * adv;
  const auto clipped = -torch::clamp(ratio, 1.0 - config.clip_eps, 1.0 + config.clip_eps) * adv;
  const auto surrogate = torch::maximum(unclipped, clipped).mean();
  const auto mean_entropy = entropy.mean();
  PpoLoss out;
  out.loss = surrogate - config.entropy_coef * mean_entropy;
  torch::NoGradGuard no_grad;
  out.policy_loss = surrogate.item<double>();
  out.clip_frac = clipped.gt(unclipped).to(torch::kFloat64).mean().item<double>();
  out.entropy = mean_entropy.item<double>();
  out.total_variation = 0.5 * (ratio - 1.0).abs().mean().item<double>();
  out.log_pi_min = old.min().item<double>();
  return out;
}

}  // namespace smarl::algos
