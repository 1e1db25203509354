//! First-passage probability of a non-stationary Gaussian response from its
//! evolutionary spectrum: Rice's crossing rate of a (moving) level with
//! Vanmarcke's clumping correction, accumulated as a Poisson hazard.
//!
//! The inputs per output time — σ, the derivative's σ, the correlation of
//! the process with its derivative and Vanmarcke's `q` — are those of the
//! non-stationary process itself ([`crate::stats::rate`]: from `ȯ(ω,t)`, not
//! from the local EPSD alone, which misses what the moving modulation and the
//! bridge's free vibration add to the derivative). Crossing rates are in
//! crossings per second.

use std::f64::consts::PI;

fn phi(x: f64) -> f64 {
    (-0.5 * x * x).exp() / (2.0 * PI).sqrt()
}

fn big_phi(x: f64) -> f64 {
    0.5 * statrs::function::erf::erfc(-x / std::f64::consts::SQRT_2)
}

/// Rice's mean rate of up-crossings of a moving level `b(t)` by a zero-mean
/// Gaussian `Y` with standard deviation `sigma`, derivative standard
/// deviation `sigma_v` and correlation `rho` between `Y` and `Ẏ` (Rice
/// 1944; the moving-level form `ν = p_Y(b)·E[(Ẏ − ḃ)⁺ | Y = b]`). Given
/// `Y = b`, `Ẏ` is normal with mean `ρ σ_v b/σ` and standard deviation
/// `s = σ_v sqrt(1 − ρ²)`, so with `m = ρ σ_v b/σ − ḃ`:
/// `ν = φ(b/σ)/σ · [s φ(m/s) + m Φ(m/s)]`.
/// For `ρ = 0`, `ḃ = 0` it is `(1/2π)(σ_v/σ) exp(−b²/2σ²)`. A growing
/// variance (`ρ > 0`) raises the rate at a level above the mean.
pub fn crossing_rate(b: f64, b_dot: f64, sigma: f64, sigma_v: f64, rho: f64) -> f64 {
    if sigma <= 0.0 {
        return 0.0;
    }
    let rho = rho.clamp(-1.0, 1.0);
    let m = rho * sigma_v * b / sigma - b_dot;
    let s = sigma_v * (1.0 - rho * rho).sqrt();
    let excess = if s > 0.0 {
        s * phi(m / s) + m * big_phi(m / s)
    } else {
        m.max(0.0)
    };
    phi(b / sigma) / sigma * excess
}

/// Vanmarcke's (1975) correction of the Poisson crossing rate for the
/// clumping of crossings of a narrow-band process:
/// `(1 − exp(−c·q·r)) / (1 − exp(−r²/2))`, `r = b/σ`. `c·q·r` is the share
/// of crossings that start a new envelope excursion (the envelope's
/// up-crossing rate over the process's): `c = sqrt(2π)` for a single
/// barrier ("B-type") and `c = sqrt(π/2)` for each of a symmetric pair
/// ("D-type"), whose barriers are crossed in the same excursions. `q`
/// unmodified, not Vanmarcke's empirical `q^1.2`: on the paper case the
/// latter under-estimates the deck's probability against Monte Carlo (0.109
/// against 0.133 at 3 m/s²), the former errs on the safe side (0.182); see
/// docs/validation.md. Capped at 1: at low levels the ratio exceeds 1, where it no
/// longer describes clumping.
pub fn vanmarcke_factor(r: f64, q: f64, pair: bool) -> f64 {
    if r <= 0.0 {
        return 1.0;
    }
    let c = if pair {
        (PI / 2.0).sqrt()
    } else {
        (2.0 * PI).sqrt()
    };
    let num = 1.0 - (-c * q * r).exp();
    let den = 1.0 - (-0.5 * r * r).exp();
    if den <= 0.0 {
        1.0
    } else {
        (num / den).min(1.0)
    }
}

