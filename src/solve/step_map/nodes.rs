//! The track input over a stride at a few Chebyshev nodes instead of at
//! every RK4 stage time.
//!
//! Over a stride `[t_n, t_n + d]` every lane's input is `p_i(t_n) e^{jωτ}`
//! (`τ = t − t_n`, the maps' `HarmonicInput`): one entire function
//! of `τ` per frequency. Its interpolant at `K` Chebyshev nodes `s_k`,
//! `Σ_k ℓ_k(τ) e^{jωs_k}`, is within
//!
//! ```text
//! 2 (ωd/4)^K / K!
//! ```
//!
//! of it for `τ` in the stride (the Chebyshev interpolation bound, with
//! `|∂_τ^K e^{jωτ}| = ω^K`). So the map's columns of the stage-time inputs
//! `Γ_j` fold into `Γ̃_k = Σ_j Γ_j ℓ_k(τ_j)`, one per node: RK4's own result
//! for the interpolated input, which differs from the input itself by less
//! than [`NODE_TOL`] of its size at every frequency up to the band's top.
//! A stride of `S` output intervals and two substeps each has `4S + 1`
//! stage times; at the paper case's 60 Hz and 1 ms steps it needs 13, 17,
//! 21 and 28 nodes for `S` = 4, 8, 16 and 32, so longer strides carry far
//! fewer input columns per interval.

use std::f64::consts::PI;

/// The interpolation error allowed, relative to the input: below the
/// rounding of the stage-time sum it replaces. The bound holds for the
/// real and the imaginary part each, so the complex error is within
/// `√2` of it.
pub const NODE_TOL: f64 = 1e-15;

/// Nodes needed for `e^{jωτ}` over a stride of `d` seconds up to `omega`
/// rad/s: the least `K` whose bound `2 (ωd/4)^K / K!` is within
/// [`NODE_TOL`].
pub fn needed(omega: f64, d: f64) -> usize {
    let x = (omega * d / 4.0).abs();
    assert!(x.is_finite(), "a finite band and stride");
    let (mut k, mut bound) = (1usize, 2.0 * x);
    while bound > NODE_TOL {
        k += 1;
        bound *= x / k as f64;
    }
    k
}

/// The `k` Chebyshev nodes of the first kind on `[0, d]`, ascending.
pub fn chebyshev(k: usize, d: f64) -> Vec<f64> {
    (0..k)
        .map(|i| 0.5 * d * (1.0 - ((2 * i + 1) as f64 * PI / (2 * k) as f64).cos()))
        .collect()
}

/// `ℓ_k(τ_j)` at `[j * nodes.len() + k]`: the Lagrange basis of
/// `nodes` (Chebyshev nodes of [`chebyshev`]) at the times `taus`, by the
/// barycentric formula with the nodes' weights `(−1)^k sin((2k+1)π/2K)`.
pub fn lagrange(nodes: &[f64], taus: &[f64]) -> Vec<f64> {
    let k = nodes.len();
    let weight = |i: usize| {
        let s = ((2 * i + 1) as f64 * PI / (2 * k) as f64).sin();
        if i.is_multiple_of(2) { s } else { -s }
    };
    let mut l = vec![0.0; taus.len() * k];
    for (row, &tau) in l.chunks_exact_mut(k).zip(taus) {
        match nodes.iter().position(|&s| s == tau) {
            Some(i) => row[i] = 1.0,
            None => {
                for (i, (r, &s)) in row.iter_mut().zip(nodes).enumerate() {
                    *r = weight(i) / (tau - s);
                }
                let sum: f64 = row.iter().sum();
                row.iter_mut().for_each(|r| *r /= sum);
            }
        }
    }
    l
}

