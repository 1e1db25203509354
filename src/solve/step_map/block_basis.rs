//! A real basis in which a time-invariant step map is block diagonal.
//!
//! The perturbation series' order-to-same-order blocks of its step maps are
//! RK4 over the averaged, time-invariant system `ẏ = L̄ y`: `Π_s R(h_s L̄)`
//! over an interval's substeps `h_s`, functions of `L̄` sharing its
//! invariant subspaces. In a basis of those subspaces (one per eigenvalue,
//! or per cluster of nearly equal ones) each such block is block diagonal,
//! and a step of the series multiplies every order by a few small blocks
//! instead of one dense `2n × 2n` block (paper Eqs. 15–18: every order obeys
//! the same averaged equations).
//!
//! The basis is `V = S Q Y` for a map `A`: `S` the Parlett–Reinsch
//! balancing, `Q` the real Schur vectors of the balanced map (`T = Qᵀ S⁻¹ A
//! S Q` quasi-upper triangular, 1×1 and 2×2 diagonal blocks), and `Y` unit
//! upper block-triangular with `T Y = Y D`, `D` zero between diagonal blocks
//! of different clusters (Bavely–Stewart block diagonalisation: one small
//! Sylvester equation per pair of blocks). Nearly equal eigenvalues stay in
//! one cluster, since separating them would take an ill-conditioned `Y`; a
//! basis whose condition or residual is not small is refused, and the
//! caller keeps the natural basis.

use super::product::product;
use nalgebra::{DMatrix, linalg::Schur, linalg::balancing::balance_parlett_reinsch};
use num_complex::Complex64;

/// Eigenvalues of the map closer than this are one cluster.
const CLUSTER: f64 = 1e-6;

/// The largest `‖V‖·‖V⁻¹‖ / dim` (Frobenius norms, whose product is at
/// least `dim`) of an accepted basis: the step maps' rounding grows by
/// about `‖V‖·‖V⁻¹‖` in the new basis. Seen: 80–125 on the paper's case,
/// 25–320 with 1–10 modes per span, 1–10 spans or half the speed, where
/// the maps in the basis agree with the RK4 lane solve to 3e-12 of the
/// peak.
const MAX_CONDITION: f64 = 1e3;

/// The largest `‖V⁻¹ A V − D‖ / ‖A‖` of an accepted basis, `D` the
/// cluster-block-diagonal part.
const MAX_RESIDUAL: f64 = 1e-12;

/// A basis `V` (columns) with its inverse, and the cluster of each basis
/// vector: `V⁻¹ A V` couples only vectors of the same cluster.
#[derive(Debug, Clone, PartialEq)]
pub struct BlockBasis {
    pub v: DMatrix<f64>,
    pub v_inv: DMatrix<f64>,
    pub cluster: Vec<usize>,
}

impl BlockBasis {
    /// The basis of the invariant subspaces of `a`, or `None` when the Schur
    /// iteration fails or the basis is ill-conditioned.
    pub fn new(a: &DMatrix<f64>) -> Option<Self> {
        let n = a.nrows();
        let mut b = a.clone();
        // b = S⁻¹ A S.
        let s = balance_parlett_reinsch(&mut b);
        let (q, t) = Schur::try_new(b, f64::EPSILON, 100 * n.max(1))?.unpack();
        let blocks = diagonal_blocks(&t);
        let cluster_of_block = clusters(&t, &blocks);
        let y = separate(&t, &blocks, &cluster_of_block)?;
        let y_inv = y.solve_upper_triangular(&DMatrix::identity(n, n))?;
        let mut v = product(&q, &y);
        let mut v_inv = product(&y_inv, &q.transpose());
        for i in 0..n {
            v.row_mut(i).scale_mut(s[i]);
            v_inv.column_mut(i).scale_mut(1.0 / s[i]);
        }
        // Unit columns: the scaling that about minimises ‖V‖·‖V⁻¹‖ (van der
        // Sluis), leaving `V⁻¹ A V` as block diagonal.
        for j in 0..n {
            let c = v.column(j).norm();
            if c > 0.0 {
                v.column_mut(j).unscale_mut(c);
                v_inv.row_mut(j).scale_mut(c);
            }
        }
        let mut cluster = vec![0; n];
        for (blk, &(start, len)) in blocks.iter().enumerate() {
            cluster[start..start + len].fill(cluster_of_block[blk]);
        }
        let basis = BlockBasis { v, v_inv, cluster };
        let condition = basis.v.norm() * basis.v_inv.norm() / n as f64;
        let residual = basis.off_cluster(a) / a.norm().max(f64::MIN_POSITIVE);
        (condition <= MAX_CONDITION && residual <= MAX_RESIDUAL).then_some(basis)
    }

