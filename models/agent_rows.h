// A last GraphTransformer layer reads its input x [B,V,F] twice: the agents' rows x[:, :N] (the
// queries and the update) and every row (the slots' table). Through a narrow view and x itself,
// autograd pads the agents' gradient with zeros to [B,V,F] (a zero fill and a copy) and adds the
// padded tensor to the table's gradient (a third pass over [B,V,F]). split_agent_rows makes the
// two reads one autograd node whose backward writes x's gradient in one pass, with the same
// bits: ∂agents + ∂table on the agents' rows and 0 + ∂table on the others (as the padded sum,
// which turns a −0 into +0).
#pragma once

#include <torch/torch.h>

namespace smarl::models {

struct AgentRows {
  torch::Tensor agents;  // [B,N,F], x.narrow(1, 0, N)
  torch::Tensor table;   // [B,V,F], x
};

// x [B,V,F] with N <= V. Without gradients (x not requiring one, or grad mode off): the plain
// views, no autograd node.
AgentRows split_agent_rows(const torch::Tensor& x, int64_t N);

}  // namespace smarl::models
