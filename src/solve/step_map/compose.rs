//! Dense map arithmetic of the tabulation: composing the maps of a
//! stride's pieces ([`chain`]) and output rows with the map to an inner
//! output time ([`compose_rows`]), the maps of a block lower-triangular
//! Toeplitz system from its block 0's RK4 run ([`shifted_map`],
//! [`shifted_row`]), and the change into a block basis ([`rows_to_basis`],
//! [`drop_between_clusters`]).
//!
//! Every entry is a plain sum in a fixed order, so the maps have the same
//! bits on every CPU and in every register tiling ([`tile_starts`]).

use nalgebra::DMatrix;

use super::block_basis::BlockBasis;
use crate::lanes::{Lines, zeroed};

/// How a stacked state is made of equal blocks (see
/// [`super::tabulate::Tabulable::blocks`]): `dofs` DOFs in blocks of `per`,
/// the `u` rows of every block first, then their `v` rows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) struct Stacking {
    pub dofs: usize,
    pub per: usize,
}

impl Stacking {
    /// The block of state row (or column) `c`.
    pub fn block_of(&self, c: usize) -> usize {
        (c % self.dofs) / self.per
    }

    /// Blocks of the state.
    pub fn blocks(&self) -> usize {
        self.dofs / self.per
    }

    /// Row of the state of block `k` holding its basis coordinate `j` (`u`
    /// coordinates first, then `v`): also the map column of that coordinate.
    pub fn coordinate_row(&self, k: usize, j: usize) -> usize {
        let per = self.per;
        if j < per {
            k * per + j
        } else {
            self.dofs + k * per + j - per
        }
    }
}