/// Folds the input columns of a map onto the nodes: from the Lagrange
/// weights `l` (`n × K`, [`lagrange`]) of `n` stage times and `wheels`
/// wheels, built once for every map of a piece.
#[derive(Debug, Clone)]
pub struct Folding {
    /// Folded input columns, `K · wheels`.
    inputs: usize,
    wheels: usize,
    /// Stage `j`'s weights spread over the folded input columns:
    /// `l[j·K + k]` at `[j·K·wheels + k·wheels + i]` for every wheel `i`,
    /// so that a stage's contribution to a row is one contiguous product.
    spread: Vec<f64>,
    /// A whole number of vectors of wheel values repeats a stage's wheels
    /// (`lcm(wheels, VECTOR)` entries).
    period: usize,
}

/// The widest vector of lanes the fold's inner loop is written for.
const VECTOR: usize = 8;

impl Folding {
    pub fn new(l: &[f64], k: usize, wheels: usize) -> Self {
        assert!(wheels > 0 && k > 0, "inputs to fold");
        let spread = l
            .chunks_exact(k)
            .flat_map(|lj| lj.iter().flat_map(|&w| std::iter::repeat_n(w, wheels)))
            .collect();
        let gcd = |mut a: usize, mut b: usize| {
            while b != 0 {
                (a, b) = (b, a % b);
            }
            a
        };
        Folding {
            inputs: k * wheels,
            wheels,
            spread,
            period: wheels / gcd(wheels, VECTOR) * VECTOR,
        }
    }

    /// The input columns of the `rows × (states + n·wheels)` matrix `m`
    /// (row-major; column `states + j·wheels + i` is wheel `i` at stage
    /// time `j`) folded onto the nodes: a `rows × (states + K·wheels)`
    /// matrix with wheel `i` at node `k` in column `states + k·wheels + i`.
    /// Every node's sum runs over the stage times in order, plain products
    /// and sums (the same bits on every CPU); a stage no wheel's input
    /// reaches adds nothing, and is skipped.
    pub fn apply(&self, m: &[f64], rows: usize, states: usize, out: &mut Vec<f64>) {
        crate::lanes::widest(
            #[inline(always)]
            || self.apply_rows(m, rows, states, out),
        )
    }

