//! Tabulated step maps: the harmonic-input solves as one linear map per
//! stride of output steps, shared by every frequency.
//!
//! Classical RK4 applied to `ẏ = A(t) y + B(t) p(t)` over the substeps of an
//! output interval `[t_n, t_{n+1}]` is linear in the state at `t_n` and in
//! the input at the interval's stage times `τ_j`:
//!
//! ```text
//! y_{n+1} = Φ_n y_n + Σ_j Γ_{n,j} p(τ_j)
//! ```
//!
//! `A(t)`, `B(t)` are real and the same for every frequency, so `Φ_n`, `Γ_n`
//! are tabulated once per case, by RK4 itself on unit states and unit inputs
//! (`tabulate`). Every frequency's step is then a dense product over the
//! states the step couples, which runs at the machine's multiply–add rate
//! instead of the sparse operator's load-bound one, and gives RK4's result
//! to rounding (the map is the RK4 step, evaluated in another order) for
//! the input interpolated at the stride's nodes, itself within `1e-15` of
//! the input (below).
//!
//! A map may cover several output intervals as well as one: a stride of
//! `STRIDE` intervals (`SERIES_STRIDE` for the perturbation series)
//! costs the same dense product per lane as a single
//! interval, and only the outputs are needed at the output times inside
//! it. Those come from the state at the stride's start and the stride's
//! inputs, through the output rows composed with the map to that time
//! (`C_{n+k} [Φ | Γ]_{n→n+k}`): a few rows instead of a whole state.
//!
//! Only the wheel–rail contact carries the track into the equations, as
//! `k_c r_i + c_c ṙ_i = k_c (1 + jω c_c/k_c) r_i` for a track wave, so one
//! input per wheel and stage time suffices: the response to `r_i = 1`,
//! `ṙ_i = 0`, driven by `p_i = (1 + jω c_c/k_c) r_i` (`HarmonicInput`).
//! Over a stride that input is `p_i(t_n) e^{jωτ}` for every frequency, so
//! the stage-time columns fold onto the input at a few Chebyshev nodes of
//! the stride ([`super::nodes`]), to within `1e-15` of the input up to
//! the top of the band the maps are tabulated for: 21 nodes instead of 65
//! stage times per wheel over the exact solve's 16 ms strides at 60 Hz.
//!
//! RK4 tabulates a stride in pieces of a few intervals (its lanes are one
//! per wheel and stage time of a piece), whose maps, folded onto the
//! stride's nodes, are composed: `[Φ | Γ]_{n→n+2p} = Φ_{p} [Φ | Γ]_{n→n+p}
//! + [0 | Γ_p]`, and likewise the output rows at the output times inside.
//!
//! The output rows at a piece's inner output times are made as RK4 passes
//! them, straight from its lanes (`shifted_row`), so no map to an inner
//! time is held.
//!
//! The perturbation series' outputs are sums of order terms, each of which
//! reads its own and the lower orders' states: only the output times whose
//! terms its convergence figures read keep a row per term
//! (`keeps_terms`); at the others each output's terms are
//! summed into one row before they are composed, which reads every state
//! once (1130 instead of 2640 multiply–adds per lane on the paper case).
//!
//! The perturbation series' maps are block lower-triangular Toeplitz over
//! its orders, and so are their products: only the first block column of
//! a product is summed, the others are copies of it.
//!
//! The maps' sparsity is found, not assumed: the states are grouped into
//! the connected components of each map's nonzero pattern (a span with no
//! wheel on it is a set of free oscillators, two states each), rows are
//! packed in panels of up to [`panel_rows`] rows within a component, and each
//! panel lists only the operand rows it reads.
//!
//! The stepping reads one block of lanes from many state rows at once, so
//! its buffers' rows are an odd number of cache lines apart (`row_stride`):
//! at 32 frequencies' 64 lanes, 8 lines, every row's block fell into the
//! same 16 of L1's 64 sets.

use nalgebra::{DMatrix, DVector};
use num_complex::Complex64;
use std::f64::consts::PI;

use super::Method;
use super::block_basis::BlockBasis;
use super::frf::StageSource;
use super::nodes;
use super::rk4::{Rk4, Staged};
use super::schedule::{Schedule, Substep};
use crate::model::operator::{BLOCK, per_block, row_mut};
use crate::model::{Configuration, Excitation, Observable, System};
use crate::simd::Lines;

/// Rows per panel of the product kernel on the CPU it runs on: six rows
/// of a 16-lane block are twelve of AVX-512's 32 registers (two loads per
/// six multiply–adds); with AVX2's 16 registers, six rows (24
/// accumulators) spill and three (12) do not — measured on a Zen 1 EPYC,
/// 3 rows instead of 6 took the paper case's exact stepping from 700 to
/// 587 ms and perturbation order 2's from 6.18 to 4.82 s (BENCHMARKS.md);
/// with the block basis, 2 rows gave 718 ms / 4.81 s and 4 rows 617 ms /
/// 4.42 s against 3 rows' 582 ms / 3.79 s.
pub fn panel_rows() -> usize {
    if crate::simd::has_avx512() { 6 } else { 3 }
}

/// Whether the stepping runs blocks of
/// [`WIDE_BLOCK`](crate::model::operator::WIDE_BLOCK) lanes (AVX-512: a panel's
/// six rows of 32 lanes are 24 of its 32 registers, and every coefficient
/// loaded serves four multiply–adds instead of two). Measured on a
/// 2-core AVX-512 Xeon, 32 lanes instead of 16 took perturbation order 2's
/// stepping from 851–853 ms to 736–764 ms on one thread and from 424–442
/// ms to 379–384 ms on two (BENCHMARKS.md). With AVX2's 16 registers the
/// accumulators would spill, so there it stays at [`BLOCK`].
fn wide_blocks() -> bool {
    crate::simd::has_avx512()
}

/// One panel: `n_rows` destination rows, summed over its tiles.
#[derive(Debug, Clone, Copy, PartialEq)]
struct PanelHead {
    rows: u32,
    n_rows: u32,
    tiles: u32,
    n_tiles: u32,
    /// The largest operand row of its tiles (bounds the kernel's reads).
    max_op: u32,
}

/// The operand rows of one panel within one block of columns, and their
/// coefficients (`n_ops × n_rows`, operand-major).
#[derive(Debug, Clone, Copy, PartialEq)]
struct TileHead {
    n_rows: u32,
    ops: u32,
    n_ops: u32,
    coef: u32,
}

/// Tiles, stored once however many maps of one tabulating thread use
/// them ([`Interner`]): the time-invariant parts of the maps (the free
/// oscillators of unloaded spans, the perturbation's order-to-same-order
/// blocks `C̄, K̄`) are the same bits in every stride of the same
/// substeps.
#[derive(Debug, Clone, Default, PartialEq)]
pub(crate) struct Pool {
    tiles: Vec<TileHead>,
    ops: Vec<u32>,
    coef: Vec<f64>,
}

impl Pool {
    fn push(&mut self, n_rows: usize, ops: &[u32], coef: &[f64]) -> u32 {
        self.tiles.push(TileHead {
            n_rows: n_rows as u32,
            ops: self.ops.len() as u32,
            n_ops: ops.len() as u32,
            coef: self.coef.len() as u32,
        });
        self.ops.extend_from_slice(ops);
        self.coef.extend_from_slice(coef);
        (self.tiles.len() - 1) as u32
    }

    #[inline(always)]
    fn tile(&self, t: u32) -> (&TileHead, &[u32], &[f64]) {
        let h = &self.tiles[t as usize];
        let ops = &self.ops[h.ops as usize..][..h.n_ops as usize];
        let coef = &self.coef[h.coef as usize..][..(h.n_ops * h.n_rows) as usize];
        (h, ops, coef)
    }

    fn bytes(&self) -> usize {
        self.coef.len() * 8 + self.ops.len() * 4 + self.tiles.len() * 16
    }

    /// Empties the pool, keeping its buffers for the next map.
    fn clear(&mut self) {
        self.tiles.clear();
        self.ops.clear();
        self.coef.clear();
    }
}

/// Bits of a tile's index ([`Pools::tile`]) that number it within its
/// pool; the bits above them name the pool.
const POOL_SHIFT: u32 = 24;

/// The bits of a tile's index below [`POOL_SHIFT`].
const TILE_MASK: u32 = (1 << POOL_SHIFT) - 1;

/// Tabulating threads at most: one pool each, named by the bits of a tile
/// index above [`POOL_SHIFT`].
const MAX_POOLS: usize = 1 << (32 - POOL_SHIFT);

/// The tiles of every map of a case: one [`Pool`] per tabulating thread,
/// tile `t` the tile `t mod 2^POOL_SHIFT` of pool `t >> POOL_SHIFT`.
#[derive(Debug, Clone, Default, PartialEq)]
pub(crate) struct Pools(Vec<Pool>);

impl Pools {
    #[inline(always)]
    fn tile(&self, t: u32) -> (&TileHead, &[u32], &[f64]) {
        self.0[(t >> POOL_SHIFT) as usize].tile(t & TILE_MASK)
    }

    fn bytes(&self) -> usize {
        self.0.iter().map(Pool::bytes).sum()
    }
}

/// A [`Pool`] being filled from many maps, each distinct tile once: one
/// per tabulating thread, so that no thread waits for another's copies
/// (the first touch of a case's tens of megabytes of tiles was made under
/// a shared lock). A tile several threads meet is stored by each: 0.9 MB
/// more per extra thread on the paper case's order-2 maps (67 MB).
struct Interner {
    /// Its pool's number in [`Pools`].
    id: u32,
    pool: Pool,
    seen: std::collections::HashMap<u64, Vec<u32>>,
}

impl Interner {
    fn new(id: usize) -> Self {
        assert!(id < MAX_POOLS, "at most {MAX_POOLS} tabulating threads");
        Interner {
            id: id as u32,
            pool: Pool::default(),
            seen: std::collections::HashMap::new(),
        }
    }

    /// Moves `packed`'s tiles (in its own `local` pool) into this
    /// interner's pool, reusing equal ones; the tiles' indices are then
    /// those of [`Pools::tile`].
    fn intern(&mut self, mut packed: Packed, local: &Pool) -> Packed {
        use std::hash::{Hash, Hasher};
        for t in &mut packed.tiles {
            let (h, ops, coef) = local.tile(*t);
            // Hashing the sizes and a few operands and coefficients tells
            // tiles apart well enough; candidates are compared in full.
            let mut hasher = std::collections::hash_map::DefaultHasher::new();
            (h.n_rows, ops.len()).hash(&mut hasher);
            ops.iter()
                .take(4)
                .chain(ops.iter().rev().take(4))
                .for_each(|o| o.hash(&mut hasher));
            let ends = coef.iter().take(8).chain(coef.iter().rev().take(8));
            ends.for_each(|c| c.to_bits().hash(&mut hasher));
            let key = hasher.finish();
            let same = |&u: &u32| {
                let (hu, ou, cu) = self.pool.tile(u);
                hu.n_rows == h.n_rows
                    && ou == ops
                    && cu.iter().zip(coef).all(|(a, b)| a.to_bits() == b.to_bits())
            };
            let found = self
                .seen
                .get(&key)
                .and_then(|c| c.iter().copied().find(same));
            let u = match found {
                Some(u) => u,
                None => {
                    let u = self.pool.push(h.n_rows as usize, ops, coef);
                    assert!(u <= TILE_MASK, "fewer than 2^{POOL_SHIFT} tiles a pool");
                    self.seen.entry(key).or_default().push(u);
                    u
                }
            };
            *t = (self.id << POOL_SHIFT) | u;
        }
        packed
    }
}

/// Rows of a linear map packed for [`Packed::apply`]: `out[row] = Σ coef ·
/// x[op]` over each panel's tiles and their operand lists, in list order.
#[derive(Debug, Clone, Default, PartialEq)]
pub(crate) struct Packed {
    panels: Vec<PanelHead>,
    rows: Vec<u32>,
    /// Per panel, its tiles' indices: in the [`Pool`] it was packed into,
    /// then, once interned, in [`Pools`] (the pool in the high bits).
    tiles: Vec<u32>,
    /// Multiply–adds per lane.
    work: usize,
}

impl Packed {
    /// Packs the dense `n_rows × n_cols` matrix `m` (row-major) into `pool`.
    /// Row `r` goes to destination row `r`, column `c` reads operand
    /// row `op_of[c]`; rows are grouped by `groups` (each a list of row
    /// indices) into panels, each panel's columns by `block[c]` into tiles,
    /// and exact zeros are skipped.
    fn new(
        m: &[f64],
        n_cols: usize,
        op_of: &[u32],
        groups: &[Vec<usize>],
        block: &[u32],
        pool: &mut Pool,
    ) -> Self {
        let nz = Nonzeros::new(m, groups.iter().map(Vec::len).sum(), n_cols);
        let n_blocks = block.iter().max().map_or(0, |&b| b as usize + 1);
        let mut p = Packed::default();
        let panel = panel_rows();
        let mut seen = vec![0u64; nz.words];
        let mut by_block: Vec<Vec<usize>> = vec![Vec::new(); n_blocks];
        let (mut ops, mut coef) = (Vec::new(), Vec::new());
        for g in groups {
            for chunk in g.chunks(panel) {
                seen.fill(0);
                for &r in chunk {
                    for (s, &w) in seen.iter_mut().zip(nz.row(r)) {
                        *s |= w;
                    }
                }
                by_block.iter_mut().for_each(Vec::clear);
                for c in Nonzeros::columns(&seen) {
                    by_block[block[c] as usize].push(c);
                }
                let mut head = PanelHead {
                    rows: p.rows.len() as u32,
                    n_rows: chunk.len() as u32,
                    tiles: p.tiles.len() as u32,
                    n_tiles: 0,
                    max_op: 0,
                };
                for cols in by_block.iter().filter(|c| !c.is_empty()) {
                    ops.clear();
                    coef.clear();
                    for &c in cols {
                        ops.push(op_of[c]);
                        coef.extend(chunk.iter().map(|&r| m[r * n_cols + c]));
                        head.max_op = head.max_op.max(op_of[c]);
                    }
                    p.tiles.push(pool.push(chunk.len(), &ops, &coef));
                    head.n_tiles += 1;
                    p.work += coef.len();
                }
                p.panels.push(head);
                p.rows.extend(chunk.iter().map(|&r| r as u32));
            }
        }
        p
    }

