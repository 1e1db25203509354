//! Moments of an output's time derivative, for crossing rates.
//!
//! An output is `X(t) = Re ∫ o(ω,t) dZ(ω)` with `o = A(ω,t)·e^{jωt}` (the
//! paper's `H·e^{jωt}`). Its derivative `Ẋ = Re ∫ ȯ dZ`, `ȯ = (Ȧ + jωA)e^{jωt}`,
//! is not the locally stationary `jω·o`: the modulation `A` changes as the
//! train moves on, and it carries the bridge's free vibration excited at
//! entry and at every support. So the rate statistics come from `ȯ` itself:
//!
//! ```text
//! λ2(t) = σ_Ẋ²    = ∫ |ȯ|² S df
//! c(t)  = E[X Ẋ]  = ∫ Re(ō·ȯ) S df
//! λ1(t)           = ∫ Im(ō·ȯ) S df
//! ```
//!
//! (`S` the one-sided per-Hz weight of the σ² integral). For a stationary
//! process they are the classical `λ2 = ∫ω²S`, `c = 0`, `λ1 = ∫ωS`; `λ1` is
//! the non-stationary first moment of Michaelov, Sarkani & Lutes (1999),
//! "Spectral characteristics of nonstationary random processes — a critical
//! review", Structural Safety 21, 223–244, which enters Vanmarcke's
//! bandwidth.
//!
//! `ȯ` is taken by finite differences of the demodulated amplitude on the
//! output grid: `ȯ_n = Σ_k c_k·o_{n+k}·e^{−jωkΔt} + jω·o_n`, which is exact
//! for the steady harmonic part and differences only what `A` does. Five
//! points (fourth order), centred where possible; no stencil reaches across
//! a support crossing (where `φ'` jumps and with it velocities, contact
//! forces and accelerations): near one the stencil slides to the crossing's
//! side of `t_n`, and pieces shorter than five points use what they have.

use crate::solve::{FrfChunk, TimeGrid};

/// Points per stencil where the piece between crossings is long enough.
const POINTS: usize = 5;

/// Finite-difference weights of the first derivative at 0 from values at
/// `offsets` (in steps; Fornberg 1988, "Generation of finite difference
/// formulas on arbitrarily spaced grids", Math. Comp. 51, 699–706).
pub fn derivative_weights(offsets: &[f64]) -> Vec<f64> {
    let n = offsets.len();
    // c[j][m]: weight of point j for the m-th derivative, m = 0, 1.
    let mut c = vec![[0.0; 2]; n];
    if n == 0 {
        return Vec::new();
    }
    c[0][0] = 1.0;
    let mut c1 = 1.0;
    for i in 1..n {
        let mut c2 = 1.0;
        for j in 0..i {
            let c3 = offsets[i] - offsets[j];
            c2 *= c3;
            if j == i - 1 {
                c[i][1] = c1 * (c[i - 1][0] - offsets[i - 1] * c[i - 1][1]) / c2;
                c[i][0] = -c1 * offsets[i - 1] * c[i - 1][0] / c2;
            }
            c[j][1] = (offsets[i] * c[j][1] - c[j][0]) / c3;
            c[j][0] = offsets[i] * c[j][0] / c3;
        }
        c1 = c2;
    }
    c.iter().map(|w| w[1]).collect()
}

/// The stencil of every output time: `(first index, weights)` per time,
/// weights already divided by `Δt`.
#[derive(Debug, Clone, PartialEq)]
pub struct Stencils {
    pub step: f64,
    pub at: Vec<(usize, Vec<f64>)>,
}

