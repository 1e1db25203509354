//! Dense matrix products in a fixed order of operations, so that they give
//! the same bits on every CPU: nalgebra hands products larger than 5×5 to
//! matrixmultiply, whose kernel (and so its rounding) is chosen at run
//! time. The step maps of the perturbation series go through a block basis
//! built and applied with these products, and a run resumed or sharded on
//! another machine must reproduce them exactly.

use nalgebra::DMatrix;

/// `a · b`: each entry summed over `k` in ascending order with fused
/// multiply–adds (exactly rounded, from the CPU or from the C library).
pub fn product(a: &DMatrix<f64>, b: &DMatrix<f64>) -> DMatrix<f64> {
    assert_eq!(a.ncols(), b.nrows(), "inner dimensions of a product");
    let mut c = DMatrix::zeros(a.nrows(), b.ncols());
    crate::lanes::widest(
        #[inline(always)]
        || columns(a, b, &mut c),
    );
    c
}

/// Entry `(i, j)` of `c` is `fma(a[i, k], b[k, j], ·)` over `k` ascending
/// from zero: register tiles of [`ROWS`] rows × [`COLS`] columns (one load
/// of `a` serves `COLS` columns), and for the edges the same sum one
/// column at a time. Every entry's operations are the same either way, so
/// the tiling does not change the bits. `c` comes in zero.
#[inline(always)]
fn columns(a: &DMatrix<f64>, b: &DMatrix<f64>, c: &mut DMatrix<f64>) {
    debug_assert!(c.iter().all(|&x| x == 0.0), "the product starts from zero");
    let (m, inner, n) = (a.nrows(), a.ncols(), b.ncols());
    let (a, b) = (a.as_slice(), b.as_slice());
    let c = c.as_mut_slice();
    let (full_rows, full_cols) = (m / ROWS * ROWS, n / COLS * COLS);
    for j in (0..full_cols).step_by(COLS) {
        for i in (0..full_rows).step_by(ROWS) {
            let mut acc = [[0.0; ROWS]; COLS];
            for k in 0..inner {
                let col: &[f64; ROWS] = a[k * m + i..][..ROWS].try_into().expect("ROWS entries");
                for (jj, acc) in acc.iter_mut().enumerate() {
                    let s = b[(j + jj) * inner + k];
                    for r in 0..ROWS {
                        acc[r] = col[r].mul_add(s, acc[r]);
                    }
                }
            }
            for (jj, acc) in acc.iter().enumerate() {
                c[(j + jj) * m + i..][..ROWS].copy_from_slice(acc);
            }
        }
    }
    // The last rows of the tiled columns, then the last columns.
    for j in 0..full_cols {
        edge(a, b, c, m, inner, j, full_rows..m);
    }
    for j in full_cols..n {
        edge(a, b, c, m, inner, j, 0..m);
    }
}

/// Rows `rows` of column `j` of `c = a·b` (`m` rows, `inner` terms), one
/// axpy per term. A function rather than a closure so that it is inlined
/// into the dispatched build (a closure left out of line would be compiled
/// for the baseline, its `mul_add` a call to the C library).
#[inline(always)]
fn edge(
    a: &[f64],
    b: &[f64],
    c: &mut [f64],
    m: usize,
    inner: usize,
    j: usize,
    rows: std::ops::Range<usize>,
) {
    let out = &mut c[j * m..][rows.clone()];
    for k in 0..inner {
        let s = b[j * inner + k];
        for (o, &x) in out.iter_mut().zip(&a[k * m..][rows.clone()]) {
            *o = x.mul_add(s, *o);
        }
    }
}

/// Rows of a register tile: two AVX2 vectors, one AVX-512 vector.
const ROWS: usize = 8;
/// Columns of a register tile.
const COLS: usize = 4;

#[cfg(test)]
mod tests {
    use super::*;

    fn matrix(r: usize, c: usize, seed: f64) -> DMatrix<f64> {
        DMatrix::from_fn(r, c, |i, j| ((i * 7 + j * 3) as f64 * 0.37 + seed).sin())
    }

    #[test]
    fn products_match_nalgebra_to_rounding() {
        for (m, k, n) in [(1, 1, 1), (3, 5, 2), (50, 50, 118), (7, 0, 4)] {
            let (a, b) = (matrix(m, k, 0.1), matrix(k, n, 0.7));
            let (ours, theirs) = (product(&a, &b), &a * &b);
            let tol = 1e-14 * (k as f64).max(1.0) * a.norm().max(1.0) * b.norm().max(1.0);
            assert!((ours - theirs).norm() <= tol, "{m}×{k}·{k}×{n}");
        }
    }

    /// The plain order of operations the tiles must reproduce.
    fn axpys(a: &DMatrix<f64>, b: &DMatrix<f64>) -> DMatrix<f64> {
        let mut c = DMatrix::zeros(a.nrows(), b.ncols());
        for j in 0..b.ncols() {
            for k in 0..a.ncols() {
                for i in 0..a.nrows() {
                    c[(i, j)] = a[(i, k)].mul_add(b[(k, j)], c[(i, j)]);
                }
            }
        }
        c
    }

    #[test]
    fn tiles_and_edges_sum_in_the_plain_order() {
        let bits = |x: &DMatrix<f64>| x.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
        // Whole tiles, edges of rows and of columns, and both.
        for (m, k, n) in [(8, 5, 4), (50, 50, 118), (13, 7, 9), (3, 4, 2), (16, 1, 5)] {
            let (a, b) = (matrix(m, k, 0.2), matrix(k, n, 0.9));
            assert_eq!(
                bits(&product(&a, &b)),
                bits(&axpys(&a, &b)),
                "{m}×{k}·{k}×{n}"
            );
        }
    }

    #[test]
    fn every_instruction_set_gives_the_same_bits() {
        let (a, b) = (matrix(50, 50, 0.3), matrix(50, 118, 1.1));
        let dispatched = product(&a, &b);
        let mut baseline = DMatrix::zeros(50, 118);
        columns(&a, &b, &mut baseline);
        let bits = |x: &DMatrix<f64>| x.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&dispatched), bits(&baseline));
    }
}