    fn bytes(&self) -> usize {
        (self.rows.len() + self.tiles.len()) * 4 + self.panels.len() * 20
    }

    /// Destination rows.
    fn n_rows(&self) -> usize {
        self.rows.len()
    }

    /// `out[row] = Σ coef · x[op]` for lanes `first .. first + W`: rows of
    /// stride `stride` in `x` and `out_stride` in `out`, the tiles in `pool`.
    #[inline(always)]
    fn apply<const W: usize>(
        &self,
        pool: &Pools,
        x: &[f64],
        stride: usize,
        out: &mut [f64],
        out_stride: usize,
        first: usize,
    ) {
        let s = (stride, out_stride);
        for p in &self.panels {
            match p.n_rows {
                6 => self.panel::<6, W>(pool, p, x, out, s, first),
                5 => self.panel::<5, W>(pool, p, x, out, s, first),
                4 => self.panel::<4, W>(pool, p, x, out, s, first),
                3 => self.panel::<3, W>(pool, p, x, out, s, first),
                2 => self.panel::<2, W>(pool, p, x, out, s, first),
                _ => self.panel::<1, W>(pool, p, x, out, s, first),
            }
        }
    }

    #[inline(always)]
    fn panel<const R: usize, const W: usize>(
        &self,
        pool: &Pools,
        p: &PanelHead,
        x: &[f64],
        out: &mut [f64],
        (stride, out_stride): (usize, usize),
        first: usize,
    ) {
        let x = &x[first..];
        // Every operand row of the panel is at most `max_op`, so one check
        // here covers the reads of the loop (whose per-operand checks would
        // otherwise cost a third of its instructions).
        assert!(
            (p.max_op as usize) * stride + W <= x.len(),
            "operand rows in the buffer"
        );
        let mut acc = [[0.0f64; W]; R];
        for &t in &self.tiles[p.tiles as usize..][..p.n_tiles as usize] {
            let (h, ops, coef) = pool.tile(t);
            debug_assert_eq!(h.n_rows as usize, R);
            debug_assert!(ops.iter().all(|&o| o <= p.max_op), "the panel's own tile");
            let (coef, _) = coef.as_chunks::<R>();
            for (&o, c) in ops.iter().zip(coef) {
                // SAFETY: `o <= max_op`, checked against `x.len()` above:
                // `max_op` is that of the panel's tiles as packed, which
                // `pool.tile` finds in the pool its index names (the
                // interner that numbered it, [`Interner::intern`]).
                let xr: &[f64; W] = unsafe { &*x.as_ptr().add(o as usize * stride).cast() };
                for r in 0..R {
                    for l in 0..W {
                        acc[r][l] = c[r].mul_add(xr[l], acc[r][l]);
                    }
                }
            }
        }
        let rows = &self.rows[p.rows as usize..][..R];
        let out = &mut out[first..];
        for r in 0..R {
            *row_mut::<W>(out, rows[r] as usize, out_stride) = acc[r];
        }
    }
}

/// The map of one stride of output intervals ([`stride_of`] its method,
/// fewer at the end), and the output rows at the output times inside it.
#[derive(Debug, Clone, PartialEq)]
struct StepMap {
    /// Index of the stride's input-time offsets in [`StepMaps::patterns`].
    pattern: usize,
    map: Packed,
    /// Per output time inside the stride, its output rows from the state
    /// at the stride's start and the stride's inputs.
    inner: Vec<Packed>,
}

/// `out = on_state · T` for the output rows `on_state` (`rows` of
/// `stride`, their first `states` entries on the state), row `s` of `T`
/// written into `row` by `row_of(s, row)`: each entry summed over the
/// states in order, plain products, zeros skipped. A row of `T` is made
/// once for all the rows that read it (an output reads only a few
/// states, in the natural basis, so only those rows of `T` are made).
#[allow(clippy::too_many_arguments)]
fn compose_rows(
    on_state: &[f64],
    rows: usize,
    stride: usize,
    states: usize,
    mut row_of: impl FnMut(usize, &mut [f64]),
    row: &mut [f64],
    out: &mut [f64],
) {
    // Compiled for the CPU's widest vectors: each entry's sum is the same
    // plain products in the same order on every path.
    crate::simd::widest(
        #[inline(always)]
        || {
            let cols = row.len();
            out.fill(0.0);
            for s in 0..states {
                let read = |r: usize| on_state[r * stride + s];
                if (0..rows).all(|r| read(r) == 0.0) {
                    continue;
                }
                row_of(s, row);
                for (r, out) in out.chunks_exact_mut(cols).take(rows).enumerate() {
                    let c = read(r);
                    if c != 0.0 {
                        out.iter_mut().zip(&*row).for_each(|(o, &x)| *o += c * x);
                    }
                }
            }
        },
    )
}

impl StepMap {
    /// Output intervals it covers: one more than its inner output times.
    fn intervals(&self) -> usize {
        self.inner.len() + 1
    }
}

/// How a stacked state is made of equal blocks (see [`Tabulable::blocks`]):
/// `dofs` DOFs in blocks of `per`, the `u` rows of every block first.
#[derive(Debug, Clone, Copy)]
struct Stacking {
    dofs: usize,
    per: usize,
}

impl Stacking {
    /// The block of state row (or column) `c`.
    fn block_of(&self, c: usize) -> usize {
        (c % self.dofs) / self.per
    }
}

/// `next · acc` into `out`, for maps of `cols` columns, states first:
/// `next`'s `rows × cols` from the state and inputs at a piece's start,
/// `acc`'s `states × cols` from the stride's start to that piece's start,
/// both over the stride's input columns and block lower-triangular over
/// the blocks of `stacking` (a state row of block `b` reads the states of
/// blocks `0 ..= b` only). Each entry is the plain sum over `next`'s
/// nonzero states in ascending order, plain products (the same bits on
/// every CPU; the maps are sparse where spans carry no wheel), made in
/// register tiles of [`CHAIN_ROWS`] rows ([`Taps`]); the states whose
/// `acc` row holds zeros in a column are not summed there, which leaves
/// the sums' bits as they are.
///
/// With `toeplitz` (`next` a step map, block Toeplitz as [`shifted_map`]
/// makes them, and so their product), only block 0's state columns are
/// summed, and block `b`'s are block 0's of the rows `b` blocks up.
fn chain(
    next: &[f64],
    acc: &[f64],
    rows: usize,
    cols: usize,
    stacking: Stacking,
    toeplitz: bool,
    out: &mut Vec<f64>,
) {
    // Compiled for the CPU's widest vectors (the same plain products in
    // the same order on every path).
    crate::simd::widest(
        #[inline(always)]
        || {
            let (states, per, dofs) = (2 * stacking.dofs, stacking.per, stacking.dofs);
            let out = zeroed(out, rows * cols);
            // Column ranges, each with the state rows of `acc` that reach
            // it (an `acc` row of block b holds zeros left of block b's
            // columns): block j's `u` and `v` columns read the rows of
            // blocks `j ..`, the inputs every state row.
            let mut ranges = Vec::new();
            let top = if toeplitz { 1 } else { dofs / per };
            for j in 0..top {
                let reach = [j * per..dofs, dofs + j * per..states];
                ranges.push((j * per..(j + 1) * per, reach.clone()));
                ranges.push((dofs + j * per..dofs + (j + 1) * per, reach));
            }
            ranges.push((states..cols, [0..dofs, dofs..states]));
            let wide = crate::simd::has_avx512();
            let full = rows / CHAIN_ROWS * CHAIN_ROWS;
            let mut taps = Vec::new();
            for r in (0..full).step_by(CHAIN_ROWS) {
                let t = Taps::<CHAIN_ROWS>::gather(next, cols, states, r, &mut taps);
                for (range, reach) in &ranges {
                    t.product(acc, cols, r, range.clone(), reach, wide, out);
                }
            }
            let mut taps = Vec::new();
            for r in full..rows {
                let t = Taps::<1>::gather(next, cols, states, r, &mut taps);
                for (range, reach) in &ranges {
                    t.product(acc, cols, r, range.clone(), reach, wide, out);
                }
            }
            for (dst, src) in out.chunks_exact_mut(cols).zip(next.chunks_exact(cols)) {
                for (d, &g) in dst[states..].iter_mut().zip(&src[states..]) {
                    *d += g;
                }
            }
            if toeplitz {
                for r in 0..rows {
                    for b in 1..=stacking.block_of(r) {
                        let from = (r - b * per) * cols;
                        for half in [0, stacking.dofs] {
                            let to = r * cols + half + b * per;
                            out.copy_within(from + half..from + half + per, to);
                        }
                    }
                }
            }
        },
    )
}

/// Rows of `next` [`chain`] sums at once: one load of an `acc` entry
/// serves them all.
const CHAIN_ROWS: usize = 4;

/// The nonzero state columns of `R` rows of [`chain`]'s `next` (states a
/// row of them reads), ascending, with the rows' entries there: the taps
/// every column of their product sums over.
struct Taps<'a, const R: usize> {
    taps: &'a [(usize, [f64; R])],
}

impl<'a, const R: usize> Taps<'a, R> {
    /// Rows `r .. r + R` of `next` (`cols` columns, `states` state ones),
    /// into the reused `buf`.
    #[inline(always)]
    fn gather(
        next: &[f64],
        cols: usize,
        states: usize,
        r: usize,
        buf: &'a mut Vec<(usize, [f64; R])>,
    ) -> Self {
        let rows: [&[f64]; R] = std::array::from_fn(|q| &next[(r + q) * cols..][..states]);
        buf.clear();
        buf.extend(
            (0..states)
                .map(|s| (s, std::array::from_fn(|q| rows[q][s])))
                .filter(|(_, g): &(usize, [f64; R])| g.iter().any(|&g| g != 0.0)),
        );
        Taps { taps: buf }
    }

    /// Rows `r .. r + R` of `next · acc` in the columns `range` into `out`,
    /// each entry summed over the taps in the `acc` rows `reach` in
    /// ascending order from zero: 16 (with `wide`) or 8 columns at a time
    /// in registers. A state no row reads is skipped: its zeros would add
    /// signed zeros to sums that start at `+0`, which leaves their bits as
    /// they are, so the sums are those of every state in order.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn product(
        &self,
        acc: &[f64],
        cols: usize,
        r: usize,
        range: std::ops::Range<usize>,
        reach: &[std::ops::Range<usize>; 2],
        wide: bool,
        out: &mut [f64],
    ) {
        let part = |p: &std::ops::Range<usize>| {
            let from = self.taps.partition_point(|t| t.0 < p.start);
            let to = self.taps.partition_point(|t| t.0 < p.end);
            &self.taps[from..to]
        };
        let taps = [part(&reach[0]), part(&reach[1])];
        match (wide, range.len()) {
            (true, 16..) => Self::columns::<16>(&taps, acc, cols, r, range, out),
            (_, 8..) => Self::columns::<8>(&taps, acc, cols, r, range, out),
            _ => Self::columns::<1>(&taps, acc, cols, r, range, out),
        }
    }

    /// [`Self::product`] in tiles of `C` columns ([`tile_starts`]).
    #[inline(always)]
    fn columns<const C: usize>(
        taps: &[&[(usize, [f64; R])]; 2],
        acc: &[f64],
        cols: usize,
        r: usize,
        range: std::ops::Range<usize>,
        out: &mut [f64],
    ) {
        for at in tile_starts(range, C) {
            let mut sum = [[0.0; C]; R];
            for &(s, g) in taps.iter().flat_map(|t| t.iter()) {
                let a: [f64; C] = acc[s * cols + at..][..C]
                    .try_into()
                    .expect("a tile's columns");
                for q in 0..R {
                    for t in 0..C {
                        sum[q][t] += g[q] * a[t];
                    }
                }
            }
            for (q, sum) in sum.iter().enumerate() {
                out[(r + q) * cols + at..][..C].copy_from_slice(sum);
            }
        }
    }
}

/// The first columns of tiles of `width` covering `range` (none if it is
/// empty; at least `width` long otherwise): whole tiles from its start,
/// and for the last columns a whole tile that overlaps the one before
/// (its sums made again, with the same bits).
fn tile_starts(range: std::ops::Range<usize>, width: usize) -> impl Iterator<Item = usize> {
    let last = range.end.saturating_sub(width);
    range.step_by(width).map(move |c| c.min(last))
}

