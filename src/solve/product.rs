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
    crate::simd::widest(
        #[inline(always)]
        || columns(a, b, &mut c),
    );
    c
}

/// Column `j` of `c` is `Σ_k a[:, k] b[k, j]`: axpys down `a`'s columns,
/// contiguous in nalgebra's column-major storage, so they vectorise.
#[inline(always)]
fn columns(a: &DMatrix<f64>, b: &DMatrix<f64>, c: &mut DMatrix<f64>) {
    let m = a.nrows();
    let a = a.as_slice();
    for (j, out) in c.as_mut_slice().chunks_exact_mut(m.max(1)).enumerate() {
        for (k, col) in a.chunks_exact(m.max(1)).enumerate() {
            let s = b[(k, j)];
            for (o, &x) in out.iter_mut().zip(col) {
                *o = x.mul_add(s, *o);
            }
        }
    }
}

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
