//! The time-averaged contact operator of the perturbation series: the
//! exact averages `C̄_c`, `K̄_c` of the contact part of `C(t)`, `K(t)` over
//! the window ([`averaged_contact`]), and their sparse rows applied to a
//! block of lanes (`AveragedContact`).

use nalgebra::DMatrix;

use crate::lanes::{lane_barrier, row, row_mut};
use crate::model::System;
use crate::model::quadrature::GAUSS_8;

/// The time averages `(C̄_c, K̄_c)` of the contact part of `C(t)`, `K(t)` over `[0, end]`.
pub fn averaged_contact(sys: &System, end: f64) -> (DMatrix<f64>, DMatrix<f64>) {
    let n = sys.n_dofs();
    let mut c = DMatrix::zeros(n, n);
    let mut k = DMatrix::zeros(n, n);
    let mut nodes = vec![0.0];
    nodes.extend(sys.crossing_times(end));
    nodes.push(end);
    let shortest = sys.bridge.shortest_half_wave();
    let max_dt = if shortest.is_finite() {
        shortest / sys.speed
    } else {
        end
    };
    let mut cfg = sys.new_configuration();
    for w in nodes.windows(2) {
        let (a, b) = (w[0], w[1]);
        let side = 0.5 * (a + b);
        let pieces = ((b - a) / max_dt).ceil().max(1.0) as usize;
        let h = (b - a) / pieces as f64;
        for p in 0..pieces {
            let mid = a + (p as f64 + 0.5) * h;
            for (x, wt) in GAUSS_8 {
                let t = mid + 0.5 * h * x;
                sys.configure(t, side, &mut cfg);
                let (cc, kc) = sys.contact_matrices(&cfg);
                let weight = 0.5 * h * wt / end;
                c += cc * weight;
                k += kc * weight;
            }
        }
    }
    (c, k)
}

/// One row of a sparse operator: its DOF and `(column, c̄, k̄)` entries.
type SparseRow = (usize, Vec<(usize, f64, f64)>);

/// The averaged contact operator in sparse row form over the DOFs it
/// touches (wheels and bridge modes).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct AveragedContact {
    /// Coupled-system DOFs with a non-zero row or column, in order.
    dofs: Vec<usize>,
    /// Per touched row: its DOF and its entries `(column position in
    /// dofs, c̄, k̄)`.
    rows: Vec<SparseRow>,
    /// Per coupled-system DOF, its index in `rows` (if it has a row).
    row_of: Vec<Option<usize>>,
}

impl AveragedContact {
    pub(crate) fn new(c: &DMatrix<f64>, k: &DMatrix<f64>) -> Self {
        let n = c.nrows();
        // Entries that vanish analytically (e.g. ∫ sin nπξ · sin mπξ over a
        // whole span, n ≠ m) come out of the quadrature at rounding level;
        // dropping them below 1e-13 of the largest entry of the same matrix
        // row changes nothing but the work.
        let row_scale: Vec<(f64, f64)> =
            (0..n).map(|i| (c.row(i).amax(), k.row(i).amax())).collect();
        let nonzero = |i: usize, j: usize| {
            c[(i, j)].abs() > 1e-13 * row_scale[i].0 || k[(i, j)].abs() > 1e-13 * row_scale[i].1
        };
        let dofs: Vec<usize> = (0..n)
            .filter(|&i| (0..n).any(|j| nonzero(i, j) || nonzero(j, i)))
            .collect();
        let rows: Vec<SparseRow> = dofs
            .iter()
            .filter(|&&i| dofs.iter().any(|&j| nonzero(i, j)))
            .map(|&i| {
                let entries = dofs
                    .iter()
                    .enumerate()
                    .filter(|&(_, &j)| nonzero(i, j))
                    .map(|(p, &j)| {
                        let keep =
                            |x: f64, scale: f64| if x.abs() > 1e-13 * scale { x } else { 0.0 };
                        (
                            p,
                            keep(c[(i, j)], row_scale[i].0),
                            keep(k[(i, j)], row_scale[i].1),
                        )
                    })
                    .collect();
                (i, entries)
            })
            .collect();
        let mut row_of = vec![None; n];
        for (r, (i, _)) in rows.iter().enumerate() {
            row_of[*i] = Some(r);
        }
        AveragedContact { dofs, rows, row_of }
    }

    /// The row of DOF `d` in the product, if it has one.
    #[inline(always)]
    pub(crate) fn row_of(&self, d: usize) -> Option<usize> {
        self.row_of[d]
    }

    /// Rows (of one block) of scratch [`Self::differences_block`] and
    /// [`Self::products_block`] fill.
    pub(crate) fn scratch_rows(&self) -> usize {
        2 * self.dofs.len() + self.rows.len()
    }

    /// `u_prev − u`, `v_prev − v` of the touched DOFs on one block into rows
    /// `p` (position in `dofs`) and `dofs.len() + p` of `diff` (stride `W`),
    /// with `prev = None` meaning zero. Order k's right-hand side
    /// `(C̄ − C(t))ẏ_{k−1} + …` and its own `−C̄_c ẏ_k − K̄_c y_k` are one
    /// sparse product of these (the operator is linear, so the two
    /// applications merge), and each difference is formed once, not once
    /// per entry that reads it.
    #[inline(always)]
    pub(crate) fn differences_block<const W: usize>(
        &self,
        prev: Option<(&[f64], &[f64])>,
        u: &[f64],
        v: &[f64],
        s_in: usize,
        diff: &mut [f64],
    ) {
        let nd = self.dofs.len();
        let rows = diff.as_chunks_mut::<W>().0;
        for (p, &d) in self.dofs.iter().enumerate() {
            lane_barrier();
            let (ud, vd) = (*row::<W>(u, d, s_in), *row::<W>(v, d, s_in));
            let (mut du, mut dv) = ([0.0; W], [0.0; W]);
            match prev {
                Some((up, vp)) => {
                    let (upd, vpd) = (*row::<W>(up, d, s_in), *row::<W>(vp, d, s_in));
                    for l in 0..W {
                        du[l] = upd[l] - ud[l];
                        dv[l] = vpd[l] - vd[l];
                    }
                }
                None => {
                    for l in 0..W {
                        du[l] = -ud[l];
                        dv[l] = -vd[l];
                    }
                }
            }
            rows[p] = du;
            rows[nd + p] = dv;
        }
    }