/// Output intervals per tabulated map of the exact solve. A map over
/// several intervals costs the same state product per lane as one, its
/// inputs are the stride's Chebyshev nodes (`super::nodes`: 21 at the
/// paper's 60 Hz over 16 ms, against 65 stage times), and the output times
/// inside it are read from the state at its start and those inputs, a few
/// rows each. Measured on the paper case (BENCHMARKS.md, session 10):
/// 4 / 8 / 12 / 16 / 20 / 24 / 32 intervals took 446 / 385 / 362 / 339 /
/// 340 / 373 / 396 ms; the inner output rows, which read every node,
/// outgrow the saved state products past 20.
const STRIDE: usize = 16;

/// Output intervals the exact solve's tabulation runs through RK4 at a
/// time: a stride's map is composed from its pieces' (`chain`), so that
/// the tabulation's lanes (one per wheel and stage time of a piece) do not
/// grow with the stride.
const PIECE: usize = 4;

/// Output intervals per tabulated map of the perturbation series, and per
/// piece of it tabulated by RK4 (see `STRIDE`, `PIECE`). Its state part
/// (dense over every order's states) is a larger share of the work, and
/// composing its pieces costs more (measured, order 2, whole solve: 6 / 6
/// 2.17 s, 12 / 6 2.02 s, 12 / 4 2.04 s, 16 / 8 2.05 s, 18 / 6 2.04 s,
/// 24 / 6 2.13 s).
const SERIES_STRIDE: usize = 12;
const SERIES_PIECE: usize = 6;

/// The stride of `method`'s maps: what [`tabulate`] builds them with and
/// [`tabulation_pays`] costs them at.
pub(crate) fn stride_of(method: Method) -> usize {
    match method {
        Method::Exact => STRIDE,
        Method::Perturbation { .. } => SERIES_STRIDE,
    }
}

/// Whether the maps of `method` give every block's term of the outputs at
/// the output time `n` inside a stride: for the perturbation series, at
/// the output times its convergence figures read
/// ([`super::perturbation::figures_read`]; the strides' starts and the
/// last output time have every term anyway). At the others each output is
/// one row, the sum of its terms.
pub(crate) fn keeps_terms(method: Method, n: usize) -> bool {
    match method {
        Method::Exact => true,
        Method::Perturbation { .. } => super::perturbation::figures_read(n),
    }
}

// The strides' starts are among the output times the figures read.
const _: () = assert!(SERIES_STRIDE.is_multiple_of(super::perturbation::TERMS_EVERY));

/// Output intervals `method`'s tabulation runs through RK4 at a time.
fn piece_of(method: Method) -> usize {
    match method {
        Method::Exact => PIECE,
        Method::Perturbation { .. } => SERIES_PIECE,
    }
}

/// The tabulated maps of one case: per stride of output intervals the state
/// map and the rows of the output times inside it, and the output rows at
/// `t_0` and at each stride's end.
///
/// Operand rows of the lane buffers: the states `0 .. states` (`u` rows,
/// then `v` rows, of the possibly stacked system), then the stride's
/// inputs (`states + j·wheels + i`: wheel `i` at the stride's input time
/// `j`, a Chebyshev node or, where those are fewer, a stage time), then the
/// inputs at the output time (`states + max_inputs + i`).
#[derive(Debug, Clone, PartialEq)]
pub struct StepMaps {
    dofs: usize,
    /// DOFs per block of the stacked state.
    per_block: usize,
    /// With a [`BlockBasis`], its `V⁻¹`: the state rows hold each block's
    /// coordinates in that basis ([`coordinate_row`]).
    v_inv: Option<DMatrix<f64>>,
    states: usize,
    wheels: usize,
    max_inputs: usize,
    output_rows: usize,
    /// Distinct input-time offsets `τ_j − t_n` of the strides (`t_n` the
    /// stride's start): their nodes, or their stage times.
    patterns: Vec<Vec<f64>>,
    steps: Vec<StepMap>,
    /// The output rows at each stride's start, then at the last time.
    outputs: Vec<Packed>,
    /// The tiles of every map, a pool per tabulating thread.
    pool: Pools,
    step: f64,
    /// The highest angular frequency the strides' input nodes carry
    /// ([`super::nodes`]).
    max_omega: f64,
}

/// A harmonic-input system whose maps [`tabulate`] can tabulate: a
/// [`Staged`] system driven by [`UnitStages`], with its outputs.
pub(crate) trait Tabulable {
    type System: Staged;
    /// The system RK4 advances.
    fn staged(&mut self) -> &mut Self::System;
    /// DOFs of the (stacked) state.
    fn dofs(&self) -> usize;
    /// Equal blocks the stacked state is made of (its orders). The system
    /// must be block lower-triangular Toeplitz over them: block `k` obeys
    /// the same homogeneous equations as block 0, driven only by block
    /// `k − 1` and (block 0 only) by the track. The response to a unit
    /// state in block `b` is then that to the same unit state in block 0
    /// moved down by `b` blocks, so only block 0 is integrated; and a
    /// map's columns are tiled by block, so that blocks equal in every
    /// interval are stored once.
    fn blocks(&self) -> usize {
        1
    }
    fn units(&mut self) -> &mut UnitStages;
    /// Whether each block's homogeneous equations are time-invariant (the
    /// perturbation series' averaged system), so that one basis
    /// ([`BlockBasis`]) makes the order-to-same-order blocks of every map
    /// block diagonal.
    fn invariant_blocks(&self) -> bool {
        false
    }
    /// Rows of [`Self::outputs`]: with several [`Self::blocks`], groups of
    /// that many, row `k` of a group the same output's block-`k` term. The
    /// output rows must be block Toeplitz as the state is: row `k` reads
    /// blocks `k` and `k − 1` through the same coefficients for every `k`
    /// (and the track only at `k = 0`), so that the rows' response to
    /// block 0's states gives them all.
    fn output_rows(&self) -> usize;
    /// The outputs of every lane at output time `t` (configured at `side`)
    /// into `out[row * lanes + l]`, the track input of lane `l` being
    /// `exc`'s (`r`, `ṙ`).
    #[allow(clippy::too_many_arguments)]
    fn outputs(
        &mut self,
        t: f64,
        side: f64,
        u: &[f64],
        v: &[f64],
        exc: Excitation<'_>,
        lanes: usize,
        out: &mut [f64],
    );
}

/// A system on unit inputs with the work space its outputs need: what
/// [`tabulate`] tabulates (the exact system or the perturbation series).
pub(crate) struct UnitSystem<'a, X> {
    pub system: X,
    pub observables: &'a [Observable],
    pub cfg: Configuration,
    pub scratch: Vec<f64>,
    /// Accelerations and contact forces of the output lanes, kept between
    /// output times.
    pub a: Vec<f64>,
    pub forces: Vec<f64>,
}

impl<'a, X> UnitSystem<'a, X> {
    pub fn new(sys: &System, system: X, observables: &'a [Observable], scratch: Vec<f64>) -> Self {
        UnitSystem {
            system,
            observables,
            cfg: sys.new_configuration(),
            scratch,
            a: Vec::new(),
            forces: Vec::new(),
        }
    }
}

/// `buf` as `len` zeros, reusing its allocation.
pub(crate) fn zeroed(buf: &mut Vec<f64>, len: usize) -> &mut [f64] {
    buf.clear();
    buf.resize(len, 0.0);
    buf
}

/// Unit track inputs: at each stage time, `r_i = 1` on the lane of wheel
/// `i` and that time, zero elsewhere; `ṙ = 0`.
#[derive(Debug, Clone)]
pub(crate) struct UnitStages {
    cfg: [Configuration; 3],
    r: [Vec<f64>; 3],
    /// The stage-time index whose unit inputs `r[k]` holds, if any: only
    /// those entries are cleared for the next stage.
    set: [Option<usize>; 3],
    zero: Vec<f64>,
    lanes: usize,
    first_input: usize,
    wheels: usize,
    times: Vec<f64>,
    tol: f64,
}

impl UnitStages {
    pub fn new(sys: &System, step: f64) -> Self {
        UnitStages {
            cfg: std::array::from_fn(|_| sys.new_configuration()),
            r: std::array::from_fn(|_| Vec::new()),
            set: [None; 3],
            zero: Vec::new(),
            lanes: 0,
            first_input: 0,
            wheels: sys.n_wheels(),
            times: Vec::new(),
            tol: TIME_TOL * step,
        }
    }

    /// Lanes `first_input + j·wheels + i` carry wheel `i`'s unit input at
    /// `times[j]`.
    fn reset(&mut self, lanes: usize, first_input: usize, times: &[f64]) {
        let len = self.wheels * lanes;
        for r in &mut self.r {
            r.clear();
            r.resize(len, 0.0);
        }
        self.set = [None; 3];
        self.zero.clear();
        self.zero.resize(len, 0.0);
        self.lanes = lanes;
        self.first_input = first_input;
        self.times.clear();
        self.times.extend_from_slice(times);
    }
}

impl StageSource for UnitStages {
    fn prepare(&mut self, sys: &System, k: usize, t: f64, side: f64) {
        sys.configure(t, side, &mut self.cfg[k]);
        let j =
            stage_index(&self.times, t, self.tol).expect("every stage time is one of the stride's");
        let (lanes, w) = (self.lanes, self.wheels);
        let r = &mut self.r[k];
        let at = |i: usize, j: usize| i * lanes + self.first_input + j * w + i;
        if let Some(p) = self.set[k].replace(j) {
            (0..w).for_each(|i| r[at(i, p)] = 0.0);
        }
        (0..w).for_each(|i| r[at(i, j)] = 1.0);
    }

    #[inline(always)]
    fn stage(&self, k: usize) -> (&Configuration, Excitation<'_>) {
        (
            &self.cfg[k],
            Excitation {
                r: Some(&self.r[k]),
                r_dot: Some(&self.zero),
                stride: self.lanes,
                static_loads: false,
            },
        )
    }
}

/// Stage times closer than this many output steps are one input.
const TIME_TOL: f64 = 1e-9;

/// Where `t` is among the stage times `times` (within `tol`).
fn stage_index(times: &[f64], t: f64, tol: f64) -> Option<usize> {
    times.iter().position(|&s| (s - t).abs() <= tol)
}

/// The distinct stage times of a run of substeps (an interval or a
/// stride), in order.
fn stage_times(interval: &[Substep], tol: f64) -> Vec<f64> {
    let mut ts: Vec<f64> = Vec::with_capacity(2 * interval.len() + 1);
    for s in interval {
        for t in [s.t, s.t + 0.5 * s.h, s.t + s.h] {
            if ts.last().is_none_or(|&l| (l - t).abs() > tol) {
                ts.push(t);
            }
        }
    }
    ts
}

/// The strides of `stride` intervals of `schedule` (the last may be
/// shorter), with the distinct stage times of each.
fn strides(
    schedule: &Schedule,
    stride: usize,
    tol: f64,
) -> Vec<(std::ops::Range<usize>, Vec<f64>)> {
    let n_steps = schedule.intervals.len();
    (0..n_steps)
        .step_by(stride)
        .map(|n| {
            let r = n..(n + stride).min(n_steps);
            let times = stage_times(&schedule.intervals[r.clone()].concat(), tol);
            (r, times)
        })
        .collect()
}

/// `n` rounded up to whole blocks, so that tabulation runs full blocks only.
fn padded(n: usize) -> usize {
    n.div_ceil(BLOCK) * BLOCK
}

/// Row stride (in lanes) of the stepping's state buffers for `lanes`
/// lanes: whole cache lines, an odd number of them. The kernel reads a
/// block of lanes from many rows at once; at a stride of a multiple of four
/// lines those rows fall into a quarter of L1's sets and evict each other.
fn row_stride(lanes: usize) -> usize {
    const LINE: usize = 8;
    (lanes.div_ceil(LINE) | 1) * LINE
}

/// Row of the state of block `k` (of `per` DOFs) holding its basis
/// coordinate `j` (`u` coordinates first, then `v`), in a stacked state of
/// `dofs` DOFs whose `u` rows come first: also the map column of that
/// coordinate.
fn coordinate_row(dofs: usize, per: usize, k: usize, j: usize) -> usize {
    if j < per {
        k * per + j
    } else {
        dofs + k * per + j - per
    }
}

/// The states of the basis vectors (the columns of `basis`, `2·per` rows;
/// unit vectors without one) of blocks `0 .. blocks` of a stacked state of
/// `dofs` DOFs, one per lane: block `k`'s `u` coordinate `j` on lane
/// `k·per + j`, its `v` coordinates after all blocks' `u` ones (lane
/// `blocks·per + k·per + j`). Into reused buffers of `lanes` lanes.
#[allow(clippy::too_many_arguments)]
fn unit_states_into(
    dofs: usize,
    per: usize,
    blocks: usize,
    basis: Option<&DMatrix<f64>>,
    lanes: usize,
    u: &mut Lines,
    v: &mut Lines,
) {
    for x in [&mut *u, &mut *v] {
        x.fill_zeros(dofs * lanes);
    }
    for k in 0..blocks {
        for j in 0..2 * per {
            // The lanes are laid out as the rows of a state of `blocks` blocks.
            let lane = coordinate_row(blocks * per, per, k, j);
            for i in 0..2 * per {
                let value = match basis {
                    Some(b) => b[(i, j)],
                    None => f64::from(u8::from(i == j)),
                };
                let (x, d) = match i < per {
                    true => (&mut *u, i),
                    false => (&mut *v, i - per),
                };
                x[(k * per + d) * lanes + lane] = value;
            }
        }
    }
}

