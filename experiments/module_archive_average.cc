#include "experiments/module_archive_average.h"

#include <torch/torch.h>

#include <map>
#include <sstream>

#include "core/errors.h"

namespace smarl::experiments {

namespace {

using torch::serialize::InputArchive;
using torch::serialize::OutputArchive;

std::string shape_text(const torch::Tensor& t) {
  std::ostringstream out;
  out << t.sizes() << " " << t.scalar_type();
  return out.str();
}

// Running sums by dotted key ("gnn.layers.0.weight"), float64 for floating tensors; the first
// archive's value for the others.
struct Sums {
  std::map<std::string, torch::Tensor> sum;
  std::map<std::string, torch::Tensor> first;  // every tensor of the first archive, as read
};

void accumulate(InputArchive& in, const std::string& prefix, bool first, const std::string& file,
                Sums* sums, size_t* seen) {
  const std::vector<std::string> keys = in.keys();
  for (const std::string& key : keys) {
    const std::string name = prefix + key;
    torch::Tensor tensor;
    if (in.try_read(key, tensor)) {
      ++*seen;
      if (first) {
        sums->first[name] = tensor;
        if (tensor.is_floating_point()) sums->sum[name] = tensor.to(torch::kFloat64).clone();
        continue;
      }
      const auto it = sums->first.find(name);
      if (it == sums->first.end()) {
        throw core::Error(file + ": holds " + name + ", which the first archive does not");
      }
      const torch::Tensor& want = it->second;
      if (!tensor.sizes().equals(want.sizes()) || tensor.scalar_type() != want.scalar_type()) {
        throw core::Error(file + ": " + name + " is " + shape_text(tensor) +
                          ", in the first archive " + shape_text(want));
      }
      if (tensor.is_floating_point()) {
        sums->sum[name] += tensor.to(torch::kFloat64);
      } else if (!torch::equal(tensor, want)) {
        throw core::Error(file + ": the non-floating tensor " + name +
                          " differs from the first archive's (it cannot be averaged)");
      }
      continue;
    }
    InputArchive nested;
    if (!in.try_read(key, nested)) {
      throw core::Error(file + ": " + name + " is neither a tensor nor a module");
    }
    accumulate(nested, name + ".", first, file, sums, seen);
  }
}

// The first archive's nesting again, with the means.
void write_means(InputArchive& layout, const std::string& prefix, const Sums& sums, double count,
                 OutputArchive* out) {
  for (const std::string& key : layout.keys()) {
    const std::string name = prefix + key;
    torch::Tensor tensor;
    if (layout.try_read(key, tensor)) {
      const auto it = sums.sum.find(name);
      out->write(key,
                 it == sums.sum.end() ? tensor : (it->second / count).to(tensor.scalar_type()));
      continue;
    }
    InputArchive nested;
    layout.read(key, nested);
    OutputArchive nested_out;
    write_means(nested, name + ".", sums, count, &nested_out);
    out->write(key, nested_out);
  }
}

InputArchive load_archive(const std::string& file) {
  InputArchive archive;
  try {
    archive.load_from(file);
  } catch (const c10::Error& e) {
    throw core::IoError(file + ": cannot be read as a saved module (" + e.what_without_backtrace() +
                        ")");
  }
  return archive;
}

}  // namespace

void average_module_archives(const std::vector<std::string>& inputs, const std::string& output) {
  if (inputs.empty()) throw core::Error("average_module_archives: no archive to average");
  torch::NoGradGuard no_grad;
  Sums sums;
  InputArchive layout = load_archive(inputs.front());  // its nesting is the output's
  size_t first_count = 0;
  accumulate(layout, "", /*first=*/true, inputs.front(), &sums, &first_count);
  for (size_t i = 1; i < inputs.size(); ++i) {
    InputArchive in = load_archive(inputs[i]);
    size_t seen = 0;
    accumulate(in, "", /*first=*/false, inputs[i], &sums, &seen);
    if (seen != first_count) {
      throw core::Error(inputs[i] + ": holds " + std::to_string(seen) + " tensors, the first " +
                        std::to_string(first_count));
    }
  }
  OutputArchive out;
  write_means(layout, "", sums, static_cast<double>(inputs.size()), &out);
  try {
    out.save_to(output);
  } catch (const c10::Error& e) {
    throw core::IoError(output + ": cannot be written (" + e.what_without_backtrace() + ")");
  }
}

}  // namespace smarl::experiments