/// The response at one time: mean, σ, σ of the derivative, the correlation
/// of the random part with its derivative, bandwidth `q`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct State {
    pub mean: f64,
    pub sigma: f64,
    pub sigma_v: f64,
    pub rho: f64,
    pub q: f64,
}

/// A barrier: the response exceeds `level` upward (`upper`) or downward.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Barrier {
    pub level: f64,
    pub upper: bool,
}

/// Probability that `X(t) = μ(t) + Y(t)` leaves the safe side of any
/// barrier at least once in the window `t[0]..t[n−1]`:
/// `P = 1 − (1 − P0)·exp(−∫ h(t) dt)`, with `P0` the probability of starting
/// outside, the hazard `h = Σ_barriers ν(b, ḃ)·V(b/σ, q)` (Rice rate of the
/// distance to the barrier `b` — `level − μ` for an upper barrier, `μ − level`
/// for a lower one — times Vanmarcke's factor), `ḃ` by central differences,
/// and the integral by the trapezoid rule. If the mean itself reaches a
/// barrier the probability is taken as 1. Vanmarcke, E. H. (1975), "On the
/// distribution of the first-passage time for normal stationary random
/// processes", J. Appl. Mech. 42(1), 215–220.
pub fn first_passage_probability(t: &[f64], states: &[State], barriers: &[Barrier]) -> f64 {
    let n = t.len();
    if n == 0 {
        return 0.0;
    }
    if (0..n).any(|k| barriers.iter().any(|b| b.distance(&states[k]) <= 0.0)) {
        return 1.0;
    }
    // An upper and a lower barrier together: the D-type clumping of a pair.
    let pair = barriers.iter().any(|b| b.upper) && barriers.iter().any(|b| !b.upper);
    let integral = hazard_integral(t, states, barriers, pair);
    let s0 = states[0];
    let inside0 = if s0.sigma > 0.0 {
        barriers
            .iter()
            .map(|b| 1.0 - big_phi(-b.distance(&s0) / s0.sigma))
            .fold(1.0, |acc, p| acc - (1.0 - p))
    } else {
        1.0
    };
    1.0 - inside0.max(0.0) * (-integral).exp()
}

impl Barrier {
    /// The distance from the mean to the barrier on its safe side:
    /// `level − μ` for an upper barrier, `μ − level` for a lower one.
    fn distance(&self, s: &State) -> f64 {
        if self.upper {
            self.level - s.mean
        } else {
            s.mean - self.level
        }
    }
}

/// `∫ h dt` over the window (trapezoid rule) of the hazard
/// `h = Σ_barriers ν(b, ḃ)·V(b/σ, q)`, `ḃ` by central differences; `pair`
/// chooses Vanmarcke's D-type factor.
fn hazard_integral(t: &[f64], states: &[State], barriers: &[Barrier], pair: bool) -> f64 {
    let n = t.len();
    let hazard = |k: usize| -> f64 {
        let s = states[k];
        let (lo, hi) = (k.saturating_sub(1), (k + 1).min(n - 1));
        barriers
            .iter()
            .map(|b| {
                let d = b.distance(&s);
                let d_dot = if hi > lo {
                    (b.distance(&states[hi]) - b.distance(&states[lo])) / (t[hi] - t[lo])
                } else {
                    0.0
                };
                // The random part of the distance to a lower barrier is −Y,
                // whose correlation with its derivative is that of Y.
                crossing_rate(d, d_dot, s.sigma, s.sigma_v, s.rho)
                    * vanmarcke_factor(d / s.sigma.max(f64::MIN_POSITIVE), s.q, pair)
            })
            .sum()
    };
    let mut integral = 0.0;
    let mut prev = hazard(0);
    for k in 1..n {
        let h = hazard(k);
        integral += 0.5 * (t[k] - t[k - 1]) * (prev + h);
        prev = h;
    }
    integral
}