    #[inline(always)]
    fn apply_rows(&self, m: &[f64], rows: usize, states: usize, out: &mut Vec<f64>) {
        let (inputs, wheels) = (self.inputs, self.wheels);
        let n = self.spread.len() / inputs;
        let (from, to) = (states + n * wheels, states + inputs);
        let out = crate::lanes::zeroed(out, rows * to);
        let full = inputs / VECTOR * VECTOR;
        let mut pattern = vec![0.0; self.period];
        for (src, dst) in m
            .chunks_exact(from)
            .zip(out.chunks_exact_mut(to))
            .take(rows)
        {
            dst[..states].copy_from_slice(&src[..states]);
            let (src, dst) = (&src[states..], &mut dst[states..]);
            for (g, lj) in src
                .chunks_exact(wheels)
                .zip(self.spread.chunks_exact(inputs))
            {
                if g.iter().all(|&g| g == 0.0) {
                    continue;
                }
                for (p, x) in pattern.iter_mut().zip(g.iter().cycle()) {
                    *p = *x;
                }
                // `at`: where this vector's wheels start in the pattern.
                let mut at = 0;
                let (body, tail) = dst.split_at_mut(full);
                for (d, w) in body.chunks_exact_mut(VECTOR).zip(lj.chunks_exact(VECTOR)) {
                    // Whole vectors loaded before the one store: the
                    // compiler can then keep them in registers.
                    let load =
                        |x: &[f64]| -> [f64; VECTOR] { x.try_into().expect("a whole vector") };
                    let (g, w, mut sum) = (load(&pattern[at..at + VECTOR]), load(w), load(d));
                    // Plain products, not `mul_add`: outside the kernels
                    // compiled for the CPU's features it is a libm call.
                    for t in 0..VECTOR {
                        sum[t] += g[t] * w[t];
                    }
                    d.copy_from_slice(&sum);
                    at += VECTOR;
                    if at == self.period {
                        at = 0;
                    }
                }
                for ((d, &w), &g) in tail.iter_mut().zip(&lj[full..]).zip(&pattern[at..]) {
                    *d += g * w;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use num_complex::Complex64;

    /// The interpolant of `e^{jωτ}` at the nodes `needed` asks for is
    /// within `NODE_TOL` of it at a stride's stage times, for strides of
    /// 4 to 32 output steps of 1 ms at the paper's 60 Hz top (with the
    /// `√2` of a complex value and rounding); one node fewer is not (the
    /// bound is not loose by more than a node).
    #[test]
    fn the_nodes_interpolate_the_input_to_the_tolerance() {
        let omega = 2.0 * PI * 60.0;
        for stride in [4usize, 8, 16, 32] {
            let d = stride as f64 * 1e-3;
            let taus: Vec<f64> = (0..=4 * stride)
                .map(|j| j as f64 * d / (4 * stride) as f64)
                .collect();
            let err = |k: usize| {
                let nodes = chebyshev(k, d);
                let l = lagrange(&nodes, &taus);
                let mut worst = 0.0f64;
                for (row, &tau) in l.chunks_exact(k).zip(&taus) {
                    let p: Complex64 = row
                        .iter()
                        .zip(&nodes)
                        .map(|(&w, &s)| w * Complex64::from_polar(1.0, omega * s))
                        .sum();
                    worst = worst.max((p - Complex64::from_polar(1.0, omega * tau)).norm());
                }
                worst
            };
            let k = needed(omega, d);
            assert!(k < 4 * stride + 1, "stride {stride}: {k} nodes");
            assert!(err(k) <= 4.0 * NODE_TOL, "stride {stride}: {:e}", err(k));
            assert!(err(k - 1) > NODE_TOL, "stride {stride}: {:e}", err(k - 1));
        }
    }

    /// Folding sums each stage column times its node weights and leaves
    /// the state columns alone: one row, one state, two wheels, three
    /// stage times onto two nodes.
    #[test]
    fn fold_moves_stage_columns_onto_nodes() {
        let m = [9.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0];
        let l = [1.0, 0.0, 0.5, 0.5, 0.0, 1.0];
        let mut f = Vec::new();
        Folding::new(&l, 2, 2).apply(&m, 1, 1, &mut f);
        assert_eq!(
            f,
            vec![
                9.0,
                1.0 + 0.5 * 3.0,
                2.0 + 0.5 * 4.0,
                0.5 * 3.0 + 5.0,
                0.5 * 4.0 + 6.0
            ]
        );
    }

    /// The vectorised fold gives, bit for bit, each node's plain sum over
    /// the stage times in order: for wheel counts that fill vectors
    /// exactly, that need a longer pattern, and with partial last vectors.
    #[test]
    fn fold_is_the_plain_sum_in_order() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        for (wheels, n, k, states) in [
            (4usize, 25usize, 19usize, 6usize),
            (3, 13, 7, 4),
            (8, 9, 5, 2),
            (1, 5, 3, 1),
        ] {
            let rows = 3;
            let from = states + n * wheels;
            let mut m: Vec<f64> = (0..rows * from)
                .map(|_| rng.random_range(-1.0..1.0))
                .collect();
            // A stage no wheel's input reaches, in one row.
            m[from + states..from + states + wheels].fill(0.0);
            let l: Vec<f64> = (0..n * k).map(|_| rng.random_range(-1.0..1.0)).collect();
            let mut f = Vec::new();
            Folding::new(&l, k, wheels).apply(&m, rows, states, &mut f);
            let to = states + k * wheels;
            assert_eq!(f.len(), rows * to);
            for r in 0..rows {
                for c in 0..to {
                    let expected = match c < states {
                        true => m[r * from + c],
                        false => {
                            let (node, i) = ((c - states) / wheels, (c - states) % wheels);
                            let mut sum = 0.0;
                            for j in 0..n {
                                sum += m[r * from + states + j * wheels + i] * l[j * k + node];
                            }
                            sum
                        }
                    };
                    assert_eq!(
                        f[r * to + c].to_bits(),
                        expected.to_bits(),
                        "{wheels} wheels, row {r}, column {c}"
                    );
                }
            }
        }
    }
}