impl Stencils {
    /// Stencils on `grid` that stay between the `crossings` (s). An output
    /// on a crossing is its right limit, so it belongs to the piece after it.
    pub fn new(grid: &TimeGrid, crossings: &[f64]) -> Self {
        let n = grid.len();
        let tol = 1e-9 * grid.step;
        let piece: Vec<usize> = (0..n)
            .map(|k| {
                let t = grid.time(k);
                crossings.iter().filter(|&&c| c <= t + tol).count()
            })
            .collect();
        let mut at = Vec::with_capacity(n);
        // `piece` does not decrease: each run of equal values is one piece.
        for run in piece.chunk_by(|a, b| a == b) {
            let (lo, hi) = (at.len(), at.len() + run.len() - 1);
            let len = run.len().min(POINTS);
            for k in lo..=hi {
                // Centred, then slid inside [lo, hi].
                let first = k.saturating_sub(len / 2).max(lo).min(hi + 1 - len);
                let offsets: Vec<f64> = (first..first + len).map(|i| i as f64 - k as f64).collect();
                let w = if len < 2 {
                    vec![0.0; len]
                } else {
                    derivative_weights(&offsets)
                        .into_iter()
                        .map(|c| c / grid.step)
                        .collect()
                };
                at.push((first, w));
            }
        }
        Stencils {
            step: grid.step,
            at,
        }
    }
}

/// One chunk's shares of the rate moments of every output and time
/// (`[o * times + n]`), summed like [`super::variance_share`] with the
/// weights `w_j·S(f_j)`: `λ2`, `c = E[XẊ]` and `λ1` of the module docs.
#[derive(Debug, Clone, PartialEq)]
pub struct RateShares {
    pub lambda2: Vec<f64>,
    pub cross: Vec<f64>,
    pub lambda1: Vec<f64>,
}

/// The rate-moment shares of `chunk`, with `psd_per_hz[j]` and the global
/// trapezoid `weights[j]` of its frequencies. Compiled for AVX-512 or AVX2
/// when the CPU has them ([`crate::lanes::widest`]; no `mul_add` here, and
/// the compiler fuses nothing by itself, so the same bits on every build).
pub fn rate_shares(
    chunk: &FrfChunk,
    psd_per_hz: &[f64],
    weights: &[f64],
    stencils: &Stencils,
) -> RateShares {
    crate::lanes::widest(
        #[inline(always)]
        || rate_shares_generic(chunk, psd_per_hz, weights, stencils),
    )
}

#[inline(always)]
fn rate_shares_generic(
    chunk: &FrfChunk,
    psd_per_hz: &[f64],
    weights: &[f64],
    stencils: &Stencils,
) -> RateShares {
    let l = chunk.freqs_hz.len();
    let times = chunk.times;
    assert_eq!(stencils.at.len(), times, "one stencil per output time");
    let w: Vec<f64> = weights.iter().zip(psd_per_hz).map(|(w, s)| w * s).collect();
    let omega: Vec<f64> = chunk
        .freqs_hz
        .iter()
        .map(|f| 2.0 * std::f64::consts::PI * f)
        .collect();
    // e^{−jω·kΔt} for the offsets a stencil can have, k = −(P−1) … P−1.
    let reach = POINTS as isize - 1;
    let shift: Vec<(Vec<f64>, Vec<f64>)> = (-reach..=reach)
        .map(|k| {
            omega
                .iter()
                .map(|om| {
                    let (s, c) = (-om * k as f64 * stencils.step).sin_cos();
                    (c, s)
                })
                .unzip()
        })
        .collect();
    let len = chunk.outputs * times;
    let mut out = RateShares {
        lambda2: vec![0.0; len],
        cross: vec![0.0; len],
        lambda1: vec![0.0; len],
    };
    let (mut dr, mut di) = (vec![0.0; l], vec![0.0; l]);
    for o in 0..chunk.outputs {
        for n in 0..times {
            let (first, cw) = &stencils.at[n];
            let base = (o * times + n) * l;
            let (or, oi) = (&chunk.re[base..base + l], &chunk.im[base..base + l]);
            // jω·o_n
            let (omega, dr, di) = (&omega[..l], &mut dr[..l], &mut di[..l]);
            for j in 0..l {
                dr[j] = -omega[j] * oi[j];
                di[j] = omega[j] * or[j];
            }
            for (p, &c) in cw.iter().enumerate() {
                let m = first + p;
                let (er, ei) = &shift[(m as isize - n as isize + reach) as usize];
                let b = (o * times + m) * l;
                let (mr, mi) = (&chunk.re[b..b + l], &chunk.im[b..b + l]);
                // Equal lengths, so the loop is free of bounds checks and vectorises.
                let (er, ei, dr, di) = (&er[..l], &ei[..l], &mut dr[..l], &mut di[..l]);
                for j in 0..l {
                    dr[j] += c * (mr[j] * er[j] - mi[j] * ei[j]);
                    di[j] += c * (mr[j] * ei[j] + mi[j] * er[j]);
                }
            }
            let (mut l2, mut cr, mut l1) = (0.0, 0.0, 0.0);
            let (w, dr, di) = (&w[..l], &dr[..l], &di[..l]);
            for j in 0..l {
                l2 += w[j] * (dr[j] * dr[j] + di[j] * di[j]);
                // ō·ȯ = (or − j·oi)(dr + j·di)
                cr += w[j] * (or[j] * dr[j] + oi[j] * di[j]);
                l1 += w[j] * (or[j] * di[j] - oi[j] * dr[j]);
            }
            let i = o * times + n;
            (out.lambda2[i], out.cross[i], out.lambda1[i]) = (l2, cr, l1);
        }
    }
    out
}

