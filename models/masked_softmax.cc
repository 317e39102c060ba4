#include "models/masked_softmax.h"

namespace smarl::models {

torch::Tensor masked_softmax(const torch::Tensor& logits, const torch::Tensor& mask, int64_t dim) {
  // Masked slots get the most negative finite value rather than -inf: when every slot is masked the
  // softmax is then uniform (not 0/0) and the multiplication by the mask zeroes it. When one slot
  // is real, exp(lowest - max) underflows to exactly 0, as in the reference.
  const double lowest = logits.scalar_type() == torch::kFloat64
                            ? std::numeric_limits<double>::lowest()
                            : static_cast<double>(std::numeric_limits<float>::lowest());
  const auto filled = logits.masked_fill(mask.logical_not(), lowest);
  return torch::softmax(filled, dim) * mask.to(logits.scalar_type());
}

}  // namespace smarl::models