/// The dense map (`states` rows of `n_cols`, state columns then inputs)
/// of a block lower-triangular Toeplitz system (see
/// [`Tabulable::blocks`]) from its RK4 run on block 0's basis states
/// ([`unit_states_into`] with one block) and the inputs after them: rows
/// `u`, `v` of `dofs` DOFs, `lanes` apart.
#[allow(clippy::too_many_arguments)]
fn shifted_map(
    u: &[f64],
    v: &[f64],
    dofs: usize,
    per_block: usize,
    lanes: usize,
    n_cols: usize,
    m: &mut Vec<f64>,
) {
    let states = 2 * dofs;
    // Every entry is written below: the old contents need no clearing.
    m.resize(states * n_cols, 0.0);
    for (r, dst) in m.chunks_exact_mut(n_cols).enumerate() {
        shifted_row(u, v, dofs, per_block, lanes, r, dst);
    }
}

/// Row `r` of [`shifted_map`]'s map into `dst` (its `n_cols` entries).
fn shifted_row(
    u: &[f64],
    v: &[f64],
    dofs: usize,
    per_block: usize,
    lanes: usize,
    r: usize,
    dst: &mut [f64],
) {
    let states = 2 * dofs;
    let (x, q) = if r < dofs { (u, r) } else { (v, r - dofs) };
    // Block b's units drive row q's block through block q/per_block − b
    // of block 0's response; the blocks above q's are zero.
    for b in 0..=q / per_block {
        let src = &x[(q - b * per_block) * lanes..];
        for unit in 0..2 {
            let c = unit * dofs + b * per_block;
            dst[c..c + per_block].copy_from_slice(&src[unit * per_block..(unit + 1) * per_block]);
        }
    }
    let above = (q / per_block + 1) * per_block;
    for unit in 0..2 {
        dst[unit * dofs + above..(unit + 1) * dofs].fill(0.0);
    }
    let n_inputs = dst.len() - states;
    dst[states..].copy_from_slice(&x[q * lanes + 2 * per_block..][..n_inputs]);
}

/// A tabulating worker's system, integrator and buffers.
struct Worker<S> {
    system: S,
    rk: Rk4,
    u: Lines,
    v: Lines,
    m: Vec<f64>,
    /// `m` with its inputs folded onto the stride's nodes.
    folded: Vec<f64>,
    /// One row of the map to the state at an inner output time.
    row: Vec<f64>,
    /// A block's rows in the basis, before they replace the natural ones.
    basis_rows: Vec<f64>,
    /// The output rows of the output maps' unit lanes at one output time.
    out_rows: Vec<f64>,
    /// The tiles of the map being packed, before they join `interner`'s.
    local: Pool,
    interner: Interner,
}

/// Rows grouped by the connected components of the nonzero pattern of the
/// `n × n_cols` matrix `m`, whose first `n` columns are the rows' own
/// states and the rest inputs. Components in order of their first row.
fn components(m: &[f64], n: usize, n_cols: usize) -> Vec<Vec<usize>> {
    fn find(p: &mut [usize], mut i: usize) -> usize {
        while p[i] != i {
            p[i] = p[p[i]];
            i = p[i];
        }
        i
    }
    let nz = Nonzeros::new(m, n, n_cols);
    let mut parent: Vec<usize> = (0..n_cols).collect();
    for r in 0..n {
        let mut root = find(&mut parent, r);
        // Column c is state c (c < n) or an input, node c either way.
        for c in Nonzeros::columns(nz.row(r)) {
            let other = find(&mut parent, c);
            if other != root {
                let (lo, hi) = (root.min(other), root.max(other));
                parent[hi] = lo;
                root = lo;
            }
        }
    }
    let mut groups: Vec<Vec<usize>> = Vec::new();
    let mut slot = vec![usize::MAX; n_cols];
    for r in 0..n {
        let root = find(&mut parent, r);
        if slot[root] == usize::MAX {
            slot[root] = groups.len();
            groups.push(Vec::new());
        }
        groups[slot[root]].push(r);
    }
    groups
}

/// The rows of the `n × n_cols` matrix `m` grouped by the set of column
/// blocks (`block[c]`) they read, groups in order of their first row: a
/// panel's rows then read the same blocks, and none pays for another's
/// (the perturbation's term rows read one or two orders each, and rows of
/// several orders in one panel would read the union).
fn rows_by_blocks(m: &[f64], n: usize, n_cols: usize, block: &[u32]) -> Vec<Vec<usize>> {
    let mut groups: Vec<(u64, Vec<usize>)> = Vec::new();
    for (r, row) in m.chunks_exact(n_cols).take(n).enumerate() {
        let mask = row
            .iter()
            .zip(block)
            .filter(|(x, _)| **x != 0.0)
            .fold(0u64, |b, (_, &k)| b | 1 << k.min(63));
        match groups.iter_mut().find(|(g, _)| *g == mask) {
            Some((_, rows)) => rows.push(r),
            None => groups.push((mask, vec![r])),
        }
    }
    groups.into_iter().map(|(_, rows)| rows).collect()
}

/// Each group of `blocks` rows of `m` (`cols` wide), summed in row order:
/// an output's sum over the blocks from its terms.
fn summed_terms(m: &[f64], blocks: usize, cols: usize) -> Vec<f64> {
    let mut out = vec![0.0; m.len() / blocks];
    for (sum, terms) in out
        .chunks_exact_mut(cols)
        .zip(m.chunks_exact(blocks * cols))
    {
        for term in terms.chunks_exact(cols) {
            sum.iter_mut().zip(term).for_each(|(s, &t)| *s += t);
        }
    }
    out
}

/// The nonzero pattern of a row-major matrix as one bit mask per row.
struct Nonzeros {
    words: usize,
    bits: Vec<u64>,
}

impl Nonzeros {
    fn new(m: &[f64], n_rows: usize, n_cols: usize) -> Self {
        let words = n_cols.div_ceil(64);
        let mut bits = vec![0u64; n_rows * words];
        for (row, out) in m
            .chunks_exact(n_cols)
            .take(n_rows)
            .zip(bits.chunks_exact_mut(words))
        {
            for (chunk, o) in row.chunks(64).zip(out.iter_mut()) {
                // A branch-free compare per entry (vectorised).
                *o = chunk
                    .iter()
                    .enumerate()
                    .fold(0u64, |b, (k, &x)| b | (u64::from(x != 0.0) << k));
            }
        }
        Nonzeros { words, bits }
    }

    fn row(&self, r: usize) -> &[u64] {
        &self.bits[r * self.words..(r + 1) * self.words]
    }

    /// The set columns of a mask, in order.
    fn columns(mask: &[u64]) -> impl Iterator<Item = usize> + '_ {
        mask.iter().enumerate().flat_map(|(w, &word)| {
            let mut b = word;
            std::iter::from_fn(move || {
                (b != 0).then(|| {
                    let k = b.trailing_zeros() as usize;
                    b &= b - 1;
                    w * 64 + k
                })
            })
        })
    }
}

/// How many times more multiply–adds per lane the model's dense estimate
/// may count than its sparse one and the maps still win. The product runs
/// at the multiply–add rate and the sparse RK4 operator is load-bound, and
/// the estimate counts whole trains as one block where the maps find
/// vehicles off the bridge apart. Calibrated on `scale_vehicles_maps`
/// against `scale_vehicles_lanes` (BENCHMARKS.md; 250 frequencies, 1 s) on
/// the AVX2 machine, where the dense product is slowest relative to the
/// lane kernel: maps 137 / 242 / 550 ms against lanes 157 / 232 / 371 ms
/// at 1 / 2 / 4 coaches: the two equal at 2 coaches, where the model
/// needs 3.4 (0.9 at 1 coach, 41 at 3, 0.6 for the paper case at 1000
/// frequencies, 14 at 100). The choice must not depend on the CPU (a
/// resumed run on another machine must take the same path), so AVX-512
/// machines, where the maps win further, use the same figure.
const DENSE_ADVANTAGE: f64 = 3.0;

/// The tabulation's cost in RK4 solves of its lanes (padded to whole
/// blocks): packing, interning and the inner output rows come on top of
/// the integration. Measured on the paper case: 105–127 ms against the
/// lane kernel's 1.23 s for 2000 lanes, i.e. 1.3–1.6 solves of its 128.
const TABULATION_OVERHEAD: f64 = 1.5;

/// The most memory the maps of one case may take (bytes).
const MAP_BUDGET: f64 = 256e6;

/// Whether the solve of `sys` over `schedule` for the frequencies
/// `freqs_hz` and `outputs` outputs by `method` runs through tabulated step
/// maps, decided from the model before any work (and so the same in a
/// resumed run, and on any CPU).
///
/// Per stride of output intervals (`STRIDE`, `SERIES_STRIDE` for the
/// series) the exact solve couples `m`
/// states (the vehicles' and those of every mode a wheel touches in it): a
/// dense product of about `m(m + inputs)` multiply–adds per lane, the
/// inputs being `wheels` times the stride's nodes or stage times,
/// whichever are fewer ([`super::nodes`]); plus, at each output time inside
/// the stride, its output rows over the state and the inputs (all the
/// nodes, or on average half the stage times); against about `10·n` per
/// RK4 stage for the sparse operator of `n` DOFs. The perturbation
/// series of order `K` couples every state through `C̄, K̄`: its maps are
/// block lower-triangular over the `K + 1` orders, about `(2n)²(K+1)(K+2)/2`
/// plus the inputs and the inner output rows (every order's where
/// `keeps_terms`, else their sums), against about
/// `20·n` per order and stage. Tabulating costs one RK4 solve of about
/// `2n + wheels·stage times of a piece` lanes (the orders' blocks are
/// shifted copies of order 0's), so the maps need enough frequencies to
/// share it.
pub fn tabulation_pays(
    sys: &System,
    schedule: &Schedule,
    freqs_hz: &[f64],
    outputs: usize,
    method: Method,
) -> bool {
    let freqs = freqs_hz.len();
    let max_omega = 2.0 * PI * band_top(freqs_hz);
    let n = sys.n_dofs();
    let nv = sys.vehicle.n_dofs();
    let wheels = sys.n_wheels();
    let tol = TIME_TOL * schedule.grid.step;
    let mut touched = vec![false; sys.bridge.n_modes()];
    let (mut dense, mut stored, mut sparse, mut tab_lanes) = (0.0, 0.0, 0.0, 0.0);
    let piece = piece_of(method);
    for (ivs, times) in strides(schedule, stride_of(method), tol) {
        let substeps: Vec<Substep> = schedule.intervals[ivs.clone()].concat();
        let stage_inputs = (wheels * times.len()) as f64;
        let piece_inputs = ivs
            .clone()
            .step_by(piece)
            .map(|n| {
                let p = n..(n + piece).min(ivs.end);
                wheels * stage_times(&schedule.intervals[p].concat(), tol).len()
            })
            .max()
            .unwrap_or(0) as f64;
        // Folded onto nodes, the inputs are fewer, but an inner output time
        // reads all of them instead of (on average) half.
        let (inputs, inner_inputs) =
            match stride_nodes(max_omega, &ivs, schedule.grid.step, times.len()) {
                Some(k) => ((wheels * k) as f64, (wheels * k) as f64),
                None => (stage_inputs, stage_inputs / 2.0),
            };
        let stages = substeps.len() as f64 * 4.0;
        let inner = (ivs.len() - 1) as f64;
        match method {
            Method::Exact => {
                touched.fill(false);
                for s in &substeps {
                    for i in 0..wheels {
                        let x = sys.wheel_position(i, s.side());
                        if let Some(span) = sys.bridge.span_at(x) {
                            let (first, len) = sys.bridge.touched(span);
                            touched[first..first + len].fill(true);
                        }
                    }
                }
                let coupled = touched.iter().filter(|&&t| t).count();
                let m = 2.0 * (nv + coupled) as f64;
                dense += m * (m + inputs)
                    + 4.0 * (touched.len() - coupled) as f64
                    + inner * outputs as f64 * (m + inner_inputs);
                sparse += stages * 10.0 * n as f64;
                tab_lanes = f64::max(tab_lanes, 2.0 * n as f64 + piece_inputs);
            }
            Method::Perturbation { order } => {
                let (m, k) = (2.0 * n as f64, (order + 1) as f64);
                let kept = (ivs.start + 1..ivs.end)
                    .filter(|&n| keeps_terms(method, n))
                    .count() as f64;
                let rows = kept * k + (inner - kept);
                let inner_rows = rows * outputs as f64 * (k * m + inner_inputs);
                dense += m * m * k * (k + 1.0) / 2.0 + k * m * inputs + inner_rows;
                // The order-to-same-order blocks are shared by the strides.
                stored += m * m * k * (k - 1.0) / 2.0 + k * m * inputs + inner_rows;
                sparse += stages * k * 20.0 * n as f64;
                tab_lanes = f64::max(tab_lanes, m + piece_inputs);
            }
        }
    }
    if matches!(method, Method::Exact) {
        stored = dense;
    }
    let lanes = 2.0 * freqs as f64;
    let share = 1.0 - TABULATION_OVERHEAD * padded(tab_lanes as usize) as f64 / lanes;
    share > 0.0 && dense <= DENSE_ADVANTAGE * share * sparse && stored * 8.0 <= MAP_BUDGET
}

