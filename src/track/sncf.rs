//! The SNCF vertical track profile spectrum:
//!
//! `S_n(n) = k·A / (1 + n/n_0)³`, one-sided in the wavenumber `n`
//! (cycles/m), m²/(cycle/m) = m³; in the project's `Ω = 2πn` (rad/m) it is
//! `S_r(Ω) = S_n(Ω/2π)/(2π)` (the variance `∫S_n dn = ∫S_r dΩ` is kept).
//!
//! Coefficients: `n_0 = 0.0489` cycles/m; `A = 0.509·308e-6` m³ for good
//! track and `1.790·308e-6` m³ for poor track. Source: A.R.B. Berawi,
//! *Improving railway track maintenance using power spectral density
//! (PSD)*, doctoral thesis, University of Porto (2013), as coded in TTB-2D
//! (D. Cantero, SoftwareX 20 (2022) 101253, `A04_Options.m`, which treats
//! it as one-sided, as we do).

use std::f64::consts::PI;

/// `n_0` (cycles/m).
pub const SNCF_CUTOFF: f64 = 0.0489;
/// `A` (m³), good track.
pub const SNCF_GOOD_A: f64 = 0.509 * 308e-6;
/// `A` (m³), poor track.
pub const SNCF_POOR_A: f64 = 1.790 * 308e-6;

/// An SNCF spectrum of one level and safety factor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SncfSpectrum {
    /// `k·A` (m³).
    pub amplitude: f64,
    /// `n_0` (cycles/m).
    pub cutoff: f64,
}

impl SncfSpectrum {
    /// Good (`poor = false`) or poor track, times `k`.
    pub fn new(poor: bool, safety_factor: f64) -> Self {
        let a = if poor { SNCF_POOR_A } else { SNCF_GOOD_A };
        SncfSpectrum {
            amplitude: safety_factor * a,
            cutoff: SNCF_CUTOFF,
        }
    }

    /// `S_r(Ω)` (m²/(rad/m)), `Ω` in rad/m.
    pub fn spatial(&self, big_omega: f64) -> f64 {
        let n = big_omega / (2.0 * PI);
        self.amplitude / (1.0 + n / self.cutoff).powi(3) / (2.0 * PI)
    }

    /// `∫ S_r dΩ` over `[lo, hi]` rad/m `= ∫ S_n dn = −k A n_0 / (2(1 + n/n_0)²)`
    /// between the limits.
    pub fn variance_between(&self, lo: f64, hi: f64) -> f64 {
        let n0 = self.cutoff;
        let prim = |w: f64| -self.amplitude * n0 / (2.0 * (1.0 + w / (2.0 * PI) / n0).powi(2));
        prim(hi) - prim(lo)
    }
}
