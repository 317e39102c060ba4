// The process allocator's policy for freed memory.
#pragma once

namespace smarl::tools {

// With tcmalloc (SMARL_USE_TCMALLOC), keeps freed pages for reuse instead of returning them to the
// operating system a little at a time (tcmalloc's default release rate): a training iteration
// frees and allocates the same large tensors again and again, and every released page came back as
// a page fault (a 3-4% slower quickstart iteration, docs/performance.md). The process then holds
// its peak memory until it exits. A TCMALLOC_RELEASE_RATE set in the environment is left in force.
// Without tcmalloc it does nothing.
void keep_freed_memory();

}  // namespace smarl::tools
