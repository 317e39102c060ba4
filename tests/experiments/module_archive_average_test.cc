// average_module_archives: the mean of saved copies of one module, worked out by hand.
#include "experiments/module_archive_average.h"

#include <unistd.h>

#include <torch/torch.h>

#include <filesystem>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/errors.h"

namespace smarl::experiments {
namespace {

using ::testing::HasSubstr;
namespace fs = std::filesystem;

// A nested module with a float parameter, a float buffer and an integer buffer.
struct TinyImpl : torch::nn::Module {
  explicit TinyImpl(int64_t out = 2)
      : body(register_module("body", torch::nn::Sequential(torch::nn::Linear(3, out)))),
        scale(register_buffer("scale", torch::zeros({1}))),
        steps(register_buffer("steps", torch::zeros({1}, torch::kInt64))) {}
  torch::nn::Sequential body;
  torch::Tensor scale, steps;
  torch::nn::LinearImpl& linear() { return *body->ptr<torch::nn::LinearImpl>(0); }
};
TORCH_MODULE(Tiny);

class ModuleArchiveAverage : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("smarl_archive_average_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  // A Tiny with weight w, bias b, scale s and steps n everywhere, saved as dir/name.
  std::string save(const std::string& name, float w, float b, float s, int64_t n, int64_t out = 2) {
    Tiny tiny(out);
    torch::NoGradGuard no_grad;
    tiny->linear().weight.fill_(w);
    tiny->linear().bias.fill_(b);
    tiny->scale.fill_(s);
    tiny->steps.fill_(n);
    const std::string file = (dir_ / name).string();
    torch::save(tiny, file);
    return file;
  }
  fs::path dir_;
};

TEST_F(ModuleArchiveAverage, MeansEveryFloatTensorAndKeepsTheIntegerOnes) {
  const std::vector<std::string> inputs = {
      save("a.pt", 1, 0.5f, 1e8f, 7), save("b.pt", 2, 1.5f, 1, 7), save("c.pt", 6, 4, -1e8f, 7)};
  const std::string out = (dir_ / "mean.pt").string();
  average_module_archives(inputs, out);
  Tiny mean;
  torch::load(mean, out);
  // (1 + 2 + 6) / 3 = 3 and (0.5 + 1.5 + 4) / 3 = 2 at every element.
  EXPECT_TRUE(torch::equal(mean->linear().weight, torch::full({2, 3}, 3.0f)));
  EXPECT_TRUE(torch::equal(mean->linear().bias, torch::full({2}, 2.0f)));
  // Summed in float64: 1e8 + 1 - 1e8 = 1, so 1/3 (a float32 sum loses the 1: 1e8 + 1 == 1e8).
  EXPECT_FLOAT_EQ(mean->scale.item<float>(), 1.0f / 3.0f);
  EXPECT_EQ(mean->scale.scalar_type(), torch::kFloat32);
  EXPECT_EQ(mean->steps.item<int64_t>(), 7);
  EXPECT_EQ(mean->steps.scalar_type(), torch::kInt64);
  // One archive: itself, bit for bit.
  average_module_archives({inputs[1]}, out);
  torch::load(mean, out);
  EXPECT_TRUE(torch::equal(mean->linear().weight, torch::full({2, 3}, 2.0f)));
  EXPECT_EQ(mean->scale.item<float>(), 1.0f);
}

TEST_F(ModuleArchiveAverage, ArchivesOfDifferentModulesOrCountersAreRefused) {
  const std::string a = save("a.pt", 1, 1, 1, 7);
  const std::string out = (dir_ / "mean.pt").string();
  try {
    average_module_archives({a, save("n.pt", 1, 1, 1, 8)}, out);
    ADD_FAILURE() << "differing integer buffers were averaged";
  } catch (const core::Error& e) {
    EXPECT_THAT(e.what(), HasSubstr("steps"));
  }
  try {
    average_module_archives({a, save("wide.pt", 1, 1, 1, 7, /*out=*/3)}, out);
    ADD_FAILURE() << "archives of different shapes were averaged";
  } catch (const core::Error& e) {
    EXPECT_THAT(e.what(), HasSubstr("body.0.weight is [3, 3]"));
  }
  EXPECT_THROW(average_module_archives({}, out), core::Error);
  EXPECT_THROW(average_module_archives({a, (dir_ / "missing.pt").string()}, out), core::IoError);
  EXPECT_FALSE(fs::exists(out));
}

}  // namespace
}  // namespace smarl::experiments
