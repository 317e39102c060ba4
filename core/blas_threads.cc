#include "core/blas_threads.h"

#include <dlfcn.h>

#include <cstdlib>

namespace smarl::core {

bool limit_blas_threads(int threads) {
  if (threads < 1 || std::getenv("OPENBLAS_NUM_THREADS") != nullptr) return false;
  // Looked up at run time: LibTorch may be linked against another BLAS (MKL sets its own threads
  // from torch::set_num_threads), and smarl does not link the BLAS itself.
  using SetThreads = void (*)(int);
  const auto set = reinterpret_cast<SetThreads>(::dlsym(RTLD_DEFAULT, "openblas_set_num_threads"));
  if (set == nullptr) return false;
  set(threads);
  return true;
}

int blas_threads() {
  using GetThreads = int (*)();
  const auto get = reinterpret_cast<GetThreads>(::dlsym(RTLD_DEFAULT, "openblas_get_num_threads"));
  return get == nullptr ? 0 : get();
}

}  // namespace smarl::core