/// The distribution function of the largest value (`upper`) or the
/// smallest (not `upper`) of `X = μ + Y` over the window, at `level`: the
/// chance that `X` is on the safe side at `t[at]` (where the mean has its
/// extreme) times the Poisson chance of no crossing elsewhere,
/// `F(y) = Φ(d(t_at)/σ(t_at))·exp(−∫ h dt)` with the hazard `h` of
/// [`first_passage_probability`] (Rice's rate holds for a level below the
/// mean too, where Vanmarcke's factor is 1). For the smallest value it
/// returns `P(min ≥ level)`. Not monotone in the level where the mean
/// passes it: [`extreme_distribution`](super::fatigue) takes its running
/// maximum.
pub fn extreme_cdf(t: &[f64], states: &[State], at: usize, level: f64, upper: bool) -> f64 {
    let barrier = [Barrier { level, upper }];
    let integral = hazard_integral(t, states, &barrier, false);
    let (s, d) = (states[at], barrier[0].distance(&states[at]));
    let start = if s.sigma > 0.0 {
        big_phi(d / s.sigma)
    } else if d >= 0.0 {
        1.0
    } else {
        0.0
    };
    start * (-integral).exp()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rice_rate_reduces_to_the_stationary_formula_for_a_fixed_level() {
        let (s, sv, b) = (2.0, 30.0, 5.0);
        let rice = sv / s / (2.0 * PI) * (-b * b / (2.0 * s * s)).exp();
        assert!((crossing_rate(b, 0.0, s, sv, 0.0) / rice - 1.0).abs() < 1e-12);
        // A level moving down towards the process is crossed more often.
        assert!(crossing_rate(b, -10.0, s, sv, 0.0) > rice);
        assert!(crossing_rate(b, 10.0, s, sv, 0.0) < rice);
        // Moving-level rate against numerical integration of p(b)·E[(ẏ − ḃ)⁺].
        let bd = 12.0;
        let n = 200_000;
        let (lo, hi) = (-10.0 * sv, 10.0 * sv);
        let dz = (hi - lo) / n as f64;
        let mut e = 0.0;
        for k in 0..n {
            let v = lo + (k as f64 + 0.5) * dz;
            e += (v - bd).max(0.0) * phi(v / sv) / sv * dz;
        }
        let num = phi(b / s) / s * e;
        assert!((crossing_rate(b, bd, s, sv, 0.0) / num - 1.0).abs() < 1e-6);
    }

    #[test]
    fn correlated_rice_rate_against_the_conditional_expectation() {
        // ν = p(b)·E[(Ẏ − ḃ)⁺ | Y = b] by quadrature over the conditional normal.
        let (s, sv, b, bd, rho) = (2.0, 30.0, 5.0, 4.0, 0.6);
        let mean = rho * sv * b / s;
        let sd = sv * (1.0f64 - rho * rho).sqrt();
        let n = 200_000;
        let (lo, hi) = (mean - 12.0 * sd, mean + 12.0 * sd);
        let dz = (hi - lo) / n as f64;
        let e: f64 = (0..n)
            .map(|k| {
                let v = lo + (k as f64 + 0.5) * dz;
                (v - bd).max(0.0) * phi((v - mean) / sd) / sd * dz
            })
            .sum();
        let num = phi(b / s) / s * e;
        assert!((crossing_rate(b, bd, s, sv, rho) / num - 1.0).abs() < 1e-6);
        // ρ = 0 is the uncorrelated rate; a perfectly correlated process
        // (σ growing, no oscillation) crosses when its conditional slope beats ḃ.
        let r0 = crossing_rate(b, bd, s, sv, 0.0);
        assert!(crossing_rate(b, bd, s, sv, 0.3) > r0);
        let full = crossing_rate(b, bd, s, sv, 1.0);
        assert!((full - phi(b / s) / s * (sv * b / s - bd)).abs() < 1e-12 * full);
    }

    #[test]
    fn vanmarcke_factor_limits() {
        // Broadband, high level: no clumping correction.
        assert!((vanmarcke_factor(6.0, 1.0, true) - 1.0).abs() < 1e-3);
        // Narrow band: strong reduction.
        assert!(vanmarcke_factor(3.0, 0.1, true) < 0.4);
        assert_eq!(vanmarcke_factor(-1.0, 0.5, true), 1.0);
        // Narrow band, high level: the share of crossings that start an
        // envelope excursion, ν_envelope/ν = sqrt(2π)·q·r per barrier,
        // half of that for each of a pair (Cramér & Leadbetter's envelope).
        let (r, q) = (5.0, 1e-3);
        let single = (2.0 * PI).sqrt() * q * r;
        assert!((vanmarcke_factor(r, q, false) / single - 1.0).abs() < 1e-2);
        assert!((vanmarcke_factor(r, q, true) / (0.5 * single) - 1.0).abs() < 1e-2);
    }

    #[test]
    fn stationary_first_passage_is_poisson_in_the_window() {
        // Stationary, broadband, high two-sided barrier: P = 1 − (1−P0) e^{−2νT}.
        let (s, sv, lim, t_end) = (1.0, 2.0 * PI * 10.0, 4.0, 5.0);
        let t: Vec<f64> = (0..=5000).map(|k| t_end * k as f64 / 5000.0).collect();
        let st = vec![
            State {
                mean: 0.0,
                sigma: s,
                sigma_v: sv,
                rho: 0.0,
                q: 1.0
            };
            t.len()
        ];
        let bars = [
            Barrier {
                level: lim,
                upper: true,
            },
            Barrier {
                level: -lim,
                upper: false,
            },
        ];
        let p = first_passage_probability(&t, &st, &bars);
        let nu = sv / s / (2.0 * PI) * (-lim * lim / 2.0).exp() * vanmarcke_factor(lim, 1.0, true);
        let p0 = 2.0 * (1.0 - big_phi(lim));
        let expect = 1.0 - (1.0 - p0) * (-2.0 * nu * t_end).exp();
        assert!((p / expect - 1.0).abs() < 1e-9, "{p} vs {expect}");
        // A mean at the barrier means certain exceedance.
        let mut st2 = st.clone();
        st2[100].mean = lim;
        assert_eq!(first_passage_probability(&t, &st2, &bars), 1.0);
    }

    #[test]
    fn the_extremes_distribution_is_the_first_passage_complement() {
        // A moving mean and a growing σ: P(max ≤ y) = 1 − P(X reaches y) for
        // a level above the mean everywhere, with the start state at t[0];
        // the smallest value of −X mirrors it.
        let t: Vec<f64> = (0..=400).map(|k| k as f64 * 0.005).collect();
        let st: Vec<State> = t
            .iter()
            .map(|&t| State {
                mean: 1.5 * (1.0 - t / 2.0),
                sigma: 0.2 + 0.4 * t,
                sigma_v: 2.0 * PI * 5.0 * (0.2 + 0.4 * t),
                rho: 0.1,
                q: 0.4,
            })
            .collect();
        for y in [2.0, 2.5, 3.5] {
            let bar = [Barrier {
                level: y,
                upper: true,
            }];
            let f = extreme_cdf(&t, &st, 0, y, true);
            assert!((f - (1.0 - first_passage_probability(&t, &st, &bar))).abs() < 1e-12);
            // −X has the mean −μ and the same σ, rate σ and correlation.
            let negated: Vec<State> = st
                .iter()
                .map(|s| State {
                    mean: -s.mean,
                    ..*s
                })
                .collect();
            let g = extreme_cdf(&t, &negated, 0, -y, false);
            assert!((g - f).abs() < 1e-12, "{g} vs {f}");
        }
        // Increasing in the level, from 0 to 1.
        let f: Vec<f64> = (0..60)
            .map(|j| extreme_cdf(&t, &st, 0, 1.0 + 0.05 * j as f64, true))
            .collect();
        assert!(f.windows(2).all(|w| w[1] >= w[0]));
        assert!(f[0] < 0.05 && f[59] > 0.99, "{} {}", f[0], f[59]);
    }
}
