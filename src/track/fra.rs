//! The US FRA vertical profile spectrum (paper Eq. 31; docs/physics.md, "Track spectra"):
//!
//! `S_r(Ω) = k·A_r·Ω_c² / (Ω²(Ω² + Ω_c²))`, one-sided in `Ω` (rad/m), m²/(rad/m).
//!
//! Source: US Federal Railroad Administration track classes as tabulated by
//! Hamid & Yang (1981) and used by the seed paper (its ref. 37); the six
//! roughness constants `A_r` (cm²·rad/m) and the common cut-off
//! `Ω_c = 0.8245` rad/m are the ones the paper and the FRA standard use.

use std::f64::consts::PI;

/// `A_r` (cm²·rad/m) of FRA classes 1–6.
pub const FRA_ROUGHNESS_CM2: [f64; 6] = [1.2107, 1.0181, 0.6816, 0.5376, 0.2095, 0.0339];

/// `Ω_c` (rad/m), the same for every class.
pub const FRA_CUTOFF: f64 = 0.8245;

/// An FRA spectrum of one class and safety factor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FraSpectrum {
    /// `k·A_r` in m²·rad/m (the factor every EPSD and variance scales with).
    pub amplitude: f64,
    /// `Ω_c` (rad/m).
    pub cutoff: f64,
}

impl FraSpectrum {
    /// Class `class` (1–6) with safety factor `k`. `None` for a class outside 1–6.
    pub fn class(class: u8, safety_factor: f64) -> Option<Self> {
        let a = *FRA_ROUGHNESS_CM2.get(usize::from(class).checked_sub(1)?)?;
        Some(FraSpectrum {
            amplitude: safety_factor * a * 1e-4,
            cutoff: FRA_CUTOFF,
        })
    }

    /// The same shape with `k·A_r = 1` m²·rad/m: what FRF results are
    /// stored against, so that a change of class or `k` is a rescale.
    pub fn unit_shape(&self) -> Self {
        FraSpectrum {
            amplitude: 1.0,
            cutoff: self.cutoff,
        }
    }

    /// `S_r(Ω)`, one-sided spatial PSD (m²/(rad/m)).
    pub fn spatial(&self, big_omega: f64) -> f64 {
        let oc2 = self.cutoff * self.cutoff;
        let o2 = big_omega * big_omega;
        self.amplitude * oc2 / (o2 * (o2 + oc2))
    }

    /// `S_t(ω) = S_r(ω/v)/v`: the one-sided temporal PSD seen at speed `v`
    /// (m²/(rad/s)).
    pub fn temporal(&self, omega: f64, speed: f64) -> f64 {
        self.spatial(omega / speed) / speed
    }

    /// The same per Hz: `2π·S_t(2πf)` (m²/Hz).
    pub fn temporal_per_hz(&self, f_hz: f64, speed: f64) -> f64 {
        2.0 * PI * self.temporal(2.0 * PI * f_hz, speed)
    }

    /// Closed-form variance `∫ S_r dΩ` over `[lo, hi]` (rad/m):
    /// `k A_r (1/Ω − atan(Ω/Ω_c)/Ω_c)` between the limits, reversed.
    pub fn variance_between(&self, lo: f64, hi: f64) -> f64 {
        let oc = self.cutoff;
        let prim = |x: f64| -1.0 / x - (x / oc).atan() / oc;
        self.amplitude * (prim(hi) - prim(lo))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn class_six_of_the_paper() {
        let s = FraSpectrum::class(6, 1.0).unwrap();
        assert!((s.amplitude - 0.0339e-4).abs() < 1e-18);
        assert!(FraSpectrum::class(0, 1.0).is_none());
        assert!(FraSpectrum::class(7, 1.0).is_none());
    }

    #[test]
    fn closed_form_variance_matches_quadrature() {
        let s = FraSpectrum::class(4, 0.25).unwrap();
        let (lo, hi) = (2.0 * PI / 100.0, 2.0 * PI);
        let n = 200_000;
        let h = (hi - lo) / n as f64;
        let trap: f64 = (0..=n)
            .map(|i| {
                let w = if i == 0 || i == n { 0.5 } else { 1.0 };
                w * s.spatial(lo + i as f64 * h)
            })
            .sum::<f64>()
            * h;
        let exact = s.variance_between(lo, hi);
        assert!((trap - exact).abs() < 1e-6 * exact, "{trap} vs {exact}");
    }
}