    /// Row `r` of `C̄_c Δv + K̄_c Δu` from the differences of
    /// [`Self::differences_block`], summed in entry order from zero.
    #[inline(always)]
    fn product_row<const W: usize>(&self, r: usize, diff: &[f64]) -> [f64; W] {
        let nd = self.dofs.len();
        let diff = diff.as_chunks::<W>().0;
        let mut acc = [0.0; W];
        for &e in &self.rows[r].1 {
            lane_barrier();
            entry::<W>(e, nd, diff, &mut acc);
        }
        acc
    }

    /// Every row of `C̄_c Δv + K̄_c Δu` (the differences in the first
    /// `2·dofs` rows of `scratch`) into the rows after them, row `r` at
    /// `2·dofs + r`: each summed as [`Self::product_row`] sums it, four
    /// rows at a time. One row's sum is a chain of dependent multiply–adds;
    /// four chains side by side keep the FMA units busy (the same
    /// operations per row, so the same bits).
    #[inline(always)]
    // `j` steps through four rows' entries at once.
    #[allow(clippy::needless_range_loop)]
    pub(crate) fn products_block<const W: usize>(&self, scratch: &mut [f64]) {
        const G: usize = 4;
        let nd = self.dofs.len();
        let (diff, prod) = scratch.split_at_mut(2 * nd * W);
        let rows_of_diff = diff.as_chunks::<W>().0;
        let groups = self.rows.len() / G;
        for g in 0..groups {
            let rows: [&[(usize, f64, f64)]; G] =
                std::array::from_fn(|q| &self.rows[g * G + q].1[..]);
            let common = rows.iter().map(|r| r.len()).min().unwrap_or(0);
            let mut acc = [[0.0; W]; G];
            for j in 0..common {
                lane_barrier();
                for q in 0..G {
                    entry::<W>(rows[q][j], nd, rows_of_diff, &mut acc[q]);
                }
            }
            for q in 0..G {
                for &e in &rows[q][common..] {
                    lane_barrier();
                    entry::<W>(e, nd, rows_of_diff, &mut acc[q]);
                }
                *row_mut::<W>(prod, g * G + q, W) = acc[q];
            }
        }
        for r in groups * G..self.rows.len() {
            *row_mut::<W>(prod, r, W) = self.product_row::<W>(r, diff);
        }
    }

    /// Row `r` of the product [`Self::products_block`] left in `scratch`.
    #[inline(always)]
    pub(crate) fn product<const W: usize>(&self, r: usize, scratch: &[f64]) -> [f64; W] {
        *row::<W>(scratch, 2 * self.dofs.len() + r, W)
    }
}

/// `acc += c̄ Δv + k̄ Δu` for one entry `(p, c̄, k̄)` of a row of the
/// averaged contact operator (`Δu`, `Δv` at rows `p`, `nd + p` of `diff`,
/// rows of `W` lanes).
#[inline(always)]
fn entry<const W: usize>(
    (p, c, k): (usize, f64, f64),
    nd: usize,
    diff: &[[f64; W]],
    acc: &mut [f64; W],
) {
    let (du, dv) = (diff[p], diff[nd + p]);
    for l in 0..W {
        acc[l] = c.mul_add(dv[l], k.mul_add(du[l], acc[l]));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lanes::BLOCK;
    use crate::model::testing::paper_system;

    /// Four rows at a time give each row's sum with exactly
    /// [`AveragedContact::product_row`]'s bits: on the paper case's averaged
    /// contact (rows of unequal lengths, a partial last group) and at both
    /// block widths.
    #[test]
    fn interleaved_products_are_the_rows_sums() {
        let sys = paper_system();
        let (cbar, kbar) = averaged_contact(&sys, 2.0);
        let avg = AveragedContact::new(&cbar, &kbar);
        let lens: Vec<usize> = avg.rows.iter().map(|r| r.1.len()).collect();
        assert!(
            !lens.len().is_multiple_of(4),
            "a partial last group: {lens:?}"
        );
        assert!(lens.iter().any(|&l| l != lens[0]), "rows of unequal length");
        fn check<const W: usize>(avg: &AveragedContact) {
            let nd = avg.dofs.len();
            let mut scratch = vec![0.0; avg.scratch_rows() * W];
            for (i, x) in scratch[..2 * nd * W].iter_mut().enumerate() {
                *x = ((i * 7919) % 1013) as f64 / 97.0 - 5.0;
            }
            avg.products_block::<W>(&mut scratch);
            for r in 0..avg.rows.len() {
                let want = avg.product_row::<W>(r, &scratch[..2 * nd * W]);
                let got = avg.product::<W>(r, &scratch);
                for l in 0..W {
                    assert_eq!(got[l].to_bits(), want[l].to_bits(), "row {r} lane {l}");
                }
            }
        }
        check::<BLOCK>(&avg);
        check::<1>(&avg);
    }
}