    /// `‖(V⁻¹ A V)_{ij}‖` over the pairs `i, j` of different clusters.
    pub fn off_cluster(&self, a: &DMatrix<f64>) -> f64 {
        let d = product(&product(&self.v_inv, a), &self.v);
        let mut sum = 0.0;
        for j in 0..d.ncols() {
            for i in 0..d.nrows() {
                if self.cluster[i] != self.cluster[j] {
                    sum += d[(i, j)] * d[(i, j)];
                }
            }
        }
        sum.sqrt()
    }
}

/// `(start, size)` of the 1×1 and 2×2 diagonal blocks of the quasi-upper
/// triangular `t`.
fn diagonal_blocks(t: &DMatrix<f64>) -> Vec<(usize, usize)> {
    let n = t.nrows();
    let mut blocks = Vec::new();
    let mut i = 0;
    while i < n {
        let len = if i + 1 < n && t[(i + 1, i)] != 0.0 {
            2
        } else {
            1
        };
        blocks.push((i, len));
        i += len;
    }
    blocks
}

/// The eigenvalue of a diagonal block with non-negative imaginary part.
fn eigenvalue(t: &DMatrix<f64>, (i, len): (usize, usize)) -> Complex64 {
    if len == 1 {
        return Complex64::new(t[(i, i)], 0.0);
    }
    let (a, b, c, d) = (t[(i, i)], t[(i, i + 1)], t[(i + 1, i)], t[(i + 1, i + 1)]);
    let half = 0.5 * (a - d);
    let disc = Complex64::new(half * half + b * c, 0.0).sqrt();
    let z = Complex64::new(0.5 * (a + d), 0.0) + disc;
    Complex64::new(z.re, z.im.abs())
}

/// The cluster of every diagonal block: blocks whose eigenvalues are
/// within [`CLUSTER`] of each other, transitively.
fn clusters(t: &DMatrix<f64>, blocks: &[(usize, usize)]) -> Vec<usize> {
    let lambda: Vec<Complex64> = blocks.iter().map(|&b| eigenvalue(t, b)).collect();
    let mut id: Vec<usize> = (0..blocks.len()).collect();
    fn root(id: &mut [usize], mut i: usize) -> usize {
        while id[i] != i {
            id[i] = id[id[i]];
            i = id[i];
        }
        i
    }
    for i in 0..blocks.len() {
        for j in 0..i {
            if (lambda[i] - lambda[j]).norm() <= CLUSTER * lambda[i].norm().max(1.0) {
                let (ri, rj) = (root(&mut id, i), root(&mut id, j));
                id[ri.max(rj)] = ri.min(rj);
            }
        }
    }
    (0..blocks.len()).map(|i| root(&mut id, i)).collect()
}

/// The unit upper block-triangular `Y` with `T Y = Y D`, `D_IJ = 0` for
/// blocks `I`, `J` of different clusters: column block by column block,
/// from the diagonal up,
/// `T_II Y_IJ − Y_IJ T_JJ − D_IJ = Σ_{I<K<J} (Y_IK D_KJ − T_IK Y_KJ) − T_IJ`.
fn separate(
    t: &DMatrix<f64>,
    blocks: &[(usize, usize)],
    cluster: &[usize],
) -> Option<DMatrix<f64>> {
    let n = t.nrows();
    let mut y = DMatrix::identity(n, n);
    let mut d = DMatrix::zeros(n, n);
    for &(s, l) in blocks {
        d.view_mut((s, s), (l, l))
            .copy_from(&t.view((s, s), (l, l)));
    }
    for jb in 0..blocks.len() {
        let (sj, lj) = blocks[jb];
        for ib in (0..jb).rev() {
            let (si, li) = blocks[ib];
            let mut r = -t.view((si, sj), (li, lj)).clone_owned();
            for &(sk, lk) in &blocks[ib + 1..jb] {
                r += y.view((si, sk), (li, lk)) * d.view((sk, sj), (lk, lj));
                r -= t.view((si, sk), (li, lk)) * y.view((sk, sj), (lk, lj));
            }
            if cluster[ib] == cluster[jb] {
                d.view_mut((si, sj), (li, lj)).copy_from(&(-r));
            } else {
                let x = sylvester(
                    &t.view((si, si), (li, li)).clone_owned(),
                    &t.view((sj, sj), (lj, lj)).clone_owned(),
                    &r,
                )?;
                y.view_mut((si, sj), (li, lj)).copy_from(&x);
            }
        }
    }
    Some(y)
}

