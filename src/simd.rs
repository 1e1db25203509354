//! Run-time choice of the instruction set the lane kernels are compiled for.
//!
//! The kernels are plain loops over the lanes of a block; compiled for
//! AVX-512 or AVX2 they vectorise across lanes, and `mul_add` becomes one
//! instruction. [`widest`] runs a closure inside a function compiled for the
//! widest of those the CPU has: the closure and everything it inlines take
//! that function's target features, which is why callers mark the closure
//! `#[inline(always)]` (and the kernels they call are `#[inline(always)]`).
//! Every path gives the same bits: the kernels fix their order of
//! operations, and a fused multiply–add is exactly rounded whether it comes
//! from the CPU or, on a CPU without FMA, from the C library (much slower).

/// Whether [`widest`] runs its closure compiled for AVX-512.
pub fn has_avx512() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx512f") && std::arch::is_x86_feature_detected!("fma")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Runs `f` compiled for AVX-512 with FMA, else AVX2 with FMA, when the CPU
/// has them; otherwise as the baseline build.
#[inline(always)]
pub fn widest<R>(f: impl FnOnce() -> R) -> R {
    #[cfg(target_arch = "x86_64")]
    {
        if has_avx512() {
            // SAFETY: the CPU has just been checked to support AVX-512F and FMA.
            return unsafe { avx512(f) };
        }
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
        {
            // SAFETY: the CPU has just been checked to support AVX2 and FMA.
            return unsafe { avx2(f) };
        }
    }
    f()
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,fma")]
fn avx512<R>(f: impl FnOnce() -> R) -> R {
    f()
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn avx2<R>(f: impl FnOnce() -> R) -> R {
    f()
}
