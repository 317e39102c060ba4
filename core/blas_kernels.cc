#include "core/blas_kernels.h"

#include <dlfcn.h>

namespace smarl::core {

std::string blas_kernels() {
  // Looked up at run time, as in blas_threads.cc: smarl does not link the BLAS itself.
  using CoreName = char* (*)();
  const auto name = reinterpret_cast<CoreName>(::dlsym(RTLD_DEFAULT, "openblas_get_corename"));
  if (name == nullptr) return "";
  const char* core = name();
  return core == nullptr ? "" : core;
}

}  // namespace smarl::core
