// The per-sample loops of the fits are compiled three times on x86-64 Linux
// with GCC: for the baseline ISA (SSE2), for x86-64-v3 (AVX2 and FMA: four
// doubles per instruction and fused multiply-adds) and for x86-64-v4 (AVX-512:
// eight doubles, masked lanes), chosen once at load time by the CPU. Results
// agree to rounding (FMA contracts a * b + c into one rounding; wider vectors
// sum in another order). Not under AddressSanitizer or ThreadSanitizer, whose
// runtimes are not yet set up when the loader resolves the choice.
#pragma once

#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__) && defined(__linux__) && \
    !defined(__SANITIZE_ADDRESS__) && !defined(__SANITIZE_THREAD__)
#define SWINGLAB_VECTOR_CLONES __attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default")))
#else
#define SWINGLAB_VECTOR_CLONES
#endif
