// Which of OpenBLAS's kernel families the process's matrix products run on. OpenBLAS built for
// every x86 family (Debian's) picks one when it loads, or takes OPENBLAS_CORETYPE from the
// environment; the family sets the matmul roofline (on one AMD EPYC VM with AVX-512 the 1-thread
// float32 matmul ran at 86-95 GFLOP/s with the Haswell kernels and 160-180 with Cooperlake's,
// docs/performance.md) and the rounding, so runs are bitwise reproducible within one family. The
// benchmarks print it beside their figures.
#pragma once

#include <string>

namespace smarl::core {

// The kernel family OpenBLAS runs ("Haswell", "Cooperlake", ...), or "" when the BLAS LibTorch
// calls is not OpenBLAS.
std::string blas_kernels();

}  // namespace smarl::core
