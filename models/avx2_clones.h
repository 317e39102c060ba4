// SMARL_AVX2_CLONES before a function compiles it twice, for the x86-64 baseline and for AVX2,
// and lets the dynamic loader pick the copy once per process (GCC's target_clones, an ifunc):
// element-wise loops then run eight floats a lane-group instead of four. AVX2 without FMA, so no
// product is fused into its sum and both copies give the same bits. Loops called from a lambda
// (at::parallel_for) need the attribute on a function of their own: the lambda is not cloned.
// Only code inlined into a clone is compiled for its target: a function it calls is one shared
// baseline copy. GCC left large loop templates out of line (both clones then jumped to the same
// SSE2 code), so those are SMARL_INLINE_INTO_CLONES.
#pragma once

#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && defined(__linux__)
#define SMARL_AVX2_CLONES __attribute__((target_clones("avx2", "default")))
#define SMARL_INLINE_INTO_CLONES inline __attribute__((always_inline))
#else
#define SMARL_AVX2_CLONES
#define SMARL_INLINE_INTO_CLONES inline
#endif