/// Per output time, from summed and scaled moments: `σ_Ẋ`, the correlation
/// `ρ = E[XẊ]/(σ σ_Ẋ)` (0 where either vanishes) and Vanmarcke's bandwidth
/// `q = sqrt(1 − λ1²/(λ0 λ2))` (1 where undefined).
pub fn rate_statistics(variance: f64, lambda2: f64, cross: f64, lambda1: f64) -> (f64, f64, f64) {
    let sd_rate = lambda2.max(0.0).sqrt();
    let sd = variance.max(0.0).sqrt();
    let rho = if sd > 0.0 && sd_rate > 0.0 {
        (cross / (sd * sd_rate)).clamp(-1.0, 1.0)
    } else {
        0.0
    };
    let q = if variance > 0.0 && lambda2 > 0.0 {
        (1.0 - lambda1 * lambda1 / (variance * lambda2))
            .clamp(0.0, 1.0)
            .sqrt()
    } else {
        1.0
    };
    (sd_rate, rho, q)
}

#[cfg(test)]
mod tests {
    use super::*;
    use num_complex::Complex64;

    #[test]
    fn fornberg_weights_are_the_classical_ones() {
        let w = derivative_weights(&[-2.0, -1.0, 0.0, 1.0, 2.0]);
        let exact = [1.0 / 12.0, -2.0 / 3.0, 0.0, 2.0 / 3.0, -1.0 / 12.0];
        for (a, b) in w.iter().zip(exact) {
            assert!((a - b).abs() < 1e-14, "{w:?}");
        }
        let w = derivative_weights(&[0.0, 1.0, 2.0, 3.0, 4.0]);
        let exact = [-25.0 / 12.0, 4.0, -3.0, 4.0 / 3.0, -1.0 / 4.0];
        for (a, b) in w.iter().zip(exact) {
            assert!((a - b).abs() < 1e-13, "{w:?}");
        }
        assert_eq!(derivative_weights(&[0.0, 1.0]), vec![-1.0, 1.0]);
    }

    #[test]
    fn stencils_stay_on_their_side_of_a_crossing() {
        let grid = TimeGrid::new(1.0, 0.1);
        // A crossing between t = 0.3 and 0.4, and one exactly on t = 0.7.
        let s = Stencils::new(&grid, &[0.35, 0.7]);
        let piece = |i: usize| match grid.time(i) {
            t if t < 0.35 => 0,
            t if t < 0.7 - 1e-12 => 1,
            _ => 2,
        };
        for (k, (first, w)) in s.at.iter().enumerate() {
            for i in *first..first + w.len() {
                assert_eq!(piece(i), piece(k), "stencil of {k} reaches {i}");
            }
            assert!(w.len() >= 3, "{k}: {} points", w.len());
            // Weights of a first derivative sum to zero.
            assert!(w.iter().sum::<f64>().abs() < 1e-9);
        }
        // Away from both: centred.
        assert_eq!(s.at[9].0, 7);
        assert_eq!(s.at[9].1.len(), 4);
    }

