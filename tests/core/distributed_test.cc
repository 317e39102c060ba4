// Launch variables (torchrun, Slurm, Open MPI) and the Gloo all-reduce / broadcast of two ranks.
#include "core/distributed.h"

#include <chrono>
#include <map>
#include <thread>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/errors.h"
#include "tests/testing/local_ranks.h"

namespace smarl::core {
namespace {

using ::testing::HasSubstr;

LaunchInfo launch(const std::map<std::string, std::string>& vars) {
  return read_launch_info([&](const char* name) -> const char* {
    const auto it = vars.find(name);
    return it == vars.end() ? nullptr : it->second.c_str();
  });
}

std::string launch_error(const std::map<std::string, std::string>& vars) {
  try {
    launch(vars);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "no error";
}

TEST(LaunchInfo, ReadsTorchrunSlurmAndOpenMpiVariables) {
  EXPECT_EQ(launch({}).world_size, 1);
  EXPECT_EQ(launch({{"MASTER_PORT", "1"}}).world_size, 1);  // no rank variables: one process
  const auto torchrun = launch({{"RANK", "1"}, {"WORLD_SIZE", "4"}, {"MASTER_ADDR", "node7"},
                                {"MASTER_PORT", "29500"}, {"SLURM_PROCID", "3"},
                                {"SLURM_NTASKS", "8"}});
  EXPECT_EQ(torchrun.rank, 1);  // torchrun's variables win over Slurm's
  EXPECT_EQ(torchrun.world_size, 4);
  EXPECT_EQ(torchrun.master_addr, "node7");
  EXPECT_EQ(torchrun.master_port, 29500);
  EXPECT_EQ(torchrun.source, "torchrun");
  EXPECT_EQ(torchrun.timeout_s, 1800);
  EXPECT_EQ(launch({{"RANK", "0"}, {"WORLD_SIZE", "2"}, {"MASTER_ADDR", "a"}, {"MASTER_PORT", "2"},
                    {"SMARL_DIST_TIMEOUT_S", "45"}})
                .timeout_s,
            45);
  const auto slurm = launch({{"SLURM_PROCID", "3"}, {"SLURM_NTASKS", "8"}, {"MASTER_ADDR", "a"},
                             {"MASTER_PORT", "2"}});
  EXPECT_EQ(slurm.rank, 3);
  EXPECT_EQ(slurm.world_size, 8);
  EXPECT_EQ(slurm.source, "slurm");
  const auto mpi = launch({{"OMPI_COMM_WORLD_RANK", "0"}, {"OMPI_COMM_WORLD_SIZE", "2"},
                           {"MASTER_ADDR", "a"}, {"MASTER_PORT", "2"}});
  EXPECT_EQ(mpi.world_size, 2);
  EXPECT_EQ(mpi.source, "openmpi");
  // A batch script's own step (rank 0, one task or no task count) is one process, no error.
  EXPECT_EQ(launch({{"SLURM_PROCID", "0"}, {"SLURM_NTASKS", "1"}}).world_size, 1);
  EXPECT_EQ(launch({{"SLURM_PROCID", "0"}}).world_size, 1);
  EXPECT_EQ(launch({{"SLURM_PROCID", "0"}, {"SLURM_NTASKS", "1"}, {"OMPI_COMM_WORLD_RANK", "1"},
                    {"OMPI_COMM_WORLD_SIZE", "3"}, {"MASTER_ADDR", "a"}, {"MASTER_PORT", "2"}})
                .source,
            "openmpi");
}

TEST(LaunchInfo, InconsistentVariablesNameTheVariable) {
  EXPECT_THAT(launch_error({{"RANK", "0"}}), HasSubstr("WORLD_SIZE: not set, but RANK is"));
  EXPECT_THAT(launch_error({{"RANK", "2"}, {"WORLD_SIZE", "2"}}),
              HasSubstr("RANK: 2 is not below WORLD_SIZE 2"));
  EXPECT_THAT(launch_error({{"RANK", "x"}, {"WORLD_SIZE", "2"}}),
              HasSubstr("RANK: 'x' is not a number >= 0"));
  EXPECT_THAT(launch_error({{"RANK", "0"}, {"WORLD_SIZE", "2"}}), HasSubstr("MASTER_ADDR: not set"));
  EXPECT_THAT(launch_error({{"RANK", "0"}, {"WORLD_SIZE", "2"}, {"SMARL_DIST_TIMEOUT_S", "0"}}),
              HasSubstr("SMARL_DIST_TIMEOUT_S: '0' is not a number >= 1"));
  EXPECT_THAT(launch_error({{"RANK", "0"}, {"WORLD_SIZE", "2"}, {"MASTER_ADDR", "a"}}),
              HasSubstr("MASTER_PORT: not set"));
  EXPECT_THAT(launch_error({{"RANK", "0"}, {"WORLD_SIZE", "2"}, {"MASTER_ADDR", "a"},
                            {"MASTER_PORT", "70000"}}),
              HasSubstr("MASTER_PORT: 70000 is not a port"));
}

TEST(Communicator, AveragesAndBroadcastsInPlaceOnEveryRank) {
  testing::run_local_ranks("average", 2, [](std::shared_ptr<Communicator> ranks) {
    const double r = ranks->rank();
    // Mixed dtypes and shapes in one call: [1, 2, 3] and [[5]] on rank 0, [3, 6, 9] and [[-1]] on 1.
    auto a = torch::tensor({1.0f, 2.0f, 3.0f}) * static_cast<float>(1 + 2 * r);
    auto b = torch::full({1, 1}, r == 0 ? 5.0 : -1.0, torch::kFloat64);
    ranks->average({a, b});
    EXPECT_TRUE(torch::equal(a, torch::tensor({2.0f, 4.0f, 6.0f})));
    EXPECT_EQ(b.item<double>(), 2.0);
    auto c = torch::full({2}, 10.0f + static_cast<float>(r));
    ranks->broadcast({c}, 1);
    EXPECT_TRUE(torch::equal(c, torch::full({2}, 11.0f)));
    ranks->barrier();
  });
}

// Up to 16 ranks the mean is an all-gather and a sum in rank order, beyond it Gloo's ring
// all-reduce: both give every rank the exact mean of values whose sums are exact (rank r holds
// r and 2r in float32, 3r in float64: the means are 8, 16 and 24 at 17 ranks, 1, 2, 3 at 3).
TEST(Communicator, AveragesExactlyWithFewAndManyRanks) {
  for (const int world : {3, 17}) {
    SCOPED_TRACE(world);
    testing::run_local_ranks("average_" + std::to_string(world), world,
                             [world](std::shared_ptr<Communicator> ranks) {
                               const float r = static_cast<float>(ranks->rank());
                               auto a = torch::tensor({r, 2 * r});
                               auto b = torch::tensor({3.0 * r}, torch::kFloat64);
                               ranks->average({a});
                               ranks->average({a.clone(), b});
                               const float mean = 0.5f * static_cast<float>(world - 1);
                               EXPECT_TRUE(torch::equal(a, torch::tensor({mean, 2 * mean})));
                               EXPECT_EQ(b.item<double>(), 3.0 * mean);
                             });
  }
}

// Float32 tensors are averaged in float32 sums: with two ranks the same bits as the mean of the
// exact (float64) sum rounded to float32, for values of every magnitude.
TEST(Communicator, Float32AverageOfTwoRanksIsTheCorrectlyRoundedMean) {
  torch::manual_seed(3);
  const auto magnitudes = torch::pow(10.0, torch::linspace(-30, 30, 4096)).to(torch::kFloat32);
  const torch::Tensor values[2] = {torch::randn({4096}) * magnitudes,
                                   torch::randn({4096}) * magnitudes};
  const auto expected =
      ((values[0].to(torch::kFloat64) + values[1].to(torch::kFloat64)) / 2.0).to(torch::kFloat32);
  testing::run_local_ranks("float32_average", 2, [&](std::shared_ptr<Communicator> ranks) {
    auto mine = values[ranks->rank()].clone();
    ranks->average({mine});
    EXPECT_TRUE(torch::equal(mine, expected));
  });
}

// The seconds in collectives count the wait for a slower rank: rank 1 arrives 0.3 s late, so
// rank 0's average takes about that long and rank 1's much less; nothing is counted before the
// first collective.
TEST(Communicator, CountsTheSecondsSpentWaitingInCollectives) {
  double waited[2] = {0.0, 0.0};
  testing::run_local_ranks("collective_seconds", 2, [&](std::shared_ptr<Communicator> ranks) {
    EXPECT_EQ(ranks->seconds_in_collectives(), 0.0);
    if (ranks->rank() == 1) std::this_thread::sleep_for(std::chrono::milliseconds(300));
    auto a = torch::ones({4});
    ranks->average({a});
    waited[ranks->rank()] = ranks->seconds_in_collectives();
    const double before = ranks->seconds_in_collectives();
    ranks->barrier();
    EXPECT_GT(ranks->seconds_in_collectives(), before);
  });
  // (0.2, not 0.3: the ranks leave connect() a few milliseconds apart.)
  EXPECT_GT(waited[0] - waited[1], 0.2);
  EXPECT_GT(waited[1], 0.0);
}

}  // namespace
}  // namespace smarl::core
