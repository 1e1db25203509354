//! The frequency weightings of whole-body vibration: `W_k` (vertical,
//! seated, ISO 2631-1:1997 Annex A), `W_d` (horizontal, ISO 2631-1 Annex A)
//! and `W_b` (vertical in rail vehicles, ISO 2631-4:2001 Annex A and
//! EN 12299:2009), with the parameters of ISO 8041-1 Table 3.
//!
//! Each weighting is the product of four second-order sections and a gain
//! (`s = j2πf`, `ω_i = 2π f_i`, `Q_1 = Q_2 = 1/√2`):
//!
//! ```text
//! high pass  H_h = s² / (s² + ω1 s/Q1 + ω1²)
//! low pass   H_l = ω2² / (s² + ω2 s/Q2 + ω2²)
//! a-v        H_t = (1 + s/ω3) / (1 + s/(Q4 ω4) + s²/ω4²)
//! step       H_s = (ω5/ω6)² (1 + s/(Q5 ω5) + s²/ω5²) / (1 + s/(Q6 ω6) + s²/ω6²)
//! W(f)       = K · H_h · H_l · H_t · H_s
//! ```
//!
//! | | f1 | f2 | f3 | f4 | Q4 | f5 | Q5 | f6 | Q6 | K |
//! |---|---|---|---|---|---|---|---|---|---|---|
//! | `W_b` | 0.4 | 100 | 16 | 16 | 0.55 | 2.5 | 0.9 | 4 | 0.95 | 1.024 |
//! | `W_k` | 0.4 | 100 | 12.5 | 12.5 | 0.63 | 2.37 | 0.91 | 3.35 | 0.91 | 1 |
//! | `W_d` | 0.4 | 100 | 2 | 2 | 0.63 | — | — | — | — | 1 |
//!
//! (Hz; `W_d` has no upward step). A weighted output's EPSD is
//! `|W(f)|²·S(f, t)` and its σ follows: the weighting acts on each
//! frequency's amplitude, which holds while the response's modulation is
//! slow against the filter's memory (the car body's is). In the time domain
//! (the mean, Monte Carlo paths, deterministic histories) the same sections
//! run as a digital filter ([`Filter`]), each by the bilinear transform
//! prewarped at its own corner frequency.

use num_complex::Complex64;
use serde::{Deserialize, Serialize};
use std::f64::consts::{FRAC_1_SQRT_2, PI};

/// A frequency weighting of acceleration.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum Weighting {
    /// `W_b`: vertical acceleration in rail vehicles (ISO 2631-4, EN 12299).
    Wb,
    /// `W_k`: vertical acceleration, seated or standing (ISO 2631-1).
    Wk,
    /// `W_d`: horizontal acceleration (ISO 2631-1).
    Wd,
}

/// One second-order section `(b0 + b1 s + b2 s²) / (a0 + a1 s + a2 s²)`
/// and the frequency (rad/s) its digital form is prewarped at.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Section {
    b: [f64; 3],
    a: [f64; 3],
    warp: f64,
}

impl Section {
    fn response(&self, s: Complex64) -> Complex64 {
        let [b0, b1, b2] = self.b;
        let [a0, a1, a2] = self.a;
        (b0 + s * (b1 + s * b2)) / (a0 + s * (a1 + s * a2))
    }
}

