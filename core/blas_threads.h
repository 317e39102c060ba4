// The BLAS's own threads. LibTorch's CPU matrix products call the BLAS directly, and a pthreads
// OpenBLAS (Debian's default) runs each of them on OPENBLAS_NUM_THREADS threads, one per core
// unless set. Beside LibTorch's intra-op threads (which spin after each parallel region) and the
// env thread pool, those threads oversubscribe the cores for the 64-wide products of smarl's
// networks: on 2 cores a training iteration of quickstart took 1.05-1.65x longer with 2 BLAS
// threads than with 1, never shorter (`smarl bench train`, README).
#pragma once

namespace smarl::core {

// Sets the BLAS's thread count to `threads` when the process's BLAS is OpenBLAS and the user has
// not chosen one (OPENBLAS_NUM_THREADS unset). Returns whether it did. Safe to call repeatedly.
bool limit_blas_threads(int threads);

// The BLAS's thread count now (OpenBLAS caps a request at the CPUs it started with); 0 when the
// BLAS is not OpenBLAS.
int blas_threads();

}  // namespace smarl::core