/// `out = on_state · T` for the output rows `on_state` (`rows` of
/// `stride`, their first `states` entries on the state), row `s` of `T`
/// written into `row` by `row_of(s, row)`: each entry summed over the
/// states in order, plain products, zeros skipped. A row of `T` is made
/// once for all the rows that read it (an output reads only a few
/// states, in the natural basis, so only those rows of `T` are made).
pub(super) fn compose_rows(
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
    crate::lanes::widest(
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
pub(super) fn chain(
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
    crate::lanes::widest(
        #[inline(always)]
        || {
            let (states, per, dofs) = (2 * stacking.dofs, stacking.per, stacking.dofs);
            let out = zeroed(out, rows * cols);
            // Column ranges, each with the state rows of `acc` that reach
            // it (an `acc` row of block b holds zeros left of block b's
            // columns): block j's `u` and `v` columns read the rows of
            // blocks `j ..`, the inputs every state row.
            let mut ranges: Vec<ColumnRange> = Vec::new();
            let top = if toeplitz { 1 } else { dofs / per };
            for j in 0..top {
                let reach = [j * per..dofs, dofs + j * per..states];
                ranges.push((j * per..(j + 1) * per, reach.clone()));
                ranges.push((dofs + j * per..dofs + (j + 1) * per, reach));
            }
            ranges.push((states..cols, [0..dofs, dofs..states]));
            let wide = crate::lanes::has_avx512();
            let full = rows / CHAIN_ROWS * CHAIN_ROWS;
            let mut taps = Vec::new();
            for r in (0..full).step_by(CHAIN_ROWS) {
                let t = Taps::<CHAIN_ROWS>::gather(next, cols, states, r, &mut taps);
                for range in &ranges {
                    t.product(acc, cols, r, range, wide, out);
                }
            }
            let mut taps = Vec::new();
            for r in full..rows {
                let t = Taps::<1>::gather(next, cols, states, r, &mut taps);
                for range in &ranges {
                    t.product(acc, cols, r, range, wide, out);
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

/// Columns of a product and the state rows of `acc` that reach them.
type ColumnRange = (std::ops::Range<usize>, [std::ops::Range<usize>; 2]);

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
    #[inline(always)]
    fn product(
        &self,
        acc: &[f64],
        cols: usize,
        r: usize,
        (range, reach): &ColumnRange,
        wide: bool,
        out: &mut [f64],
    ) {
        let range = range.clone();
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

/// The states of block 0's basis vectors (the columns of `basis`, `2·per`
/// rows; unit vectors without one) of a state stacked as `stacking`, one
/// per lane: coordinate `j` (`u` coordinates first) on lane `j`. Into
/// reused buffers of `lanes` lanes.
pub(super) fn unit_states_into(
    stacking: Stacking,
    basis: Option<&DMatrix<f64>>,
    lanes: usize,
    u: &mut Lines,
    v: &mut Lines,
) {
    let per = stacking.per;
    for x in [&mut *u, &mut *v] {
        x.fill_zeros(stacking.dofs * lanes);
    }
    for j in 0..2 * per {
        for i in 0..2 * per {
            let value = match basis {
                Some(b) => b[(i, j)],
                None => f64::from(u8::from(i == j)),
            };
            let (x, d) = match i < per {
                true => (&mut *u, i),
                false => (&mut *v, i - per),
            };
            x[d * lanes + j] = value;
        }
    }
}

/// The dense map (`states` rows of `n_cols`, state columns then inputs)
/// of a block lower-triangular Toeplitz system (see
/// [`super::tabulate::Tabulable::blocks`]) stacked as `stacking`, from its
/// RK4 run on block 0's basis states ([`unit_states_into`]) and the inputs
/// after them: rows `u`, `v`, `lanes` apart.
pub(super) fn shifted_map(
    u: &[f64],
    v: &[f64],
    stacking: Stacking,
    lanes: usize,
    n_cols: usize,
    m: &mut Vec<f64>,
) {
    let states = 2 * stacking.dofs;
    // Every entry is written below: the old contents need no clearing.
    m.resize(states * n_cols, 0.0);
    for (r, dst) in m.chunks_exact_mut(n_cols).enumerate() {
        shifted_row(u, v, stacking, lanes, r, dst);
    }
}

/// Row `r` of [`shifted_map`]'s map into `dst` (its `n_cols` entries).
pub(super) fn shifted_row(
    u: &[f64],
    v: &[f64],
    stacking: Stacking,
    lanes: usize,
    r: usize,
    dst: &mut [f64],
) {
    let (dofs, per_block) = (stacking.dofs, stacking.per);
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

/// Each group of `blocks` rows of `m` (`cols` wide), summed in row order:
/// an output's sum over the blocks from its terms.
pub(super) fn summed_terms(m: &[f64], blocks: usize, cols: usize) -> Vec<f64> {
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

/// Block 0's basis-state responses (rows `u`, `v` of a state stacked as
/// `stacking`, `lanes` apart, the first `used` lanes) into the basis: each
/// block's `2·per` rows times `V⁻¹`.
pub(super) fn rows_to_basis(
    basis: &BlockBasis,
    stacking: Stacking,
    lanes: usize,
    used: usize,
    u: &mut [f64],
    v: &mut [f64],
    scratch: &mut Vec<f64>,
) {
    let (per, blocks) = (stacking.per, stacking.blocks());
    // Compiled for the CPU's widest vectors: every entry is the same
    // chain of fused multiply–adds on every path.
    crate::lanes::widest(
        #[inline(always)]
        || {
            let dim = 2 * per;
            let wide = crate::lanes::has_avx512();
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
pub(super) fn drop_between_clusters(
    basis: &BlockBasis,
    stacking: Stacking,
    n_cols: usize,
    m: &mut [f64],
) {
    let per = stacking.per;
    for k in 0..stacking.blocks() {
        for i in 0..2 * per {
            let r = stacking.coordinate_row(k, i);
            for j in 0..2 * per {
                if basis.cluster[i] != basis.cluster[j] {
                    m[r * n_cols + stacking.coordinate_row(k, j)] = 0.0;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
                    let r = stacking.coordinate_row(k, i);
                    for b in 0..=k {
                        for j in 0..2 * per {
                            let c = stacking.coordinate_row(b, j);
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
                Stacking {
                    dofs: blocks * per,
                    per,
                },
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
                let h = super::super::product::product(&v_inv, &g);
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
}