/// The Chebyshev nodes the stride of output intervals `ivs` (output step
/// `step`, `stage_times` distinct stage times) carries its input at for a
/// band up to `max_omega` rad/s ([`nodes::needed`]), when they are fewer
/// than its stage times; `None` when the stage times are kept.
fn stride_nodes(
    max_omega: f64,
    ivs: &std::ops::Range<usize>,
    step: f64,
    stage_times: usize,
) -> Option<usize> {
    let k = nodes::needed(max_omega, ivs.len() as f64 * step);
    (k < stage_times).then_some(k)
}

/// The top of the band `freqs_hz` (Hz): what the maps of its solves are
/// tabulated for.
pub fn band_top(freqs_hz: &[f64]) -> f64 {
    freqs_hz.iter().fold(0.0, |m, f| f64::max(m, f.abs()))
}

/// Block 0's basis-state responses (rows `u`, `v` of `blocks` blocks of
/// `per` DOFs, `lanes` apart, the first `used` lanes) into the basis: each
/// block's `2·per` rows times `V⁻¹`.
#[allow(clippy::too_many_arguments)]
fn rows_to_basis(
    basis: &BlockBasis,
    per: usize,
    blocks: usize,
    lanes: usize,
    used: usize,
    u: &mut [f64],
    v: &mut [f64],
    scratch: &mut Vec<f64>,
) {
    // Compiled for the CPU's widest vectors: every entry is the same
    // chain of fused multiply–adds on every path.
    crate::simd::widest(
        #[inline(always)]
        || {
            let dim = 2 * per;
            let wide = crate::simd::has_avx512();
            let out = zeroed(scratch, dim * used);
            let v_inv = basis.v_inv.as_slice();
            for k in 0..blocks {
                let rows: Vec<&[f64]> = (0..dim)
                    .map(|i| match i < per {
                        true => &u[(k * per + i) * lanes..][..used],
                        false => &v[(k * per + i - per) * lanes..][..used],
                    })
                    .collect();
                let full = dim / BASIS_ROWS * BASIS_ROWS;
                for i in (0..full).step_by(BASIS_ROWS) {
                    basis_rows::<BASIS_ROWS>(v_inv, dim, &rows, i, wide, out);
                }
                for i in full..dim {
                    basis_rows::<1>(v_inv, dim, &rows, i, wide, out);
                }
                for (i, h) in out.chunks_exact(used).enumerate() {
                    match i < per {
                        true => u[(k * per + i) * lanes..][..used].copy_from_slice(h),
                        false => v[(k * per + i - per) * lanes..][..used].copy_from_slice(h),
                    }
                }
            }
        },
    )
}

/// Output rows [`rows_to_basis`] sums at once: one load of a state row's
/// lanes serves them all.
const BASIS_ROWS: usize = 4;

/// Rows `i .. i + R` of `V⁻¹ · rows` (`V⁻¹` column-major, `dim × dim`;
/// `rows` its right-hand side, one slice per row) into `out` (rows of
/// `used` lanes): each entry `fma(V⁻¹[i, k], rows[k], ·)` over `k`
/// ascending from zero, as [`super::product::product`] sums it, in tiles
/// of 16 (with `wide`) or 8 lanes held in registers.
#[inline(always)]
fn basis_rows<const R: usize>(
    v_inv: &[f64],
    dim: usize,
    rows: &[&[f64]],
    i: usize,
    wide: bool,
    out: &mut [f64],
) {
    let used = out.len() / dim;
    match (wide, used) {
        (true, 16..) => basis_tiles::<R, 16>(v_inv, dim, rows, i, out),
        (_, 8..) => basis_tiles::<R, 8>(v_inv, dim, rows, i, out),
        _ => basis_tiles::<R, 1>(v_inv, dim, rows, i, out),
    }
}

/// [`basis_rows`] in tiles of `C` lanes ([`tile_starts`]).
#[inline(always)]
fn basis_tiles<const R: usize, const C: usize>(
    v_inv: &[f64],
    dim: usize,
    rows: &[&[f64]],
    i: usize,
    out: &mut [f64],
) {
    let used = out.len() / dim;
    for at in tile_starts(0..used, C) {
        let mut sum = [[0.0; C]; R];
        for (k, row) in rows.iter().enumerate() {
            let a: [f64; C] = row[at..][..C].try_into().expect("a tile's lanes");
            let w: [f64; R] = v_inv[k * dim + i..][..R].try_into().expect("a tile's rows");
            for q in 0..R {
                for t in 0..C {
                    sum[q][t] = w[q].mul_add(a[t], sum[q][t]);
                }
            }
        }
        for (q, sum) in sum.iter().enumerate() {
            out[(i + q) * used + at..][..C].copy_from_slice(sum);
        }
    }
}

/// Drops from a map in the basis (`n_cols` columns) its order-to-same-order
/// entries between clusters: rounding only, since the basis makes those
/// blocks block diagonal.
fn drop_between_clusters(
    basis: &BlockBasis,
    dofs: usize,
    per: usize,
    blocks: usize,
    n_cols: usize,
    m: &mut [f64],
) {
    for k in 0..blocks {
        for i in 0..2 * per {
            let r = coordinate_row(dofs, per, k, i);
            for j in 0..2 * per {
                if basis.cluster[i] != basis.cluster[j] {
                    m[r * n_cols + coordinate_row(dofs, per, k, j)] = 0.0;
                }
            }
        }
    }
}

/// The distinct input-time offsets of the strides, `offsets` (each
/// stride's from its start; equal within `tol`), and each stride's index
/// into them.
fn offset_patterns(offsets: &[Vec<f64>], tol: f64) -> (Vec<Vec<f64>>, Vec<usize>) {
    let mut patterns: Vec<Vec<f64>> = Vec::new();
    let pattern_of = offsets
        .iter()
        .map(|offsets| {
            let same = |p: &Vec<f64>| {
                p.len() == offsets.len() && p.iter().zip(offsets).all(|(a, b)| (a - b).abs() <= tol)
            };
            patterns.iter().position(same).unwrap_or_else(|| {
                patterns.push(offsets.clone());
                patterns.len() - 1
            })
        })
        .collect();
    (patterns, pattern_of)
}

/// One tabulated item: a stride's maps or an output time's rows.
enum Tabulated {
    Step(StepMap),
    Output(Packed),
}

/// `[work(w, 0), …, work(w, n − 1)]` on `threads` scoped threads, each with
/// its own state `init(k)` (`k` the thread's number, from 0), items claimed
/// one at a time from a shared counter: an item is a whole stride's maps
/// (milliseconds), so a batch of them would leave the other threads idle
/// at the end. Returns the items' results and `finish` of every thread's
/// state, in thread order.
///
/// Plain threads, not rayon: a caller may tabulate inside a rayon job while
/// other jobs of the same pool wait for the result, and a rayon join here
/// could run one of those waiting jobs on this thread (a deadlock).
fn spread<W, T: Send, F: Send>(
    threads: usize,
    n: usize,
    init: impl Fn(usize) -> W + Sync,
    work: impl Fn(&mut W, usize) -> T + Sync,
    finish: impl Fn(W) -> F + Sync,
) -> (Vec<T>, Vec<F>) {
    use std::sync::atomic::{AtomicUsize, Ordering};
    let next = AtomicUsize::new(0);
    let run = |k: usize| {
        let mut w = init(k);
        let mut done = Vec::new();
        loop {
            let i = next.fetch_add(1, Ordering::Relaxed);
            if i >= n {
                break (done, finish(w));
            }
            done.push((i, work(&mut w, i)));
        }
    };
    let parts: Vec<(Vec<(usize, T)>, F)> = if threads <= 1 {
        vec![run(0)]
    } else {
        std::thread::scope(|s| {
            let helpers: Vec<_> = (1..threads).map(|k| s.spawn(move || run(k))).collect();
            let mut parts = vec![run(0)];
            for h in helpers {
                parts.push(h.join().expect("a tabulating thread does not panic"));
            }
            parts
        })
    };
    let (done, finished): (Vec<_>, Vec<F>) = parts.into_iter().unzip();
    let mut all: Vec<(usize, T)> = done.into_iter().flatten().collect();
    all.sort_by_key(|(i, _)| *i);
    (all.into_iter().map(|(_, t)| t).collect(), finished)
}

