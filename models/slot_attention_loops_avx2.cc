// The slot attention's loops compiled with AVX2 (models/slot_attention_loops.h): CMake gives this
// file -mavx2 and -ffp-contract=off, and no FMA, so its products are rounded before they are
// added, as in the baseline copy. Runs only where __builtin_cpu_supports("avx2").
#define SMARL_SLOT_LOOPS_ISA avx2
#include "models/slot_attention_loops_impl.h"
