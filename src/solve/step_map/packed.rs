//! Sparse linear maps packed for the stepping kernel ([`Packed`]), their
//! tiles stored once per tabulating thread ([`Pool`], [`Interner`],
//! [`Pools`]), and the grouping of a dense map's rows into panels by its
//! sparsity ([`components`], [`rows_by_blocks`]).
//!
//! A packed map is a list of panels of up to [`panel_rows`] destination
//! rows; each panel is summed over its tiles, a tile being the operand rows
//! the panel reads within one block of columns, with their coefficients.
//! The kernel ([`Packed::apply`]) holds a panel's rows of a block of lanes
//! in registers; its operand read is the crate's one `unsafe` outside
//! [`crate::lanes`].

use crate::lanes::row_mut;

/// Rows per panel of the product kernel on the CPU it runs on: six rows
/// of a 16-lane block are twelve of AVX-512's 32 registers (two loads per
/// six multiply–adds); with AVX2's 16 registers six rows (24 accumulators)
/// spill and three (12) do not, and three beat two and four there.
fn panel_rows() -> usize {
    if crate::lanes::has_avx512() { 6 } else { 3 }
}

/// One panel: `n_rows` destination rows, summed over its tiles.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct PanelHead {
    rows: u32,
    pub(super) n_rows: u32,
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
    pub(super) fn push(&mut self, n_rows: usize, ops: &[u32], coef: &[f64]) -> u32 {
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

    pub(super) fn bytes(&self) -> usize {
        self.coef.len() * 8 + self.ops.len() * 4 + self.tiles.len() * 16
    }

    /// Empties the pool, keeping its buffers for the next map.
    pub(super) fn clear(&mut self) {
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
pub(super) const MAX_POOLS: usize = 1 << (32 - POOL_SHIFT);

/// The tiles of every map of a case: one [`Pool`] per tabulating thread,
/// tile `t` the tile `t mod 2^POOL_SHIFT` of pool `t >> POOL_SHIFT`.
#[derive(Debug, Clone, Default, PartialEq)]
pub(crate) struct Pools(pub(super) Vec<Pool>);

impl Pools {
    #[inline(always)]
    fn tile(&self, t: u32) -> (&TileHead, &[u32], &[f64]) {
        self.0[(t >> POOL_SHIFT) as usize].tile(t & TILE_MASK)
    }

    pub(super) fn bytes(&self) -> usize {
        self.0.iter().map(Pool::bytes).sum()
    }
}

/// A [`Pool`] being filled from many maps, each distinct tile once: one
/// per tabulating thread, so that no thread waits for another's copies
/// (the first touch of a case's tens of megabytes of tiles was made under
/// a shared lock). A tile several threads meet is stored by each, a small
/// share of the maps.
pub(super) struct Interner {
    /// Its pool's number in [`Pools`].
    id: u32,
    pub(super) pool: Pool,
    seen: std::collections::HashMap<u64, Vec<u32>>,
}

impl Interner {
    pub(super) fn new(id: usize) -> Self {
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
    pub(super) fn intern(&mut self, mut packed: Packed, local: &Pool) -> Packed {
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
    pub(super) panels: Vec<PanelHead>,
    rows: Vec<u32>,
    /// Per panel, its tiles' indices: in the [`Pool`] it was packed into,
    /// then, once interned, in [`Pools`] (the pool in the high bits).
    pub(super) tiles: Vec<u32>,
    /// Multiply–adds per lane.
    pub(super) work: usize,
}

impl Packed {
    /// Packs the dense `n_rows × n_cols` matrix `m` (row-major) into `pool`.
    /// Row `r` goes to destination row `r`, column `c` reads operand
    /// row `op_of[c]`; rows are grouped by `groups` (each a list of row
    /// indices) into panels, each panel's columns by `block[c]` into tiles,
    /// and exact zeros are skipped.
    pub(super) fn new(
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

    pub(super) fn bytes(&self) -> usize {
        (self.rows.len() + self.tiles.len()) * 4 + self.panels.len() * 20
    }

    /// Destination rows.
    pub(super) fn n_rows(&self) -> usize {
        self.rows.len()
    }

    /// `out[row] = Σ coef · x[op]` for lanes `first .. first + W`: rows of
    /// stride `stride` in `x` and `out_stride` in `out`, the tiles in `pool`.
    #[inline(always)]
    pub(super) fn apply<const W: usize>(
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

/// Rows grouped by the connected components of the nonzero pattern of the
/// `n × n_cols` matrix `m`, whose first `n` columns are the rows' own
/// states and the rest inputs. Components in order of their first row.
pub(super) fn components(m: &[f64], n: usize, n_cols: usize) -> Vec<Vec<usize>> {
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
pub(super) fn rows_by_blocks(m: &[f64], n: usize, n_cols: usize, block: &[u32]) -> Vec<Vec<usize>> {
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

#[cfg(test)]
mod tests {
    use super::*;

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
}
