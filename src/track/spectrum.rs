//! The one type the solver sees: any of the supported irregularity spectra.
//!
//! Every spectrum is `amplitude × shape`, with `amplitude` the factor every
//! EPSD and variance scales with (`k·A_r`, `k·A_v`, `k·A`, `k·G_d(n_0)` or
//! `k`). FRF results are stored against [`TrackSpectrum::unit_shape`] and
//! rescaled, so a change of class or safety factor needs no new solve; two
//! spectra share FRF results exactly when their [`TrackSpectrum::shape_key`]s
//! are equal. All are one-sided in `Ω` (rad/m), m²/(rad/m) (docs/physics.md, "Track spectra").

use super::fra::FraSpectrum;
use super::german::GermanSpectrum;
use super::iso8608::Iso8608Spectrum;
use super::sncf::SncfSpectrum;
use super::table::TableSpectrum;
use serde_json::{Value, json};
use std::f64::consts::PI;

/// Any supported spectrum, resolved with its class and safety factor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TrackSpectrum {
    Fra(FraSpectrum),
    German(GermanSpectrum),
    Sncf(SncfSpectrum),
    Iso8608(Iso8608Spectrum),
    Table(TableSpectrum),
}

impl TrackSpectrum {
    /// The factor the spectrum scales with (see the module doc).
    pub fn amplitude(&self) -> f64 {
        match self {
            TrackSpectrum::Fra(s) => s.amplitude,
            TrackSpectrum::German(s) => s.amplitude,
            TrackSpectrum::Sncf(s) => s.amplitude,
            TrackSpectrum::Iso8608(s) => s.amplitude,
            TrackSpectrum::Table(s) => s.amplitude,
        }
    }

    /// The same shape with amplitude 1.
    pub fn unit_shape(&self) -> Self {
        let mut s = *self;
        match &mut s {
            TrackSpectrum::Fra(s) => s.amplitude = 1.0,
            TrackSpectrum::German(s) => s.amplitude = 1.0,
            TrackSpectrum::Sncf(s) => s.amplitude = 1.0,
            TrackSpectrum::Iso8608(s) => s.amplitude = 1.0,
            TrackSpectrum::Table(s) => s.amplitude = 1.0,
        }
        s
    }

    /// What identifies the shape in job keys. The FRA key is the one used
    /// before other spectra existed, so cached FRA results stay valid.
    pub fn shape_key(&self) -> Value {
        match self {
            TrackSpectrum::Fra(s) => json!({ "family": "fra", "cutoff": s.cutoff }),
            TrackSpectrum::German(s) => {
                json!({ "family": "german", "cutoff": s.cutoff, "roll_off": s.roll_off })
            }
            TrackSpectrum::Sncf(s) => json!({ "family": "sncf", "cutoff": s.cutoff }),
            TrackSpectrum::Iso8608(_) => {
                json!({ "family": "iso8608", "n0": super::iso8608::ISO_N0, "w": 2 })
            }
            TrackSpectrum::Table(s) => {
                json!({ "family": "table", "omega": s.omega, "psd": s.psd })
            }
        }
    }

    /// `S_r(Ω)`, one-sided spatial PSD (m²/(rad/m)).
    pub fn spatial(&self, big_omega: f64) -> f64 {
        match self {
            TrackSpectrum::Fra(s) => s.spatial(big_omega),
            TrackSpectrum::German(s) => s.spatial(big_omega),
            TrackSpectrum::Sncf(s) => s.spatial(big_omega),
            TrackSpectrum::Iso8608(s) => s.spatial(big_omega),
            TrackSpectrum::Table(s) => s.spatial(big_omega),
        }
    }

    /// `S_t(ω) = S_r(ω/v)/v`, one-sided temporal PSD at speed `v` (m²/(rad/s)).
    pub fn temporal(&self, omega: f64, speed: f64) -> f64 {
        self.spatial(omega / speed) / speed
    }

    /// The same per Hz: `2π·S_t(2πf)` (m²/Hz).
    pub fn temporal_per_hz(&self, f_hz: f64, speed: f64) -> f64 {
        2.0 * PI * self.temporal(2.0 * PI * f_hz, speed)
    }

