// SMARL_AVX2_CLONES before a function compiles it twice, for the x86-64 baseline and for AVX2,
// and lets the dynamic loader pick the copy once per process (GCC's target_clones, an ifunc):
// element-wise loops then run eight floats a lane-group instead of four. AVX2 without FMA, so no
// product is fused into its sum and both copies give the same bits. Loops called from a lambda
// (at::parallel_for) need the attribute on a function of their own: the lambda is not cloned.
#pragma once

#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && defined(__linux__)
#define SMARL_AVX2_CLONES __attribute__((target_clones("avx2", "default")))
#else
#define SMARL_AVX2_CLONES
#endif
