#include "core/blas_threads.h"

#include <strings.h>

#include <dlfcn.h>

#include <cstdlib>

#include <gtest/gtest.h>

#include "core/blas_kernels.h"

namespace smarl::core {
namespace {

TEST(BlasThreads, OpenBlasGetsOneThreadUnlessTheUserChoseACount) {
  using GetThreads = int (*)();
  const auto get = reinterpret_cast<GetThreads>(::dlsym(RTLD_DEFAULT, "openblas_get_num_threads"));
  if (get == nullptr) GTEST_SKIP() << "LibTorch's BLAS here is not OpenBLAS";
  ::setenv("OPENBLAS_NUM_THREADS", "2", 1);
  EXPECT_FALSE(limit_blas_threads(1));  // the user's choice stands
  ::unsetenv("OPENBLAS_NUM_THREADS");
  EXPECT_FALSE(limit_blas_threads(0));
  // (OpenBLAS caps a request at the cores it started with, so only 1 is exact everywhere.)
  EXPECT_TRUE(limit_blas_threads(1));
  EXPECT_EQ(get(), 1);
  EXPECT_EQ(blas_threads(), 1);
}

TEST(BlasKernels, NamesTheFamilyOpenBlasRunsAndTheOneTheEnvironmentChose) {
  if (::dlsym(RTLD_DEFAULT, "openblas_get_corename") == nullptr) {
    EXPECT_EQ(blas_kernels(), "");
    GTEST_SKIP() << "LibTorch's BLAS here is not OpenBLAS";
  }
  const std::string kernels = blas_kernels();
  EXPECT_FALSE(kernels.empty());
  // OpenBLAS takes OPENBLAS_CORETYPE ("HASWELL", "Haswell") for the family it reports as "Haswell".
  if (const char* chosen = std::getenv("OPENBLAS_CORETYPE"); chosen != nullptr && *chosen != 0) {
    EXPECT_EQ(::strcasecmp(kernels.c_str(), chosen), 0) << kernels << " against " << chosen;
  }
}

}  // namespace
}  // namespace smarl::core
