//! The German high-speed track spectra ("low" and "high interference"):
//!
//! `S_r(Ω) = k·A_v·Ω_c² / ((Ω² + Ω_r²)(Ω² + Ω_c²))`, one-sided in `Ω`
//! (rad/m), m²/(rad/m); `A_v` in m²·rad/m.
//!
//! Coefficients (vertical profile): `Ω_c = 0.8246` rad/m, `Ω_r = 0.0206`
//! rad/m; `A_v = 4.032e-7` m²·rad/m (low interference) and `1.080e-6`
//! m²·rad/m (high interference). Source: the DB/ORE B176 fits as tabulated
//! by W. Zhai, *Vehicle–Track Coupled Dynamics* (Springer, 2020, §2 on track
//! irregularity spectra) and used by W.W. Guo, H. Xia, G. De Roeck, K. Liu,
//! Computers & Structures 112–113 (2012) 205–216 (the reference TTB-2D
//! cites for the same formula). Like those authors we read the spectrum as
//! one-sided in `Ω`, the FRA convention used throughout.

/// `Ω_c` (rad/m) of both German spectra.
pub const GERMAN_CUTOFF: f64 = 0.8246;
/// `Ω_r` (rad/m) of both German spectra.
pub const GERMAN_ROLL_OFF: f64 = 0.0206;
/// `A_v` (m²·rad/m), low interference.
pub const GERMAN_LOW_AV: f64 = 4.032e-7;
/// `A_v` (m²·rad/m), high interference.
pub const GERMAN_HIGH_AV: f64 = 1.080e-6;

/// A German spectrum of one level and safety factor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GermanSpectrum {
    /// `k·A_v` (m²·rad/m).
    pub amplitude: f64,
    /// `Ω_c` (rad/m).
    pub cutoff: f64,
    /// `Ω_r` (rad/m).
    pub roll_off: f64,
}

impl GermanSpectrum {
    /// Low (`high = false`) or high interference, times `k`.
    pub fn new(high: bool, safety_factor: f64) -> Self {
        let a = if high { GERMAN_HIGH_AV } else { GERMAN_LOW_AV };
        GermanSpectrum {
            amplitude: safety_factor * a,
            cutoff: GERMAN_CUTOFF,
            roll_off: GERMAN_ROLL_OFF,
        }
    }

    /// `S_r(Ω)` (m²/(rad/m)).
    pub fn spatial(&self, big_omega: f64) -> f64 {
        let (c2, r2, o2) = (
            self.cutoff * self.cutoff,
            self.roll_off * self.roll_off,
            big_omega * big_omega,
        );
        self.amplitude * c2 / ((o2 + r2) * (o2 + c2))
    }

    /// `∫ S_r dΩ` over `[lo, hi]` by partial fractions:
    /// `k A_v Ω_c²/(Ω_c² − Ω_r²) · [atan(Ω/Ω_r)/Ω_r − atan(Ω/Ω_c)/Ω_c]`.
    pub fn variance_between(&self, lo: f64, hi: f64) -> f64 {
        let (c, r) = (self.cutoff, self.roll_off);
        let prim = |x: f64| (x / r).atan() / r - (x / c).atan() / c;
        self.amplitude * c * c / (c * c - r * r) * (prim(hi) - prim(lo))
    }
}