impl Weighting {
    /// The name in a study file.
    pub fn name(self) -> &'static str {
        match self {
            Weighting::Wb => "wb",
            Weighting::Wk => "wk",
            Weighting::Wd => "wd",
        }
    }

    /// `(f3, f4, Q4, step, K)`: `step = Some((f5, Q5, f6, Q6))`.
    #[allow(clippy::type_complexity)]
    fn parameters(self) -> (f64, f64, f64, Option<(f64, f64, f64, f64)>, f64) {
        match self {
            Weighting::Wb => (16.0, 16.0, 0.55, Some((2.5, 0.9, 4.0, 0.95)), 1.024),
            Weighting::Wk => (12.5, 12.5, 0.63, Some((2.37, 0.91, 3.35, 0.91)), 1.0),
            Weighting::Wd => (2.0, 2.0, 0.63, None, 1.0),
        }
    }

    /// The sections and the gain `K`.
    fn sections(self) -> (Vec<Section>, f64) {
        let w = |f: f64| 2.0 * PI * f;
        let (w1, w2, q) = (w(0.4), w(100.0), FRAC_1_SQRT_2);
        let (f3, f4, q4, step, k) = self.parameters();
        let (w3, w4) = (w(f3), w(f4));
        let mut s = vec![
            Section {
                b: [0.0, 0.0, 1.0],
                a: [w1 * w1, w1 / q, 1.0],
                warp: w1,
            },
            Section {
                b: [w2 * w2, 0.0, 0.0],
                a: [w2 * w2, w2 / q, 1.0],
                warp: w2,
            },
            Section {
                b: [1.0, 1.0 / w3, 0.0],
                a: [1.0, 1.0 / (q4 * w4), 1.0 / (w4 * w4)],
                warp: w4,
            },
        ];
        if let Some((f5, q5, f6, q6)) = step {
            let (w5, w6) = (w(f5), w(f6));
            let g = (w5 / w6).powi(2);
            s.push(Section {
                b: [g, g / (q5 * w5), g / (w5 * w5)],
                a: [1.0, 1.0 / (q6 * w6), 1.0 / (w6 * w6)],
                warp: w6,
            });
        }
        (s, k)
    }

    /// `W(f)`, complex, at `f` Hz.
    pub fn response(self, f: f64) -> Complex64 {
        let s = Complex64::new(0.0, 2.0 * PI * f);
        let (sections, k) = self.sections();
        sections
            .iter()
            .fold(Complex64::new(k, 0.0), |h, sec| h * sec.response(s))
    }

    /// `|W(f)|²`.
    pub fn power(self, f: f64) -> f64 {
        self.response(f).norm_sqr()
    }
}

/// The weighting as a digital filter for samples `dt` apart: a cascade of
/// biquads (direct form II transposed), from rest.
#[derive(Debug, Clone, PartialEq)]
pub struct Filter {
    /// Per section: `[b0, b1, b2, a1, a2]` (`a0 = 1`).
    coefficients: Vec<[f64; 5]>,
    gain: f64,
    /// Per section: the two state variables.
    state: Vec<[f64; 2]>,
}

impl Filter {
    pub fn new(weighting: Weighting, dt: f64) -> Self {
        let (sections, gain) = weighting.sections();
        let coefficients: Vec<[f64; 5]> = sections
            .iter()
            .map(|s| {
                // s = c (1 − z⁻¹)/(1 + z⁻¹), c prewarped so that the
                // section's corner lands where the analogue one is.
                let c = s.warp / (0.5 * s.warp * dt).tan();
                let digital = |p: [f64; 3]| {
                    let [p0, p1, p2] = p;
                    [
                        p0 + p1 * c + p2 * c * c,
                        2.0 * p0 - 2.0 * p2 * c * c,
                        p0 - p1 * c + p2 * c * c,
                    ]
                };
                let (b, a) = (digital(s.b), digital(s.a));
                [
                    b[0] / a[0],
                    b[1] / a[0],
                    b[2] / a[0],
                    a[1] / a[0],
                    a[2] / a[0],
                ]
            })
            .collect();
        Filter {
            state: vec![[0.0; 2]; coefficients.len()],
            coefficients,
            gain,
        }
    }

    /// Back to rest.
    pub fn reset(&mut self) {
        self.state.iter_mut().for_each(|s| *s = [0.0; 2]);
    }