    fn chunk_of(f: &[f64], times: usize, o: impl Fn(usize, usize) -> Complex64) -> FrfChunk {
        let mut c = FrfChunk::zeros(f, times, 1);
        for n in 0..times {
            let lanes: Vec<Complex64> = (0..f.len()).map(|j| o(n, j)).collect();
            let row: Vec<f64> = lanes
                .iter()
                .map(|z| z.re)
                .chain(lanes.iter().map(|z| z.im))
                .collect();
            c.store(0, n, &row);
        }
        c
    }

    #[test]
    fn a_stationary_harmonic_has_the_classical_moments_exactly() {
        let f = [3.0, 40.0];
        let grid = TimeGrid::new(0.2, 0.001);
        let st = Stencils::new(&grid, &[]);
        let amp = [Complex64::new(0.3, -0.2), Complex64::new(-1.0, 0.5)];
        let c = chunk_of(&f, grid.len(), |n, j| {
            amp[j] * Complex64::from_polar(1.0, 2.0 * std::f64::consts::PI * f[j] * grid.time(n))
        });
        let r = rate_shares(&c, &[1.0, 1.0], &[0.5, 0.5], &st);
        let om = f.map(|x| 2.0 * std::f64::consts::PI * x);
        let l2 = 0.5 * (om[0].powi(2) * amp[0].norm_sqr() + om[1].powi(2) * amp[1].norm_sqr());
        let l1 = 0.5 * (om[0] * amp[0].norm_sqr() + om[1] * amp[1].norm_sqr());
        for n in 0..grid.len() {
            assert!((r.lambda2[n] / l2 - 1.0).abs() < 1e-9, "{n}");
            assert!((r.lambda1[n] / l1 - 1.0).abs() < 1e-9);
            assert!(r.cross[n].abs() < 1e-9 * l1);
        }
    }

    #[test]
    fn a_modulated_harmonic_has_its_modulations_derivative() {
        // o = A(t) e^{jωt}, A = a·e^{−βt}(1 + j sin 2πνt): ȯ against the
        // analytic derivative, with a crossing in the window.
        let (f, beta, nu) = (25.0, 3.0, 11.0);
        let om = 2.0 * std::f64::consts::PI * f;
        let a = |t: f64| {
            Complex64::new(1.0, (2.0 * std::f64::consts::PI * nu * t).sin()) * (-beta * t).exp()
        };
        let a_dot = |t: f64| {
            let tau = 2.0 * std::f64::consts::PI * nu;
            Complex64::new(-beta, -beta * (tau * t).sin() + tau * (tau * t).cos())
                * (-beta * t).exp()
        };
        let grid = TimeGrid::new(0.5, 0.001);
        let st = Stencils::new(&grid, &[0.2505]);
        let c = chunk_of(&[f], grid.len(), |n, _| {
            let t = grid.time(n);
            a(t) * Complex64::from_polar(1.0, om * t)
        });
        let r = rate_shares(&c, &[1.0], &[1.0], &st);
        for n in 0..grid.len() {
            let t = grid.time(n);
            let od =
                (a_dot(t) + Complex64::new(0.0, om) * a(t)) * Complex64::from_polar(1.0, om * t);
            let o = a(t) * Complex64::from_polar(1.0, om * t);
            let want = (o.conj() * od, od.norm_sqr());
            // Fourth order in the modulation's ν·Δt = 0.011 (one-sided
            // stencils at the ends and at the crossing are the least exact).
            let tol = 1e-5;
            assert!(
                (r.lambda2[n] / want.1 - 1.0).abs() < tol,
                "{n}: {} {}",
                r.lambda2[n],
                want.1
            );
            assert!((r.cross[n] - want.0.re).abs() < tol * want.1.sqrt() * o.norm());
            assert!((r.lambda1[n] - want.0.im).abs() < tol * want.1.sqrt() * o.norm());
        }
    }

    #[test]
    fn statistics_of_degenerate_moments_are_finite() {
        assert_eq!(rate_statistics(0.0, 0.0, 0.0, 0.0), (0.0, 0.0, 1.0));
        let (s, rho, q) = rate_statistics(4.0, 9.0, 3.0, 5.0);
        assert_eq!(s, 3.0);
        assert!((rho - 0.5).abs() < 1e-15);
        assert!((q - (1.0f64 - 25.0 / 36.0).sqrt()).abs() < 1e-15);
    }
}
