//! The lanes the kernels run over, and everything that depends on the
//! instruction set: the run-time choice of AVX-512 or AVX2 ([`widest`]),
//! buffers that start on a cache line ([`Lines`]), blocks of lanes
//! ([`BLOCK`], [`blocks`], `per_block!`), the row primitives of a strided
//! lane array (`row`, `row_mut`, `scaled`, `lane_barrier`, [`RowSink`],
//! `StoreRows`, `zeroed`) and a block's rows of a state ([`StateRows`]).
//! Every `asm!` and `target_feature` of the crate is in this file.
//!
//! State arrays are laid out DOF-major, lane-minor: `u[d * lanes + l]` is
//! DOF `d` of lane `l`. A lane is one real right-hand side: the real or the
//! imaginary part of one frequency's complex FRF (the operator is real, so
//! the two parts never mix), or one Monte Carlo sample. A kernel works on
//! blocks of `W` lanes (a const generic: [`BLOCK`] or [`WIDE_BLOCK`] in the
//! hot loops, 1 for a remainder) read from strided rows: row `d` of a block
//! starting at lane `first` is `x[d * stride + first ..][..W]`.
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
/// lines, and `Vec<f64>` starts wherever the allocator puts it (16 bytes
/// past a page for a large one), which would split every load of a block.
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

/// Lanes per block in the hot loops: two AVX-512 registers of `f64`, four
/// AVX2 ones. With rows gathered in registers the kernel is bound by its
/// per-row bookkeeping (indices, bounds, loop control), which a wider row
/// shares among more lanes; at 32 lanes the rows spill.
pub const BLOCK: usize = 16;

/// Lanes per block of a kernel that holds only a few rows in registers
/// (the step maps' product) on a CPU with AVX-512: four registers a row.
pub const WIDE_BLOCK: usize = 2 * BLOCK;

/// Runs `body` for every block of [`blocks`]`(lanes, wide)` with `first`
/// its first lane and `W` a const of its width (so `body` can call a
/// `::<W>` kernel); without `wide:`, blocks of [`BLOCK`] and single lanes
/// only (the kernels are not instantiated at [`WIDE_BLOCK`]).
macro_rules! per_block {
    ($lanes:expr, |$first:ident, $w:ident| $body:expr) => {
        for ($first, width) in $crate::lanes::blocks($lanes, false) {
            if width == $crate::lanes::BLOCK {
                const $w: usize = $crate::lanes::BLOCK;
                $body;
            } else {
                const $w: usize = 1;
                $body;
            }
        }
    };
    ($lanes:expr, wide: $wide:expr, |$first:ident, $w:ident| $body:expr) => {
        for ($first, width) in $crate::lanes::blocks($lanes, $wide) {
            if width == $crate::lanes::WIDE_BLOCK {
                const $w: usize = $crate::lanes::WIDE_BLOCK;
                $body;
            } else if width == $crate::lanes::BLOCK {
                const $w: usize = $crate::lanes::BLOCK;
                $body;
            } else {
                const $w: usize = 1;
                $body;
            }
        }
    };
}
pub(crate) use per_block;

/// `(first lane, width)` of the blocks covering `lanes`: with `wide`, full
/// blocks of [`WIDE_BLOCK`] first; then full blocks of [`BLOCK`], then
/// single lanes.
pub fn blocks(lanes: usize, wide: bool) -> impl Iterator<Item = (usize, usize)> {
    let wide_end = if wide {
        lanes / WIDE_BLOCK * WIDE_BLOCK
    } else {
        0
    };
    let full = wide_end + (lanes - wide_end) / BLOCK * BLOCK;
    (0..wide_end)
        .step_by(WIDE_BLOCK)
        .map(|f| (f, WIDE_BLOCK))
        .chain((wide_end..full).step_by(BLOCK).map(|f| (f, BLOCK)))
        .chain((full..lanes).map(|f| (f, 1)))
}

