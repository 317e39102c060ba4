#include "tools/keep_freed_memory.h"

#include <cstdlib>

#if SMARL_WITH_TCMALLOC
#include <gperftools/malloc_extension.h>
#endif

namespace smarl::tools {

void keep_freed_memory() {
#if SMARL_WITH_TCMALLOC
  if (std::getenv("TCMALLOC_RELEASE_RATE") == nullptr) {
    MallocExtension::instance()->SetMemoryReleaseRate(0.0);
  }
#endif
}

}  // namespace smarl::tools