/// `X` with `P X − X Q = R` for blocks of at most 2×2, through its
/// Kronecker form `(I ⊗ P − Qᵀ ⊗ I) vec X = vec R`.
fn sylvester(p: &DMatrix<f64>, q: &DMatrix<f64>, r: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    let (m, k) = (p.nrows(), q.nrows());
    let mut a = DMatrix::zeros(m * k, m * k);
    for c in 0..k {
        for i in 0..m {
            for j in 0..m {
                a[(c * m + i, c * m + j)] += p[(i, j)];
            }
            for c2 in 0..k {
                a[(c * m + i, c2 * m + i)] -= q[(c2, c)];
            }
        }
    }
    let x = a
        .lu()
        .solve(&nalgebra::DVector::from_column_slice(r.as_slice()))?;
    Some(DMatrix::from_column_slice(m, k, x.as_slice()))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The RK4 step of a damped two-mass chain beside a free damped
    /// oscillator.
    fn step_map(h: f64) -> DMatrix<f64> {
        let k = DMatrix::from_row_slice(3, 3, &[2e4, -1e4, 0.0, -1e4, 1e4, 0.0, 0.0, 0.0, 1e4]);
        let c = DMatrix::from_row_slice(3, 3, &[20.0, -10.0, 0.0, -10.0, 15.0, 0.0, 0.0, 0.0, 7.0]);
        let m = [1.0, 3.0, 1.0];
        let mut l = DMatrix::zeros(6, 6);
        for i in 0..3 {
            l[(i, 3 + i)] = 1.0;
            for j in 0..3 {
                l[(3 + i, j)] = -k[(i, j)] / m[i];
                l[(3 + i, 3 + j)] = -c[(i, j)] / m[i];
            }
        }
        let hl = &l * h;
        let i = DMatrix::<f64>::identity(6, 6);
        let hl2 = &hl * &hl;
        &i + &hl + &hl2 * 0.5 + &hl2 * &hl / 6.0 + &hl2 * &hl2 / 24.0
    }

    /// Two identical free oscillators (the same mode of two equal spans):
    /// a repeated eigenvalue, kept in one cluster.
    #[test]
    fn keeps_a_repeated_eigenvalue_together() {
        let h = 1e-3;
        let one = |x: f64, v: f64| (x + h * v, v - h * (1e4 * x + 3.0 * v));
        let mut a = DMatrix::zeros(4, 4);
        for j in 0..4 {
            let mut e = [0.0; 4];
            e[j] = 1.0;
            let (x0, v0) = one(e[0], e[2]);
            let (x1, v1) = one(e[1], e[3]);
            a.set_column(j, &nalgebra::DVector::from_column_slice(&[x0, x1, v0, v1]));
        }
        let basis = BlockBasis::new(&a).expect("a well-conditioned basis");
        assert!(basis.off_cluster(&a) <= 1e-13 * a.norm());
        assert!(basis.cluster.iter().all(|&c| c == basis.cluster[0]));
    }

    #[test]
    fn block_diagonalises_every_function_of_the_same_system() {
        let a = step_map(1e-3);
        let basis = BlockBasis::new(&a).expect("a well-conditioned basis");
        assert!(basis.off_cluster(&a) <= 1e-13 * a.norm());
        // Another step length: the same invariant subspaces.
        let other = step_map(0.37e-3);
        assert!(basis.off_cluster(&other) <= 1e-12 * other.norm());
        let id = &basis.v * &basis.v_inv - DMatrix::<f64>::identity(6, 6);
        assert!(id.norm() <= 1e-12, "{}", id.norm());
        // Three distinct complex pairs: three clusters of two.
        let mut sizes = std::collections::BTreeMap::new();
        for &c in &basis.cluster {
            *sizes.entry(c).or_insert(0) += 1;
        }
        assert!(sizes.values().all(|&s| s == 2), "{sizes:?}");
    }
}