    /// The next output for input `x`.
    pub fn step(&mut self, x: f64) -> f64 {
        let mut y = self.gain * x;
        for (c, s) in self.coefficients.iter().zip(&mut self.state) {
            let [b0, b1, b2, a1, a2] = *c;
            let out = b0 * y + s[0];
            s[0] = b1 * y - a1 * out + s[1];
            s[1] = b2 * y - a2 * out;
            y = out;
        }
        y
    }

    /// Filters `series` in place, from rest.
    pub fn apply(&mut self, series: &mut [f64]) {
        self.reset();
        for x in series {
            *x = self.step(*x);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// ISO 2631-1:1997 Table 3, the weighting factors (× 1000) of `W_k` and
    /// `W_d` at one-third-octave frequencies: the transfer functions give
    /// them to the table's rounding.
    #[test]
    fn weightings_match_the_standards_tables() {
        let wk = [
            (0.5, 418.0),
            (1.0, 482.0),
            (2.0, 531.0),
            (4.0, 967.0),
            (6.3, 1054.0),
            (8.0, 1036.0),
            (16.0, 768.0),
            (31.5, 405.0),
            (80.0, 132.0),
        ];
        let wd = [
            (0.5, 853.0),
            (1.0, 1011.0),
            (2.0, 890.0),
            (4.0, 512.0),
            (8.0, 253.0),
            (16.0, 125.0),
            (31.5, 63.2),
            (80.0, 21.1),
        ];
        for (w, table) in [(Weighting::Wk, &wk[..]), (Weighting::Wd, &wd[..])] {
            for &(f, v) in table {
                let got = 1000.0 * w.response(f).norm();
                assert!(
                    (got / v - 1.0).abs() < 0.01,
                    "{w:?} at {f} Hz: {got} vs {v}"
                );
            }
        }
    }

    /// `W_b`: the plateau `K (f5/f6)²` below the step, the peak region of
    /// the upward step, and the a-v transition's and low pass's roll-off.
    #[test]
    fn wb_has_its_plateau_step_and_roll_off() {
        let plateau = 1.024 * (2.5f64 / 4.0).powi(2);
        for f in [1.0, 1.6] {
            let w = Weighting::Wb.response(f).norm();
            assert!((w / plateau - 1.0).abs() < 0.04, "{f} Hz: {w} vs {plateau}");
        }
        let peak = (1..400)
            .map(|i| 0.1 * i as f64)
            .max_by(|a, b| Weighting::Wb.power(*a).total_cmp(&Weighting::Wb.power(*b)))
            .unwrap();
        assert!((4.0..10.0).contains(&peak), "{peak}");
        // Above the band, the low pass and the a-v transition: 1/f and more.
        let (a, b) = (Weighting::Wb.response(100.0), Weighting::Wb.response(200.0));
        assert!(b.norm() < 0.4 * a.norm());
    }

    /// The digital filter's steady-state response to a cosine sampled every
    /// millisecond is the analogue `W(f)·e^{j2πft}` within 3 % of `|W|` up to
    /// 60 Hz (gain and phase together), 5 % at 100 Hz.
    #[test]
    fn the_digital_filter_follows_the_transfer_function() {
        let dt = 0.001;
        for w in [Weighting::Wb, Weighting::Wk, Weighting::Wd] {
            for f in [0.7, 2.0, 5.0, 12.0, 30.0, 60.0, 100.0] {
                let mut filter = Filter::new(w, dt);
                let n = (40.0 / dt) as usize;
                let om = 2.0 * PI * f;
                let want = w.response(f);
                let mut worst: f64 = 0.0;
                for i in 0..n {
                    let t = i as f64 * dt;
                    let y = filter.step((om * t).cos());
                    // After 30 s the 0.4 Hz high pass has settled.
                    if t > 30.0 {
                        let exact = (want * Complex64::from_polar(1.0, om * t)).re;
                        worst = worst.max((y - exact).abs());
                    }
                }
                let tol = if f <= 60.0 { 0.03 } else { 0.05 };
                assert!(worst < tol * want.norm(), "{w:?} {f} Hz: {worst}");
            }
        }
    }
}