/// Tabulates the step and output maps of `system` (made by `make`, one per
/// worker) over `schedule` for `method`, in strides of [`stride_of`] it
/// output intervals tabulated by RK4 in pieces of [`piece_of`] it, for
/// frequencies up to `max_hz`; with `parallel`, on as many threads as the
/// current rayon pool has (at most [`MAX_POOLS`]).
pub(crate) fn tabulate<S: Tabulable>(
    sys: &System,
    schedule: &Schedule,
    make: impl Fn() -> S + Sync,
    method: Method,
    max_hz: f64,
    parallel: bool,
) -> StepMaps {
    let (stride, piece) = (stride_of(method), piece_of(method));
    let probe = make();
    let (dofs, output_rows) = (probe.dofs(), probe.output_rows());
    let n_blocks = probe.blocks();
    let invariant = probe.invariant_blocks();
    let mut probe = probe;
    let scratch_rows = probe.staged().scratch_rows();
    drop(probe);
    let states = 2 * dofs;
    let wheels = sys.n_wheels();
    let step = schedule.grid.step;
    let tol = TIME_TOL * step;
    let n_steps = schedule.intervals.len();
    let (strides, times): (Vec<_>, Vec<_>) = strides(schedule, stride, tol).into_iter().unzip();
    let max_omega = 2.0 * PI * max_hz;
    let starts: Vec<f64> = strides
        .iter()
        .map(|r| schedule.grid.time(r.start))
        .collect();
    // Each stride's input times, as offsets from its start: its Chebyshev
    // nodes where they are fewer than its stage times (`folded`), else
    // those. The nodes' offsets are computed as such, not as differences
    // of absolute times, so that the maps fold onto the very offsets the
    // run rotates the input by.
    let (offsets, folded): (Vec<Vec<f64>>, Vec<bool>) = strides
        .iter()
        .zip(&times)
        .zip(&starts)
        .map(
            |((r, ts), &t0)| match stride_nodes(max_omega, r, step, ts.len()) {
                Some(k) => (nodes::chebyshev(k, r.len() as f64 * step), true),
                None => (ts.iter().map(|&t| t - t0).collect(), false),
            },
        )
        .unzip();
    let max_inputs = offsets.iter().map(Vec::len).max().unwrap_or(0) * wheels;
    let (patterns, pattern_of) = offset_patterns(&offsets, tol);

    let identity: Vec<u32> = (0..(states + max_inputs) as u32).collect();
    // Tile blocks of the columns: state c's order, the inputs after all.
    let per_block = dofs / n_blocks;
    let stacking = Stacking {
        dofs,
        per: per_block,
    };
    let block: Vec<u32> = (0..states + max_inputs)
        .map(|c| match c < states {
            true => stacking.block_of(c) as u32,
            false => n_blocks as u32,
        })
        .collect();
    let out_block: Vec<u32> = block[..states]
        .iter()
        .copied()
        .chain(std::iter::repeat_n(n_blocks as u32, wheels))
        .collect();
    let intern = |w: &mut Worker<S>, packed: Packed| {
        let p = w.interner.intern(packed, &w.local);
        w.local.clear();
        p
    };
    let init = |id: usize| Worker {
        system: make(),
        rk: Rk4::new(dofs, scratch_rows),
        u: Lines::default(),
        v: Lines::default(),
        m: Vec::new(),
        folded: Vec::new(),
        row: Vec::new(),
        basis_rows: Vec::new(),
        out_rows: Vec::new(),
        local: Pool::default(),
        interner: Interner::new(id),
    };
    // The dense map of the intervals `ivs` (stage times `ts`) in `basis`
    // (the natural one without) into `w.m`; returns its columns. At each
    // output time inside them (and with `with_end` at their end), the
    // `k`-th, calls `at_inner(w, k, lanes)` with the map to the state
    // there in the worker's lanes `w.u`, `w.v` (`lanes` of them, rows in
    // the natural coordinates and columns in `basis`: [`shifted_row`]).
    type AtInner<'a, W> = &'a mut dyn FnMut(&mut W, usize, usize);
    let dense_map = |w: &mut Worker<S>,
                     ivs: std::ops::Range<usize>,
                     ts: &[f64],
                     basis: Option<&BlockBasis>,
                     with_end: bool,
                     at_inner: AtInner<'_, Worker<S>>| {
        let n_cols = states + ts.len() * wheels;
        let units = 2 * per_block;
        let lanes = padded(units + ts.len() * wheels);
        let used = units + ts.len() * wheels;
        w.system.units().reset(lanes, units, ts);
        let v = basis.map(|b| &b.v);
        unit_states_into(dofs, per_block, 1, v, lanes, &mut w.u, &mut w.v);
        let finish = |u: &mut [f64], v: &mut [f64], m: &mut Vec<f64>, scratch: &mut Vec<f64>| {
            if let Some(b) = basis {
                rows_to_basis(b, per_block, n_blocks, lanes, used, u, v, scratch);
            }
            shifted_map(u, v, dofs, per_block, lanes, n_cols, m);
            if let Some(b) = basis {
                drop_between_clusters(b, dofs, per_block, n_blocks, n_cols, m);
            }
        };
        let len = ivs.len();
        for (k, n) in ivs.enumerate() {
            if k > 0 {
                at_inner(w, k, lanes);
            }
            for &sub in &schedule.intervals[n] {
                // An input lane is at rest until its stage time: the
                // substep moves the lanes of the inputs up to its end.
                let last = stage_index(ts, sub.t + sub.h, tol)
                    .expect("every stage time is one of the stride's");
                let active = padded(units + (last + 1) * wheels);
                w.rk.step_first(w.system.staged(), sub, active, lanes, &mut w.u, &mut w.v);
            }
        }
        if with_end {
            at_inner(w, len, lanes);
        }
        finish(&mut w.u, &mut w.v, &mut w.m, &mut w.basis_rows);
        n_cols
    };
    let basis = match invariant && n_steps > 0 {
        true => {
            let mut w = init(0);
            // The first plain interval (its substeps not cut by a
            // crossing): the order-to-same-order blocks of any interval
            // share the basis, this one is the typical step.
            let n = (0..n_steps)
                .find(|&n| schedule.intervals[n].len() == schedule.substeps)
                .unwrap_or(0);
            let ts = stage_times(&schedule.intervals[n], tol);
            let n_cols = dense_map(&mut w, n..n + 1, &ts, None, false, &mut |_, _, _| {});
            let at = |i, j| {
                let r = coordinate_row(dofs, per_block, 0, i);
                w.m[r * n_cols + coordinate_row(dofs, per_block, 0, j)]
            };
            BlockBasis::new(&DMatrix::from_fn(2 * per_block, 2 * per_block, at))
        }
        false => None,
    };
    // The output maps' unit lanes: block 0's basis states, then one unit
    // track input per wheel, the same at every output time. The output
    // rows are block Toeplitz ([`Tabulable::output_rows`]): block 0's
    // states give every block's columns.
    let out_units = 2 * per_block;
    let out_cols = states + wheels;
    let out_lanes = padded(out_units + wheels);
    let (mut out_u, mut out_v) = (Lines::default(), Lines::default());
    let b = basis.as_ref().map(|b| &b.v);
    unit_states_into(dofs, per_block, 1, b, out_lanes, &mut out_u, &mut out_v);
    // The inner output times' rows meet maps in the natural coordinates.
    let (mut nat_u, mut nat_v) = (Lines::default(), Lines::default());
    if basis.is_some() {
        unit_states_into(dofs, per_block, 1, None, out_lanes, &mut nat_u, &mut nat_v);
    }
    let mut out_r = vec![0.0; wheels * out_lanes];
    for i in 0..wheels {
        out_r[i * out_lanes + out_units + i] = 1.0;
    }
    let out_zero = vec![0.0; wheels * out_lanes];
    let op_of: Vec<u32> = (0..states as u32)
        .chain((0..wheels as u32).map(|i| (states + max_inputs) as u32 + i))
        .collect();
    // Output time n's rows, dense: the state's columns (in the basis, or
    // with `natural` in the natural coordinates), then the track input at
    // t_n of each wheel. Row `r`, its output's block-`k` term, takes block
    // `j ≤ k`'s columns from the row `j` above it on block 0's states.
    let output_dense = |w: &mut Worker<S>, n: usize, natural: bool| {
        let (n_cols, lanes) = (out_cols, out_lanes);
        let exc = Excitation {
            r: Some(&out_r),
            r_dot: Some(&out_zero),
            stride: lanes,
            static_loads: false,
        };
        let out = zeroed(&mut w.out_rows, output_rows * lanes);
        let t = schedule.grid.time(n);
        let (u, v) = match natural && basis.is_some() {
            true => (&nat_u, &nat_v),
            false => (&out_u, &out_v),
        };
        w.system
            .outputs(t, schedule.output_side(n), u, v, exc, lanes, out);
        let mut m = vec![0.0; output_rows * n_cols];
        for (r, row) in m.chunks_exact_mut(n_cols).enumerate() {
            for j in 0..=r % n_blocks {
                let src = &out[(r - j) * lanes..][..out_units];
                for (c, &x) in src.iter().enumerate() {
                    row[coordinate_row(dofs, per_block, j, c)] = x;
                }
            }
            row[states..].copy_from_slice(&out[r * lanes + out_units..][..wheels]);
        }
        m
    };
    // Output time `n` inside a stride, from the state at the start of the
    // piece `ts` (stage times) it falls in and that piece's inputs: its
    // rows times the map to the state at `t_n` (in the worker's `lanes`
    // lanes, [`shifted_row`]'s rows), and its track input the piece's
    // input at `t_n`. Rows in the natural coordinates, whatever the basis:
    // the output rows read only a few of them. The rows are every block's
    // terms where `keeps_terms`, else each output's sum over the blocks,
    // summed before the composition so that its map reads each state once
    // per output instead of once per term.
    let inner_dense = |w: &mut Worker<S>, n: usize, ts: &[f64], lanes: usize| {
        let mut o = output_dense(w, n, true);
        let rows = match n_blocks > 1 && !keeps_terms(method, n) {
            true => {
                o = summed_terms(&o, n_blocks, out_cols);
                output_rows / n_blocks
            }
            false => output_rows,
        };
        let j = stage_index(ts, schedule.grid.time(n), tol)
            .expect("an inner output time is a stage time of its stride");
        let cols = states + ts.len() * wheels;
        let mut m = vec![0.0; rows * cols];
        let (u, v) = (&w.u, &w.v);
        let to_n = |s: usize, dst: &mut [f64]| shifted_row(u, v, dofs, per_block, lanes, s, dst);
        let row_buf = zeroed(&mut w.row, cols);
        compose_rows(&o, rows, out_cols, states, to_n, row_buf, &mut m);
        for r in 0..rows {
            let row = &mut m[r * cols..(r + 1) * cols];
            for k in 0..wheels {
                row[states + j * wheels + k] += o[r * out_cols + states + k];
            }
        }
        (m, rows)
    };
    let stride_map = |w: &mut Worker<S>, i: usize| {
        let (ivs, ts) = (strides[i].clone(), &times[i]);
        let t0 = starts[i];
        let k_in = offsets[i].len();
        let n_cols = states + k_in * wheels;
        let pieces: Vec<std::ops::Range<usize>> = ivs
            .clone()
            .step_by(piece)
            .map(|n| n..(n + piece).min(ivs.end))
            .collect();
        // A piece's stage columns onto the stride's input columns: through
        // the nodes' Lagrange weights, or (stage times kept) to the same
        // stage time's column.
        let weights = |ts_p: &[f64]| match folded[i] {
            true => {
                let taus: Vec<f64> = ts_p.iter().map(|&t| t - t0).collect();
                nodes::lagrange(&offsets[i], &taus)
            }
            false => {
                let mut l = vec![0.0; ts_p.len() * k_in];
                for (j, &t) in ts_p.iter().enumerate() {
                    let c = stage_index(ts, t, tol).expect("a piece's stage time is its stride's");
                    l[j * k_in + c] = 1.0;
                }
                l
            }
        };
        let mut acc: Option<Vec<f64>> = None;
        let mut inner_rows: Vec<(Vec<f64>, usize)> = Vec::new();
        for (p, piece) in pieces.iter().enumerate() {
            let last = p + 1 == pieces.len();
            // A lone piece is the stride: its own stage times, its fold.
            let own;
            let ts_p: &[f64] = match pieces.len() {
                1 => ts,
                _ => {
                    own = stage_times(&schedule.intervals[piece.clone()].concat(), tol);
                    &own
                }
            };
            // A lone piece keeps its stage times unless the nodes are fewer.
            let folding = (pieces.len() > 1 || folded[i])
                .then(|| nodes::Folding::new(&weights(ts_p), k_in, wheels));
            let fold = |m: &mut Vec<f64>, rows: usize, spare: &mut Vec<f64>| {
                if let Some(f) = &folding {
                    f.apply(m, rows, states, spare);
                    std::mem::swap(m, spare);
                }
            };
            // The output rows at the piece's inner times (and at its end
            // unless it is the last), made as the tabulation passes them.
            let mut at_inner = |w: &mut Worker<S>, k: usize, lanes: usize| {
                let (mut m, rows) = inner_dense(w, piece.start + k, ts_p, lanes);
                fold(&mut m, rows, &mut w.folded);
                if let Some(a) = &acc {
                    chain(&m, a, rows, n_cols, stacking, false, &mut w.folded);
                    std::mem::swap(&mut m, &mut w.folded);
                }
                inner_rows.push((m, rows));
            };
            dense_map(w, piece.clone(), ts_p, basis.as_ref(), !last, &mut at_inner);
            let mut m = std::mem::take(&mut w.m);
            fold(&mut m, states, &mut w.folded);
            acc = Some(match acc.take() {
                Some(a) => {
                    chain(&m, &a, states, n_cols, stacking, true, &mut w.folded);
                    w.m = m;
                    std::mem::replace(&mut w.folded, a)
                }
                None => m,
            });
        }
        w.m = acc.expect("a stride has a piece");
        let groups = components(&w.m, states, n_cols);
        let packed = Packed::new(&w.m, n_cols, &identity, &groups, &block, &mut w.local);
        let map = intern(w, packed);
        let inner = inner_rows
            .iter()
            .map(|(m, rows)| {
                let groups = rows_by_blocks(m, *rows, n_cols, &block);
                let packed = Packed::new(m, n_cols, &identity, &groups, &block, &mut w.local);
                intern(w, packed)
            })
            .collect();
        StepMap {
            pattern: pattern_of[i],
            map,
            inner,
        }
    };
    let output_map = |w: &mut Worker<S>, n: usize| {
        let m = output_dense(w, n, false);
        let groups = rows_by_blocks(&m, output_rows, out_cols, &out_block);
        let packed = Packed::new(&m, out_cols, &op_of, &groups, &out_block, &mut w.local);
        intern(w, packed)
    };
    let n_strides = strides.len();
    let threads = if parallel {
        rayon::current_num_threads().min(MAX_POOLS)
    } else {
        1
    };
    // The output times at the strides' starts and the last.
    let outer: Vec<usize> = strides
        .iter()
        .map(|r| r.start)
        .chain(std::iter::once(n_steps))
        .collect();
    let work = |w: &mut Worker<S>, i: usize| {
        if i < n_strides {
            Tabulated::Step(stride_map(w, i))
        } else {
            Tabulated::Output(output_map(w, outer[i - n_strides]))
        }
    };
    let (tabulated, pools) = spread(threads, n_strides + outer.len(), init, work, |w| {
        w.interner.pool
    });
    let (steps, outputs) =
        tabulated
            .into_iter()
            .fold((Vec::new(), Vec::new()), |(mut st, mut ou), t| {
                match t {
                    Tabulated::Step(s) => st.push(s),
                    Tabulated::Output(o) => ou.push(o),
                }
                (st, ou)
            });
    StepMaps {
        dofs,
        per_block,
        v_inv: basis.map(|b| b.v_inv),
        states,
        wheels,
        max_inputs,
        output_rows,
        patterns,
        steps,
        outputs,
        pool: Pools(pools),
        step,
        max_omega,
    }
}

impl StepMaps {
    /// Multiply–adds per lane of the whole solve (steps and outputs).
    pub fn work(&self) -> usize {
        let inner = |s: &StepMap| s.inner.iter().map(|o| o.work).sum::<usize>();
        self.steps
            .iter()
            .map(|s| s.map.work + inner(s))
            .sum::<usize>()
            + self.outputs.iter().map(|o| o.work).sum::<usize>()
    }

    /// Memory the maps hold (bytes).
    pub fn bytes(&self) -> usize {
        let inner = |s: &StepMap| s.inner.iter().map(Packed::bytes).sum::<usize>();
        self.steps
            .iter()
            .map(|s| s.map.bytes() + inner(s))
            .sum::<usize>()
            + self.outputs.iter().map(Packed::bytes).sum::<usize>()
            + self.pool.bytes()
    }

    /// Output times the maps run through (the intervals' and one).
    pub fn times(&self) -> usize {
        self.steps.iter().map(StepMap::intervals).sum::<usize>() + 1
    }

    /// Whether the state is held in a [`BlockBasis`].
    pub fn in_block_basis(&self) -> bool {
        self.v_inv.is_some()
    }

    /// Output rows per output time where every term is kept (elsewhere one sum per output).
    pub fn output_rows(&self) -> usize {
        self.output_rows
    }

    /// Runs every lane from the initial state `(u, v)` (rows of stride
    /// `2·input.freqs()`, [`super::frf::initial_state`]'s layout, the
    /// first `u.len()` DOFs of the state; the rest start at rest) and calls
    /// `observe(n, rows)` with the output rows at every output time `t_n`
    /// (`rows[row * lanes + l]`): all [`Self::output_rows`] at the strides'
    /// starts, the last output time and where [`keeps_terms`], else one
    /// sum per output (in the order of the outputs).
    pub(crate) fn run(
        &self,
        input: &HarmonicInput,
        u: &[f64],
        v: &[f64],
        observe: impl FnMut(usize, &[f64]),
    ) {
        self.run_blocks(input, u, v, observe, wide_blocks());
    }

