//! ISO 8608:2016 road-profile classes A–H (for road bridges):
//!
//! `G_d(n) = k·G_d(n_0)·(n/n_0)^(−w)`, one-sided displacement PSD in the
//! spatial frequency `n` (cycles/m), m²/(cycle/m) = m³, with `n_0 = 0.1`
//! cycles/m and `w = 2`; `G_d(n_0)` is the geometric mean of each class:
//! A 16e-6, B 64e-6, C 256e-6, D 1024e-6, E 4096e-6, F 16384e-6,
//! G 65536e-6, H 262144e-6 m³ (ISO 8608:2016, Table 3; each class is a
//! factor 4 above the one before). In the project's `Ω = 2πn` (rad/m):
//! `S_r(Ω) = G_d(Ω/2π)/(2π) = k·G_d(n_0)·n_0²·2π / Ω²`.

use std::f64::consts::PI;

/// `n_0` (cycles/m).
pub const ISO_N0: f64 = 0.1;
/// `G_d(n_0)` of class A (m³); class `c` is `4^c` times this.
pub const ISO_CLASS_A: f64 = 16e-6;

/// One ISO 8608 class with safety factor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Iso8608Spectrum {
    /// `k·G_d(n_0)` (m³).
    pub amplitude: f64,
}

impl Iso8608Spectrum {
    /// Class `letter` (`A`..=`H`), times `k`; `None` for another letter.
    pub fn class(letter: &str, safety_factor: f64) -> Option<Self> {
        let c = "ABCDEFGH".find(letter).filter(|_| letter.len() == 1)?;
        Some(Iso8608Spectrum {
            amplitude: safety_factor * ISO_CLASS_A * 4f64.powi(c as i32),
        })
    }

    /// `S_r(Ω)` (m²/(rad/m)), `Ω` in rad/m.
    pub fn spatial(&self, big_omega: f64) -> f64 {
        let n = big_omega / (2.0 * PI);
        self.amplitude * (n / ISO_N0).powi(-2) / (2.0 * PI)
    }

    /// `∫ S_r dΩ` over `[lo, hi]` rad/m `= k G_d(n_0) n_0² (1/n_lo − 1/n_hi)`.
    pub fn variance_between(&self, lo: f64, hi: f64) -> f64 {
        let (n_lo, n_hi) = (lo / (2.0 * PI), hi / (2.0 * PI));
        self.amplitude * ISO_N0 * ISO_N0 * (1.0 / n_lo - 1.0 / n_hi)
    }
}
