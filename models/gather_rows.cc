#include "models/gather_rows.h"

#include "core/errors.h"

namespace smarl::models {

namespace {

using torch::autograd::AutogradContext;
using torch::autograd::variable_list;

class GatherRowsFunction : public torch::autograd::Function<GatherRowsFunction> {
 public:
  static variable_list forward(AutogradContext* ctx, const torch::Tensor& table,
                               const torch::Tensor& rows) {
    const auto index = rows.contiguous();  // index_select checks every row is in the table
    ctx->save_for_backward({index});
    ctx->saved_data["num_rows"] = table.size(0);
    return {table.index_select(0, index)};
  }

  static variable_list backward(AutogradContext* ctx, variable_list grads) {
    const auto index = ctx->get_saved_variables()[0];
    const int64_t R = ctx->saved_data["num_rows"].toInt();
    if (!grads[0].defined()) return {torch::Tensor(), torch::Tensor()};
    const auto grad = grads[0].contiguous();
    const int64_t M = grad.size(0), F = grad.size(1);
    auto table_grad = torch::zeros({R, F}, grad.options());
    AT_DISPATCH_FLOATING_TYPES(grad.scalar_type(), "gather_rows_backward", [&] {
      const scalar_t* g = grad.data_ptr<scalar_t>();
      const int64_t* r = index.data_ptr<int64_t>();
      scalar_t* out = table_grad.data_ptr<scalar_t>();
      for (int64_t m = 0; m < M; ++m) {
        scalar_t* dst = out + r[m] * F;
        const scalar_t* src = g + m * F;
        for (int64_t f = 0; f < F; ++f) dst[f] += src[f];
      }
    });
    return {table_grad, torch::Tensor()};
  }
};

}  // namespace

torch::Tensor gather_rows(const torch::Tensor& table, const torch::Tensor& rows) {
  SMARL_CHECK(table.dim() == 2 && rows.dim() == 1 && rows.scalar_type() == torch::kInt64,
              "gather_rows expects table [R,F] and int64 rows [M]; got " << table.sizes() << ", "
                                                                         << rows.sizes());
  if (!table.device().is_cpu()) return table.index_select(0, rows);
  return GatherRowsFunction::apply(table, rows)[0];
}

}  // namespace smarl::models