    /// [`Self::run`], in blocks of `WIDE_BLOCK` lanes where they fit if
    /// `wide`.
    fn run_blocks(
        &self,
        input: &HarmonicInput,
        u: &[f64],
        v: &[f64],
        mut observe: impl FnMut(usize, &[f64]),
        wide: bool,
    ) {
        let lanes = 2 * input.freqs();
        assert!(
            input.omega.iter().all(|&om| om.abs() <= self.max_omega),
            "every frequency within the band the maps were tabulated for"
        );
        let rows = self.states + self.max_inputs + self.wheels;
        let ls = row_stride(lanes);
        let mut x = Lines::zeros(rows * ls);
        let mut y = Lines::zeros(rows * ls);
        let given = u.len() / lanes.max(1);
        match &self.v_inv {
            None => {
                for d in 0..given {
                    x[d * ls..][..lanes].copy_from_slice(&u[d * lanes..][..lanes]);
                    x[(self.dofs + d) * ls..][..lanes].copy_from_slice(&v[d * lanes..][..lanes]);
                }
            }
            Some(v_inv) => {
                let per = self.per_block;
                assert!(given <= per, "the initial state is block 0's");
                let mut s = DVector::zeros(2 * per);
                for l in 0..lanes {
                    for d in 0..given {
                        s[d] = u[d * lanes + l];
                        s[per + d] = v[d * lanes + l];
                    }
                    let z = v_inv * &s;
                    for (j, z) in z.iter().enumerate() {
                        x[coordinate_row(self.dofs, per, 0, j) * ls + l] = *z;
                    }
                }
            }
        }
        let mut out = Lines::zeros(self.output_rows * lanes);
        let rho = input.rotations(&self.patterns);
        let mut phase = input.phase(self.step);
        let out_inputs = self.states + self.max_inputs;
        crate::simd::widest(
            #[inline(always)]
            || {
                let mut n = 0;
                for (i, out_map) in self.outputs.iter().enumerate() {
                    input.write(phase.z(), None, &mut x[out_inputs * ls..], ls);
                    per_block!(lanes, wide: wide, |first, W| out_map
                        .apply::<W>(&self.pool, &x, ls, &mut out, lanes, first));
                    observe(n, &out);
                    let Some(s) = self.steps.get(i) else { break };
                    input.write(
                        phase.z(),
                        Some(&rho[s.pattern]),
                        &mut x[self.states * ls..],
                        ls,
                    );
                    for (k, inner) in s.inner.iter().enumerate() {
                        per_block!(lanes, wide: wide, |first, W| inner
                            .apply::<W>(&self.pool, &x, ls, &mut out, lanes, first));
                        observe(n + k + 1, &out[..inner.n_rows() * lanes]);
                    }
                    per_block!(lanes, wide: wide, |first, W| s
                        .map
                        .apply::<W>(&self.pool, &x, ls, &mut y, ls, first));
                    // The inputs are rewritten before every use, so only the
                    // state rows need to move to the next step's buffer.
                    std::mem::swap(&mut x, &mut y);
                    let intervals = s.intervals();
                    for _ in 0..intervals {
                        phase.advance();
                    }
                    n += intervals;
                }
            },
        );
    }
}

/// The harmonic track input of a chunk of frequencies in the maps' form:
/// `p_i(t) = (1 + jω c_c/k_c) e^{−jω e_i/v} e^{jωt}` per wheel `i`.
#[derive(Debug, Clone)]
pub(crate) struct HarmonicInput {
    omega: Vec<f64>,
    /// `(1 + jω c_c/k_c) e^{−jω e_i/v}` at `[i * freqs + j]`.
    base: Vec<Complex64>,
}

impl HarmonicInput {
    pub fn new(sys: &System, freqs_hz: &[f64]) -> Self {
        let omega: Vec<f64> = freqs_hz.iter().map(|f| 2.0 * PI * f).collect();
        let base = sys
            .vehicle
            .wheelsets
            .iter()
            .zip(&sys.contacts)
            .flat_map(|(w, c)| {
                let ratio = c.damping / c.stiffness;
                omega.iter().map(move |&om| {
                    Complex64::new(1.0, om * ratio)
                        * Complex64::from_polar(1.0, -om * w.offset / sys.speed)
                })
            })
            .collect();
        HarmonicInput { omega, base }
    }

    fn freqs(&self) -> usize {
        self.omega.len()
    }

    fn wheels(&self) -> usize {
        self.base.len() / self.freqs().max(1)
    }

    /// `e^{jωτ}` of every pattern's offsets: `[pattern][j * freqs + f]`.
    fn rotations(&self, patterns: &[Vec<f64>]) -> Vec<Vec<Complex64>> {
        patterns
            .iter()
            .map(|p| {
                p.iter()
                    .flat_map(|&tau| {
                        self.omega
                            .iter()
                            .map(move |&om| Complex64::from_polar(1.0, om * tau))
                    })
                    .collect()
            })
            .collect()
    }

    fn phase(&self, step: f64) -> Phase {
        Phase::new(&self.omega, step)
    }

    /// Writes `p_i(t)` (`z = e^{jωt}`) into rows `i` of `x` (row stride
    /// `stride`: real parts in lanes `0..F`, imaginary parts in `F..2F`), or
    /// with `rho`, `p_i(t + τ_j)` into rows `j·wheels + i`.
    #[inline(always)]
    fn write(&self, z: &[Complex64], rho: Option<&[Complex64]>, x: &mut [f64], stride: usize) {
        let (f, w) = (self.freqs(), self.wheels());
        let lanes = 2 * f;
        for i in 0..w {
            let base = &self.base[i * f..][..f];
            match rho {
                None => {
                    let row = &mut x[i * stride..][..lanes];
                    for j in 0..f {
                        let p = base[j] * z[j];
                        row[j] = p.re;
                        row[f + j] = p.im;
                    }
                }
                Some(rho) => {
                    for (k, rho) in rho.chunks_exact(f).enumerate() {
                        let row = &mut x[(k * w + i) * stride..][..lanes];
                        for j in 0..f {
                            let p = base[j] * z[j] * rho[j];
                            row[j] = p.re;
                            row[f + j] = p.im;
                        }
                    }
                }
            }
        }
    }
}

/// `e^{jω t_n}` on the output grid, advanced by one rotation per step and
/// recomputed exactly every [`RESYNC`] steps.
struct Phase {
    omega: Vec<f64>,
    rot: Vec<Complex64>,
    z: Vec<Complex64>,
    n: usize,
    step: f64,
}

/// Steps between exact recomputations of `e^{jωt}` (the drift of repeated
/// rotation stays far below 1e-12).
const RESYNC: usize = 64;

impl Phase {
    fn new(omega: &[f64], step: f64) -> Self {
        Phase {
            omega: omega.to_vec(),
            rot: omega
                .iter()
                .map(|&om| Complex64::from_polar(1.0, om * step))
                .collect(),
            z: vec![Complex64::new(1.0, 0.0); omega.len()],
            n: 0,
            step,
        }
    }

    fn z(&self) -> &[Complex64] {
        &self.z
    }

