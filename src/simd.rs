//! Run-time choice of the instruction set the lane kernels are compiled
//! for, and the buffers ([`Lines`]) their vector loads read from.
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

/// `f64`s from a cache-line boundary: the lane kernels' buffers. A 64-byte
/// vector load from an address that is not a multiple of 64 reads two
/// lines; `Vec<f64>` starts wherever the allocator puts it (16 bytes past
/// a page for a large one), so that every load of a block of lanes was
/// split. Measured on the paper case's order-2 stepping (2-core AVX-512
/// Xeon, alternated runs): 0.59–0.64 s on one thread from aligned
/// buffers, 0.70–0.75 s from buffers 16 bytes past a line.
#[derive(Clone, Default)]
pub struct Lines {
    lines: Vec<Line>,
    len: usize,
}

#[derive(Clone, Copy, Default)]
#[repr(C, align(64))]
struct Line([f64; 8]);

impl Lines {
    /// `len` zeros.
    pub fn zeros(len: usize) -> Self {
        let mut buf = Lines::default();
        buf.fill_zeros(len);
        buf
    }

    /// Makes the buffer `len` zeros, reusing its allocation.
    pub fn fill_zeros(&mut self, len: usize) {
        self.lines.clear();
        self.lines.resize(len.div_ceil(8), Line::default());
        self.len = len;
    }
}

impl std::ops::Deref for Lines {
    type Target = [f64];

    fn deref(&self) -> &[f64] {
        // SAFETY: `Line` is `repr(C)` over `[f64; 8]` with no padding (64
        // bytes at alignment 64), so the lines are `8 · lines.len() ≥ len`
        // contiguous, initialised `f64`s (the private fields change only
        // together, in `zeros` and `fill_zeros`); with no lines the pointer
        // is dangling but non-null and aligned, which a slice of 0 allows.
        unsafe { std::slice::from_raw_parts(self.lines.as_ptr().cast(), self.len) }
    }
}

impl std::ops::DerefMut for Lines {
    fn deref_mut(&mut self) -> &mut [f64] {
        // SAFETY: as in `deref`, and the borrow is unique.
        unsafe { std::slice::from_raw_parts_mut(self.lines.as_mut_ptr().cast(), self.len) }
    }
}

impl std::fmt::Debug for Lines {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_list().entries(self.iter()).finish()
    }
}

#[cfg(test)]
mod tests {
    use super::Lines;

    /// Every buffer starts on a line, holds exactly its zeros, and keeps
    /// that when refilled at another length.
    #[test]
    fn lines_start_on_a_cache_line() {
        assert!(Lines::default().is_empty());
        for len in [0, 1, 7, 8, 9, 100, 1000] {
            let mut b = Lines::zeros(len);
            assert_eq!(b.len(), len);
            assert!(b.iter().all(|&x| x == 0.0));
            assert_eq!(b.as_ptr() as usize % 64, 0, "{len} zeros");
            b.iter_mut().for_each(|x| *x = 1.5);
            b.fill_zeros(len + 5);
            assert_eq!(b.len(), len + 5);
            assert!(b.iter().all(|&x| x == 0.0), "refilled with zeros");
            assert_eq!(b.as_ptr() as usize % 64, 0, "{} zeros", len + 5);
        }
    }
}