    /// Closed-form `∫ S_r dΩ` over `[lo, hi]` rad/m.
    pub fn variance_between(&self, lo: f64, hi: f64) -> f64 {
        match self {
            TrackSpectrum::Fra(s) => s.variance_between(lo, hi),
            TrackSpectrum::German(s) => s.variance_between(lo, hi),
            TrackSpectrum::Sncf(s) => s.variance_between(lo, hi),
            TrackSpectrum::Iso8608(s) => s.variance_between(lo, hi),
            TrackSpectrum::Table(s) => s.variance_between(lo, hi),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Composite Simpson on a log-spaced grid (substitution Ω = e^u), an
    /// integration independent of every closed form.
    fn quadrature(s: &TrackSpectrum, lo: f64, hi: f64) -> f64 {
        let n = 200_000;
        let (a, b) = (lo.ln(), hi.ln());
        let h = (b - a) / n as f64;
        let f = |u: f64| {
            let w = u.exp();
            s.spatial(w) * w
        };
        let mut sum = f(a) + f(b);
        for i in 1..n {
            sum += if i % 2 == 1 { 4.0 } else { 2.0 } * f(a + i as f64 * h);
        }
        sum * h / 3.0
    }

    fn all() -> Vec<(&'static str, TrackSpectrum)> {
        vec![
            (
                "fra 4",
                TrackSpectrum::Fra(FraSpectrum::class(4, 0.25).unwrap()),
            ),
            (
                "german low",
                TrackSpectrum::German(GermanSpectrum::new(false, 1.0)),
            ),
            (
                "german high",
                TrackSpectrum::German(GermanSpectrum::new(true, 0.5)),
            ),
            (
                "sncf good",
                TrackSpectrum::Sncf(SncfSpectrum::new(false, 1.0)),
            ),
            (
                "sncf poor",
                TrackSpectrum::Sncf(SncfSpectrum::new(true, 1.0)),
            ),
            (
                "iso C",
                TrackSpectrum::Iso8608(Iso8608Spectrum::class("C", 1.0).unwrap()),
            ),
            (
                "table",
                TrackSpectrum::Table(TableSpectrum::new(
                    0.8,
                    &[0.01, 0.1, 0.5, 2.0, 10.0],
                    &[1e-3, 2e-5, 1e-5, 1e-7, 4e-10],
                )),
            ),
        ]
    }

    #[test]
    fn every_closed_form_variance_matches_quadrature() {
        // The paper's band at 60 m/s, and a wider one.
        for (lo, hi) in [(2.0 * PI * 0.6 / 60.0, 2.0 * PI), (0.02, 8.0)] {
            for (name, s) in all() {
                let exact = s.variance_between(lo, hi);
                let quad = quadrature(&s, lo, hi);
                assert!(exact > 0.0, "{name}");
                assert!(
                    (quad - exact).abs() < 1e-7 * exact,
                    "{name} on [{lo}, {hi}]: quadrature {quad} vs closed form {exact}"
                );
            }
        }
    }

    #[test]
    fn unit_shape_rescales_exactly() {
        for (name, s) in all() {
            let u = s.unit_shape();
            assert_eq!(u.amplitude(), 1.0, "{name}");
            for w in [0.05, 0.3, 1.7] {
                let (a, b) = (s.spatial(w), s.amplitude() * u.spatial(w));
                assert!(
                    (a - b).abs() <= 1e-15 * a.abs(),
                    "{name} at {w}: {a} vs {b}"
                );
            }
            assert_eq!(s.shape_key(), u.shape_key(), "{name}");
        }
    }

    #[test]
    fn published_values_at_reference_points() {
        // ISO 8608: G_d(n0) at n0 = 0.1 cycles/m, S_r(Ω0 = 2π n0) = G_d(n0)/2π.
        let c = Iso8608Spectrum::class("C", 1.0).unwrap();
        let w0 = 2.0 * PI * 0.1;
        assert!((c.spatial(w0) * 2.0 * PI - 256e-6).abs() < 1e-18);
        assert!(Iso8608Spectrum::class("I", 1.0).is_none());
        assert!(Iso8608Spectrum::class("AB", 1.0).is_none());
        let h = Iso8608Spectrum::class("H", 1.0).unwrap();
        assert!((h.amplitude - 262144e-6).abs() < 1e-15);
        // German: at Ω ≫ Ω_c the spectrum falls as A_v Ω_c²/Ω⁴.
        let g = GermanSpectrum::new(false, 1.0);
        let w = 100.0;
        assert!((g.spatial(w) * w.powi(4) / (4.032e-7 * 0.8246f64.powi(2)) - 1.0).abs() < 1e-3);
        // SNCF: S_n(0) = A, so S_r(0) = A/2π.
        let s = SncfSpectrum::new(false, 1.0);
        assert!((s.spatial(0.0) * 2.0 * PI - 0.509 * 308e-6).abs() < 1e-15);
        // Table: the points themselves are reproduced.
        let (_, TrackSpectrum::Table(t)) = &all()[6] else {
            unreachable!()
        };
        assert!((t.spatial(0.5) - 0.8 * 1e-5).abs() < 1e-18);
        assert_eq!(t.spatial(20.0), 0.0);
    }
}