    fn advance(&mut self) {
        self.n += 1;
        if self.n.is_multiple_of(RESYNC) {
            let t = self.n as f64 * self.step;
            for (z, &om) in self.z.iter_mut().zip(&self.omega) {
                *z = Complex64::from_polar(1.0, om * t);
            }
        } else {
            for (z, r) in self.z.iter_mut().zip(&self.rot) {
                *z *= r;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::testing::paper_system;
    use crate::model::{Observable, Quantity};
    use crate::solve::frf::{exact_maps, solve_exact, solve_exact_with};
    use crate::solve::schedule::TimeGrid;

    fn outputs(sys: &System) -> Vec<Observable> {
        vec![
            Observable::Dof {
                dof: 0,
                quantity: Quantity::Acceleration,
            },
            Observable::bridge_point(sys, 0, 0.5, Quantity::Displacement),
            Observable::bridge_point(sys, 1, 0.5, Quantity::Acceleration),
            Observable::ContactForce { wheel: 3 },
        ]
    }

    /// Over the first span's crossings (wheels entering spans 1 and 2, off
    /// the bridge in front), the tabulated maps give the RK4 lane solve's
    /// amplitudes to rounding at every output time, with a block remainder
    /// of lanes, crossings inside strides and a last stride cut short.
    #[test]
    fn maps_reproduce_the_rk4_solve() {
        let sys = paper_system();
        let grid = TimeGrid::new(0.594, 0.001);
        let sch = Schedule::new(grid, 2, &sys.crossing_times(grid.end()));
        // The last stride is one piece: the single-piece paths too.
        assert!(
            (1..=PIECE).contains(&(grid.steps % STRIDE)),
            "a short last stride"
        );
        let inside = (0..grid.steps).filter(|n| n % STRIDE != 0 && sch.intervals[*n].len() > 2);
        assert!(inside.count() >= 2, "crossings inside strides");
        let obs = outputs(&sys);
        let freqs: Vec<f64> = (0..9).map(|j| 0.7 + 7.3 * j as f64).collect();
        let rk4 = solve_exact(&sys, &sch, &freqs, &obs);
        let stage_inputs = (4 * STRIDE + 1) * sys.n_wheels();
        const { assert!(STRIDE > PIECE, "strides composed of pieces") };
        // The band's top as tabulated: the frequencies' own (inputs on
        // nodes), and one so high that the stage times are fewer.
        for (top, parallel) in [(freqs[8], false), (freqs[8], true), (3000.0, true)] {
            let maps = exact_maps(&sys, &sch, &obs, top, parallel);
            assert_eq!(maps.max_inputs < stage_inputs, top < 100.0, "{top} Hz");
            let tab = solve_exact_with(&maps, &sys, &sch, &freqs, &obs);
            for o in 0..obs.len() {
                let rel = rk4.max_diff_over_peak(&tab, o);
                assert!(rel <= 1e-11, "{top} Hz, output {o}: {rel:e} of the peak");
            }
        }
    }

    /// Maps tabulated for a band refuse a frequency above it: their input
    /// nodes would not carry it to the tolerance.
    #[test]
    #[should_panic(expected = "within the band")]
    fn maps_refuse_a_frequency_above_their_band() {
        let sys = paper_system();
        let grid = TimeGrid::new(0.02, 0.001);
        let sch = Schedule::new(grid, 2, &sys.crossing_times(grid.end()));
        let obs = outputs(&sys);
        let maps = exact_maps(&sys, &sch, &obs, 30.0, false);
        solve_exact_with(&maps, &sys, &sch, &[10.0, 30.5], &obs);
    }

    /// The stepping's row stride holds every lane in an odd number of
    /// whole cache lines, the least such.
    #[test]
    fn row_stride_is_an_odd_number_of_lines() {
        for lanes in 1..300 {
            let s = row_stride(lanes);
            assert!(
                s >= lanes && s.is_multiple_of(8) && (s / 8) % 2 == 1,
                "{lanes} lanes: {s}"
            );
            assert!(s < lanes + 16, "{lanes} lanes: {s} is not the least");
        }
        assert_eq!(row_stride(64), 72);
        assert_eq!(row_stride(80), 88);
    }

    /// Every output time's rows from `maps` stepping `freqs` from rest, in
    /// blocks of `WIDE_BLOCK` lanes where they fit if `wide`.
    fn stepped(maps: &StepMaps, sys: &System, freqs: &[f64], wide: bool) -> Vec<(usize, Vec<f64>)> {
        let input = HarmonicInput::new(sys, freqs);
        let (u, v) = crate::solve::frf::initial_state(sys, freqs);
        let mut seen = Vec::new();
        maps.run_blocks(
            &input,
            &u,
            &v,
            |n, rows| seen.push((n, rows.to_vec())),
            wide,
        );
        seen
    }

    /// The bits of [`stepped`]'s rows, time by time.
    fn bits(seen: &[(usize, Vec<f64>)]) -> Vec<(usize, Vec<u64>)> {
        let row_bits = |rows: &[f64]| rows.iter().map(|x| x.to_bits()).collect();
        seen.iter().map(|(n, rows)| (*n, row_bits(rows))).collect()
    }

    /// The series' maps give every order's term at the output times
    /// `TERMS_EVERY` apart (the strides' starts among them) and the last,
    /// and one sum per output between; the exact solve's every output at
    /// every time.
    #[test]
    fn terms_only_where_the_figures_read_them() {
        let sys = paper_system();
        let grid = TimeGrid::new(0.13, 0.001);
        let sch = Schedule::new(grid, 2, &sys.crossing_times(grid.end()));
        let obs = outputs(&sys);
        let freqs = [1.5, 20.5];
        let every = crate::solve::perturbation::TERMS_EVERY;
        let stride = stride_of(Method::Perturbation { order: 2 });
        assert!(every > 1 && stride > every && stride.is_multiple_of(every));
        let series = crate::solve::perturbation_maps(&sys, &sch, &obs, 2, 20.5, false);
        let exact = exact_maps(&sys, &sch, &obs, 20.5, false);
        let last = grid.len() - 1;
        assert_ne!(last % every, 0, "a last output time between");
        for (maps, terms) in [(&series, 3), (&exact, 1)] {
            let seen = stepped(maps, &sys, &freqs, false);
            assert_eq!(seen.len(), grid.len());
            for (n, rows) in seen {
                let all = n % every == 0 || n == last;
                let want = if all { terms } else { 1 } * obs.len() * 2 * freqs.len();
                assert_eq!(rows.len(), want, "output time {n}, {terms} terms");
            }
        }
    }

    /// Maps tabulated on three threads (three pools of tiles) step to the
    /// bits of the maps tabulated on one, for the exact solve and the
    /// perturbation series (whose order-to-same-order tiles are shared
    /// within each pool).
    #[test]
    fn tile_pools_of_several_threads_give_the_same_bits() {
        let sys = paper_system();
        let grid = TimeGrid::new(0.2, 0.001);
        let sch = Schedule::new(grid, 2, &sys.crossing_times(grid.end()));
        let obs = outputs(&sys);
        let freqs: Vec<f64> = (0..5).map(|j| 0.5 + 9.7 * j as f64).collect();
        let three = rayon::ThreadPoolBuilder::new()
            .num_threads(3)
            .build()
            .expect("a pool of three threads");
        let run = |maps: &StepMaps| bits(&stepped(maps, &sys, &freqs, wide_blocks()));
        let top = freqs[4];
        let exact = |parallel| exact_maps(&sys, &sch, &obs, top, parallel);
        let series = |parallel| crate::solve::perturbation_maps(&sys, &sch, &obs, 2, top, parallel);
        for (name, serial, parallel) in [
            ("exact", exact(false), three.install(|| exact(true))),
            ("series", series(false), three.install(|| series(true))),
        ] {
            assert_eq!(serial.pool.0.len(), 1, "{name}");
            assert_eq!(parallel.pool.0.len(), 3, "{name}");
            assert!(run(&serial) == run(&parallel), "{name}: the same bits");
        }
    }

    /// `spread` returns every item's result in item order and every
    /// thread's final state in thread order, whichever thread ran which
    /// items (the tile pools' numbering relies on it).
    #[test]
    fn spread_returns_items_and_threads_in_order() {
        for threads in [1, 3] {
            let (items, states) = spread(
                threads,
                10,
                |k| (k, 0usize),
                |w, i| {
                    w.1 += 1;
                    i * i
                },
                |w| w,
            );
            assert_eq!(items, (0..10).map(|i| i * i).collect::<Vec<_>>());
            let ids: Vec<usize> = states.iter().map(|w| w.0).collect();
            assert_eq!(ids, (0..threads).collect::<Vec<_>>());
            assert_eq!(
                states.iter().map(|w| w.1).sum::<usize>(),
                10,
                "each item once"
            );
        }
    }

    /// An interner's tiles are found in its own pool of [`Pools`], equal
    /// tiles stored once: three tiles, the third equal to the first, into
    /// the interner of pool 2.
    #[test]
    fn interned_tiles_name_their_pool() {
        let mut local = Pool::default();
        let a = local.push(2, &[0, 3], &[1.0, 2.0, 3.0, 4.0]);
        let b = local.push(1, &[5], &[-1.5]);
        let c = local.push(2, &[0, 3], &[1.0, 2.0, 3.0, 4.0]);
        let packed = Packed {
            tiles: vec![a, b, c],
            ..Packed::default()
        };
        let mut interner = Interner::new(2);
        let packed = interner.intern(packed, &local);
        assert_eq!(interner.pool.tiles.len(), 2, "the equal tile once");
        assert_eq!(packed.tiles[0], packed.tiles[2]);
        let pools = Pools(vec![Pool::default(), Pool::default(), interner.pool]);
        for (&t, &l) in packed.tiles.iter().zip(&[a, b, c]) {
            assert_eq!(t >> POOL_SHIFT, 2, "pool 2's tile");
            let ((h, ops, coef), (hl, opsl, coefl)) = (pools.tile(t), local.tile(l));
            assert_eq!((h.n_rows, ops, coef), (hl.n_rows, opsl, coefl));
        }
    }

    /// The stepping gives the same bits in blocks of 32, 16 and single
    /// lanes: 27 frequencies are one block of 32 lanes, one of 16 and 6
    /// single lanes, or three of 16 and 6.
    #[test]
    fn block_width_does_not_change_the_bits() {
        let sys = paper_system();
        let grid = TimeGrid::new(0.1, 0.001);
        let sch = Schedule::new(grid, 2, &sys.crossing_times(grid.end()));
        let obs = outputs(&sys);
        let freqs: Vec<f64> = (0..27).map(|j| 0.5 + 2.1 * j as f64).collect();
        let maps = exact_maps(&sys, &sch, &obs, freqs[26], false);
        let run = |wide| stepped(&maps, &sys, &freqs, wide);
        let (narrow, wide) = (run(false), run(true));
        assert_eq!(narrow.len(), grid.len());
        for ((n, a), (m, b)) in narrow.iter().zip(&wide) {
            assert_eq!(n, m);
            let same = a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits());
            assert!(same, "output time {n}");
        }
    }

    /// Rows go to one group per set of column blocks they read, so that no
    /// panel reads a block for rows that do not: four rows over blocks
    /// 0, 0, 1 and 2 of three columns each.
    #[test]
    fn rows_group_by_the_blocks_they_read() {
        let block = [0, 0, 0, 1, 1, 1, 2, 2, 2];
        #[rustfmt::skip]
        let m = [
            1.0, 0.0, 2.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, // block 0
            0.0, 3.0, 0.0, 4.0, 0.0, 0.0, 0.0, 0.0, 0.0, // blocks 0, 1
            0.0, 0.0, 5.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, // block 0
            0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 6.0, // block 2
        ];
        let groups = rows_by_blocks(&m, 4, 9, &block);
        assert_eq!(groups, vec![vec![0, 2], vec![1], vec![3]]);
        let mut pool = Pool::default();
        let ops: Vec<u32> = (0..9).collect();
        let packed = Packed::new(&m, 9, &ops, &groups, &block, &mut pool);
        // Rows 0 and 2 share a panel over their two columns; rows 1 and 3
        // read only their own.
        assert_eq!(packed.work, 2 * 2 + 2 + 1);
    }

    /// Composing block lower-triangular Toeplitz maps gives, bit for bit,
    /// their plain product summed state by state in order, whether all of
    /// a row's blocks are summed or only block 0's; so do general rows
    /// (not Toeplitz, one of them reading no state).
    #[test]
    fn chain_composes_block_toeplitz_maps() {
        // Blocks narrower than a register tile, and blocks and inputs that
        // end in a partial tile (16 and 8 columns), with row counts that
        // leave rows over from the tiles of four.
        for (per, n, inputs, seed) in [
            (2usize, 3usize, 2usize, 7u64),
            (10, 3, 19, 8),
            (17, 2, 37, 9),
        ] {
            chain_case(per, n, inputs, seed);
        }
    }

    fn chain_case(per: usize, n: usize, inputs: usize, seed: u64) {
        use rand::{RngExt, SeedableRng};
        let dofs = per * n;
        let (states, cols) = (2 * dofs, 2 * dofs + inputs);
        let stacking = Stacking { dofs, per };
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut toeplitz = || {
            let blocks: Vec<Vec<f64>> = (0..n)
                .map(|_| {
                    (0..4 * per * per)
                        .map(|_| rng.random_range(-1.0..1.0))
                        .collect()
                })
                .collect();
            let mut m = vec![0.0; states * cols];
            for k in 0..n {
                for i in 0..2 * per {
                    let r = coordinate_row(dofs, per, k, i);
                    for b in 0..=k {
                        for j in 0..2 * per {
                            let c = coordinate_row(dofs, per, b, j);
                            m[r * cols + c] = blocks[k - b][i * 2 * per + j];
                        }
                    }
                    for c in states..cols {
                        m[r * cols + c] = rng.random_range(-1.0..1.0);
                    }
                }
            }
            m
        };
        let (next, acc) = (toeplitz(), toeplitz());
        // Every entry summed over every state in order from +0, plain
        // products: what the tiles must give bit for bit.
        let plain = |a: &[f64], rows: usize| {
            let mut p = vec![0.0; rows * cols];
            for r in 0..rows {
                for c in 0..cols {
                    let mut through = 0.0;
                    for s in 0..states {
                        through += a[r * cols + s] * acc[s * cols + c];
                    }
                    let own = if c >= states { a[r * cols + c] } else { 0.0 };
                    p[r * cols + c] = through + own;
                }
            }
            p
        };
        let same = |a: &[f64], b: &[f64]| {
            a.len() == b.len()
                && a.iter()
                    .zip(b)
                    .all(|(x, y)| x.to_bits() == y.to_bits() || *x == 0.0 && *y == 0.0)
        };
        let expected = plain(&next, states);
        let (mut shifted, mut full) = (Vec::new(), Vec::new());
        chain(&next, &acc, states, cols, stacking, true, &mut shifted);
        chain(&next, &acc, states, cols, stacking, false, &mut full);
        assert!(
            same(&shifted, &expected),
            "the Toeplitz shortcut is the product ({per}, {n}, {inputs})"
        );
        assert!(
            same(&full, &expected),
            "the full sum is the product ({per}, {n}, {inputs})"
        );
        // Output rows reading every block (and some none): no Toeplitz
        // shortcut, and a count of rows no tile of four divides.
        let n_rows = 7;
        let mut rows: Vec<f64> = (0..n_rows * cols)
            .map(|_| rng.random_range(-1.0..1.0))
            .collect();
        rows[2 * cols..2 * cols + states].fill(0.0);
        let mut out = Vec::new();
        chain(&rows, &acc, n_rows, cols, stacking, false, &mut out);
        assert!(
            same(&out, &plain(&rows, n_rows)),
            "output rows compose to the product ({per}, {n}, {inputs})"
        );
    }

    /// Rows into the basis give, bit for bit, `V⁻¹` times each block's
    /// rows as the fixed-order product does it, for lane counts with and
    /// without a partial last tile and a row count tiles of four leave
    /// over; the lanes past the used ones are left alone.
    #[test]
    fn rows_to_basis_is_the_fixed_order_product() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        for (per, blocks, used, lanes) in [
            (3usize, 2usize, 5usize, 8usize),
            (5, 3, 37, 40),
            (25, 1, 64, 64),
        ] {
            let dim = 2 * per;
            let v_inv = DMatrix::from_fn(dim, dim, |_, _| rng.random_range(-1.0..1.0));
            let basis = BlockBasis {
                v: DMatrix::identity(dim, dim),
                v_inv: v_inv.clone(),
                cluster: vec![0; dim],
            };
            let n = blocks * per * lanes;
            let u0: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
            let v0: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
            let (mut u, mut v) = (u0.clone(), v0.clone());
            rows_to_basis(
                &basis,
                per,
                blocks,
                lanes,
                used,
                &mut u,
                &mut v,
                &mut Vec::new(),
            );
            for k in 0..blocks {
                let at = |i: usize| (k * per + i % per) * lanes;
                let pick = |x: &[f64], y: &[f64], i: usize, c: usize| match i < per {
                    true => x[at(i) + c],
                    false => y[at(i) + c],
                };
                let g = DMatrix::from_fn(dim, used, |i, c| pick(&u0, &v0, i, c));
                let h = crate::solve::product::product(&v_inv, &g);
                for i in 0..dim {
                    for c in 0..lanes {
                        let got = pick(&u, &v, i, c);
                        let want = match c < used {
                            true => h[(i, c)],
                            false => pick(&u0, &v0, i, c),
                        };
                        assert_eq!(
                            got.to_bits(),
                            want.to_bits(),
                            "block {k}, row {i}, lane {c}"
                        );
                    }
                }
            }
        }
    }

    /// Free bridge modes are found as their own two-state components, and
    /// the maps' work per lane is a fraction of a dense step.
    #[test]
    fn unloaded_spans_stay_separate() {
        let sys = paper_system();
        let grid = TimeGrid::new(0.01, 0.001);
        let sch = Schedule::new(grid, 2, &sys.crossing_times(grid.end()));
        let maps = exact_maps(&sys, &sch, &outputs(&sys), 60.0, false);
        // Wheel 1 on span 1 only: vehicle (20 states) + span 1 (10) coupled,
        // spans 2 and 3 are ten free oscillators of two states.
        let stride = maps.steps.last().expect("steps");
        let last = &stride.map;
        let sizes: Vec<u32> = last.panels.iter().map(|p| p.n_rows).collect();
        assert_eq!(sizes.iter().sum::<u32>(), 50);
        assert_eq!(sizes.iter().filter(|&&r| r == 2).count(), 10, "{sizes:?}");
        let dense = 50 * (50 + maps.patterns[stride.pattern].len() * 4);
        assert!(last.work < dense * 2 / 3, "{} of {dense}", last.work);
    }

    /// The paper case's maps pay at its 1000 frequencies (exact and
    /// perturbation order 2), not at 100 (the tabulation costs about 1.5
    /// solves of 128 lanes), and not for trains of four or eight coaches
    /// coupled through the bridge (measured slower there, BENCHMARKS.md).
    #[test]
    fn tabulation_pays_where_measured() {
        use crate::model::testing::paper_system_with;
        use crate::model::{FourAxleParams, Vehicle};
        let sys = paper_system();
        let grid = TimeGrid::new(2.0, 0.001);
        let sch = Schedule::new(grid, 2, &sys.crossing_times(grid.end()));
        let band = |n: usize| -> Vec<f64> {
            (0..n)
                .map(|j| 0.6 + 59.4 * j as f64 / (n - 1) as f64)
                .collect()
        };
        assert!(tabulation_pays(&sys, &sch, &band(1000), 5, Method::Exact));
        assert!(tabulation_pays(
            &sys,
            &sch,
            &band(1000),
            5,
            Method::Perturbation { order: 2 }
        ));
        assert!(!tabulation_pays(&sys, &sch, &band(100), 5, Method::Exact));
        let grid = TimeGrid::new(1.0, 0.001);
        let sch = Schedule::new(grid, 2, &sys.crossing_times(grid.end()));
        assert!(tabulation_pays(&sys, &sch, &band(250), 5, Method::Exact));
        let coach = Vehicle::four_axle(&FourAxleParams::paper());
        for coaches in [4, 8] {
            let long = paper_system_with(Vehicle::train(
                &vec![coach.clone(); coaches],
                &vec![7.5; coaches],
            ));
            let sch = Schedule::new(grid, 2, &long.crossing_times(grid.end()));
            assert!(!tabulation_pays(&long, &sch, &band(250), 5, Method::Exact));
        }
    }
}