/// Marks a loop over rows as not to be vectorised across its iterations.
///
/// Each iteration works on one row of `W` lanes, which the compiler packs
/// into vector registers (SLP). Left alone, LLVM's loop vectoriser instead
/// vectorises the loop over rows, with gathers and scatters across rows,
/// before the lanes get a chance, which is much slower.
/// An empty `asm!` (no memory, no flags) is opaque to the loop vectoriser
/// and costs nothing.
#[inline(always)]
pub(crate) fn lane_barrier() {
    #[cfg(any(target_arch = "x86_64", target_arch = "aarch64"))]
    // SAFETY: an empty instruction sequence touching no memory, stack or flags.
    unsafe {
        std::arch::asm!("", options(nomem, nostack, preserves_flags));
    }
}

/// Lanes `0..W` of row `d` of a strided lane array.
#[inline(always)]
pub(crate) fn row<const W: usize>(x: &[f64], d: usize, stride: usize) -> &[f64; W] {
    let i = d * stride;
    x[i..i + W].try_into().expect("a row holds W lanes")
}

/// Mutable [`row`].
#[inline(always)]
pub(crate) fn row_mut<const W: usize>(x: &mut [f64], d: usize, stride: usize) -> &mut [f64; W] {
    let i = d * stride;
    (&mut x[i..i + W]).try_into().expect("a row holds W lanes")
}

/// `t·s` lane by lane (a row of generalised forces into accelerations).
#[inline(always)]
pub(crate) fn scaled<const W: usize>(t: &[f64; W], s: f64) -> [f64; W] {
    let mut r = [0.0; W];
    for l in 0..W {
        r[l] = t[l] * s;
    }
    r
}

/// Takes the rows of a block's accelerations as they are formed.
pub trait RowSink<const W: usize> {
    /// Row `d` (DOF `d`'s `W` lanes).
    fn put(&mut self, d: usize, a: &[f64; W]);
}

/// A [`RowSink`] that stores rows into a strided lane array.
pub(crate) struct StoreRows<'a> {
    out: &'a mut [f64],
    stride: usize,
}

impl<'a> StoreRows<'a> {
    /// Row `d` goes to `out[d * stride..][..W]`.
    pub fn new(out: &'a mut [f64], stride: usize) -> Self {
        StoreRows { out, stride }
    }
}

impl<const W: usize> RowSink<W> for StoreRows<'_> {
    #[inline(always)]
    fn put(&mut self, d: usize, a: &[f64; W]) {
        *row_mut::<W>(self.out, d, self.stride) = *a;
    }
}

/// A block's rows of a second-order state: row `d` of displacements at
/// `u[d * stride..][..W]`, of velocities likewise in `v` (the slices start
/// at the block's first lane), and that lane's index `first` among all
/// lanes, where the block's rows of the other arrays (the track input)
/// start. Copied into the block kernels by value.
#[derive(Debug, Clone, Copy)]
pub struct StateRows<'a> {
    pub u: &'a [f64],
    pub v: &'a [f64],
    pub stride: usize,
    pub first: usize,
}

impl<'a> StateRows<'a> {
    /// Every lane of rows `u`, `v` of `lanes` lanes.
    pub fn all(u: &'a [f64], v: &'a [f64], lanes: usize) -> Self {
        StateRows {
            u,
            v,
            stride: lanes,
            first: 0,
        }
    }

    /// The block from lane `first` of these rows.
    #[inline(always)]
    pub fn block(self, first: usize) -> Self {
        StateRows {
            u: &self.u[first..],
            v: &self.v[first..],
            stride: self.stride,
            first: self.first + first,
        }
    }

    /// The rows from row `rows` on (a later block of a stacked state).
    #[inline(always)]
    pub fn from_row(self, rows: usize) -> Self {
        StateRows {
            u: &self.u[rows * self.stride..],
            v: &self.v[rows * self.stride..],
            ..self
        }
    }

    /// Lanes `0..W` of displacement row `d`.
    #[inline(always)]
    pub fn u_row<const W: usize>(&self, d: usize) -> [f64; W] {
        *row::<W>(self.u, d, self.stride)
    }

    /// Lanes `0..W` of velocity row `d`.
    #[inline(always)]
    pub fn v_row<const W: usize>(&self, d: usize) -> [f64; W] {
        *row::<W>(self.v, d, self.stride)
    }
}

/// `buf` as `len` zeros, reusing its allocation.
pub(crate) fn zeroed(buf: &mut Vec<f64>, len: usize) -> &mut [f64] {
    buf.clear();
    buf.resize(len, 0.0);
    buf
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
