// The slot attention's loops for the x86-64 baseline (models/slot_attention_loops.h).
#define SMARL_SLOT_LOOPS_ISA baseline
#include "models/slot_attention_loops_impl.h"
