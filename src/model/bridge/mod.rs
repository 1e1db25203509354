//! The bridge: spans laid end to end (the supports) and its modes.
//!
//! Three kinds of modes share one interface ([`Bridge::touched`],
//! [`Bridge::shapes_on`]): simply supported spans, each with its own first
//! `N` modes (paper Eqs. 32, 34, 35; the default); a continuous Euler–
//! Bernoulli beam over the same supports, whose modes span the whole bridge
//! ([`continuous`]); and modes tabulated along x, e.g. exported from a
//! finite-element model ([`tabulated`]).

pub mod continuous;
pub mod influence;
mod span;
pub mod tabulated;

use std::f64::consts::PI;

pub use influence::{BeamSpan, InfluenceLine, Target};
pub use span::{Mode, Span};
pub use tabulated::TabulatedShapes;

/// How the mode shapes are given.
#[derive(Debug, Clone, PartialEq)]
pub enum Shapes {
    /// Simply supported spans, each with its own `modes_per_span` modes,
    /// span-major (`q_{1,1..N}, q_{2,1..N}, …`).
    PerSpan { modes_per_span: usize },
    /// A continuous beam over the supports: every mode spans the bridge.
    Continuous(continuous::ContinuousBeam),
    /// Tabulated shapes: every mode spans the bridge.
    Tabulated(TabulatedShapes),
}

/// The bridge: spans (its supports) and its modes.
#[derive(Debug, Clone, PartialEq)]
pub struct Bridge {
    pub spans: Vec<Span>,
    pub modes: Vec<Mode>,
    pub shapes: Shapes,
}

/// Relative tolerance for "a wheel is exactly on a support".
const SUPPORT_TOLERANCE: f64 = 1e-9;

impl Bridge {
    /// Spans given as `(length, EI, m, ξ)` in order along the track, `x = 0`
    /// at the start of the first.
    pub fn simply_supported(spans: &[(f64, f64, f64, f64)], modes_per_span: usize) -> Self {
        let mut start = 0.0;
        let spans: Vec<Span> = spans
            .iter()
            .map(|&(length, ei, m, xi)| {
                let s = Span {
                    start,
                    length,
                    bending_stiffness: ei,
                    mass_per_length: m,
                    damping_ratio: xi,
                };
                start += length;
                s
            })
            .collect();
        let modes = spans
            .iter()
            .enumerate()
            .flat_map(|(si, s)| {
                (1..=modes_per_span).map(move |n| {
                    let kn = n as f64 * PI / s.length;
                    let omega = kn * kn * (s.bending_stiffness / s.mass_per_length).sqrt();
                    let mass = s.mass_per_length * s.length / 2.0;
                    Mode {
                        span: Some(si),
                        n,
                        omega,
                        mass,
                        damping: 2.0 * s.damping_ratio * omega * mass,
                        stiffness: omega * omega * mass,
                    }
                })
            })
            .collect();
        Bridge {
            spans,
            modes,
            shapes: Shapes::PerSpan { modes_per_span },
        }
    }

    /// The spans as one continuous Euler–Bernoulli beam, pinned on every
    /// support, with its `n_modes` lowest modes ([`continuous`]).
    pub fn continuous(spans: &[(f64, f64, f64, f64)], n_modes: usize) -> Self {
        let geometry = Self::simply_supported(spans, 1).spans;
        let beam = continuous::ContinuousBeam::new(&geometry, n_modes);
        Bridge {
            modes: beam.modes(),
            spans: geometry,
            shapes: Shapes::Continuous(beam),
        }
    }

    /// Spans of these lengths (m) with tabulated modes.
    pub fn tabulated(lengths: &[f64], modes: Vec<Mode>, shapes: TabulatedShapes) -> Self {
        let spans: Vec<(f64, f64, f64, f64)> = lengths
            .iter()
            .map(|&l| (l, f64::NAN, f64::NAN, f64::NAN))
            .collect();
        Bridge {
            spans: Self::simply_supported(&spans, 1).spans,
            modes,
            shapes: Shapes::Tabulated(shapes),
        }
    }

    /// The modes a wheel on span `span` touches: `(first, len)`.
    pub fn touched(&self, span: usize) -> (usize, usize) {
        match &self.shapes {
            Shapes::PerSpan { modes_per_span } => (span * modes_per_span, *modes_per_span),
            Shapes::Continuous(_) | Shapes::Tabulated(_) => (0, self.modes.len()),
        }
    }

    /// The most modes one wheel touches (sizes the configuration).
    pub fn max_touched(&self) -> usize {
        (0..self.spans.len())
            .map(|s| self.touched(s).1)
            .max()
            .unwrap_or(0)
    }

    /// `φ_n(x)`, `φ'_n(x)` of the modes touched on span `span` (see
    /// [`Bridge::touched`]), written into `g`, `gp`. `x` may lie slightly
    /// outside the span: the span's own expression is continued, which is
    /// what a step ending on a support needs.
    pub fn shapes_on(&self, span: usize, x: f64, g: &mut [f64], gp: &mut [f64]) {
        match &self.shapes {
            Shapes::PerSpan { .. } => self.span_shapes(span, x, g, gp),
            Shapes::Continuous(beam) => beam.shapes(span, x, g, gp),
            Shapes::Tabulated(t) => t.shapes(span, x, g, gp),
        }
    }

    /// `φ″_n(x)`, `φ‴_n(x)` (1/m², 1/m³) of the modes touched on span
    /// `span` (as [`Bridge::shapes_on`]), or `false` for tabulated shapes,
    /// which give no curvature.
    pub fn bending_on(&self, span: usize, x: f64, d2: &mut [f64], d3: &mut [f64]) -> bool {
        match &self.shapes {
            Shapes::PerSpan { .. } => {
                let s = &self.spans[span];
                for (n, (c, t)) in d2.iter_mut().zip(d3.iter_mut()).enumerate() {
                    let k = (n + 1) as f64 * PI / s.length;
                    let (sn, cs) = (k * (x - s.start)).sin_cos();
                    *c = -k * k * sn;
                    *t = -k * k * k * cs;
                }
                true
            }
            Shapes::Continuous(beam) => {
                beam.bending(span, x, d2, d3);
                true
            }
            Shapes::Tabulated(_) => false,
        }
    }

    /// The static influence line of `target` on this bridge's beam, or
    /// `None` for tabulated shapes (their stiffness is not known).
    pub fn influence_line(&self, target: Target) -> Option<InfluenceLine> {
        let continuous = match &self.shapes {
            Shapes::PerSpan { .. } => false,
            Shapes::Continuous(_) => true,
            Shapes::Tabulated(_) => return None,
        };
        let spans: Vec<BeamSpan> = self
            .spans
            .iter()
            .map(|s| BeamSpan {
                length: s.length,
                bending_stiffness: s.bending_stiffness,
            })
            .collect();
        Some(InfluenceLine::new(&spans, continuous, target))
    }

    /// The shortest half wave of any mode (m), to size quadrature pieces.
    pub fn shortest_half_wave(&self) -> f64 {
        match &self.shapes {
            Shapes::PerSpan { modes_per_span } => self
                .spans
                .iter()
                .map(|s| s.length / (2.0 * *modes_per_span as f64))
                .fold(f64::INFINITY, f64::min),
            Shapes::Continuous(beam) => beam.shortest_half_wave(),
            Shapes::Tabulated(t) => t.shortest_half_wave(),
        }
    }

    pub fn n_modes(&self) -> usize {
        self.modes.len()
    }

    /// Where the bridge ends (m).
    pub fn end(&self) -> f64 {
        self.spans.last().map_or(0.0, |s| s.start + s.length)
    }

    /// Every support position `X_0 … X_S` (m): where a wheel's coefficients jump.
    pub fn supports(&self) -> Vec<f64> {
        let mut xs: Vec<f64> = self.spans.iter().map(|s| s.start).collect();
        xs.push(self.end());
        xs
    }

    /// The span holding `x` under the half-open rule `X_s ≤ x < X_s + l_s`
    /// (Eq. 34). A point within a relative `1e-9` of a support counts as on
    /// it, so that `x = v·t` computed in floating point lands on the span a
    /// wheel has just entered.
    pub fn span_at(&self, x: f64) -> Option<usize> {
        let tol = SUPPORT_TOLERANCE * self.end().max(1.0);
        self.spans
            .iter()
            .position(|s| x >= s.start - tol && x < s.start + s.length - tol)
    }

    /// Mode shapes `φ_{n,s}(x)` and slopes `φ'_{n,s}(x)` (Eqs. 34–35) of the
    /// simply supported modes of span `span`, written into `g`, `gp`.
    fn span_shapes(&self, span: usize, x: f64, g: &mut [f64], gp: &mut [f64]) {
        let s = &self.spans[span];
        let k1 = PI / s.length;
        // sin nθ, cos nθ by the angle-addition recurrence from one sin_cos
        // (the configuration is rebuilt three times per substep; the direct
        // form spent a fifth of the exact solve in sin/cos).
        let (s1, c1) = (k1 * (x - s.start)).sin_cos();
        let (mut sn, mut cn) = (s1, c1);
        for n in 1..=g.len() {
            g[n - 1] = sn;
            gp[n - 1] = n as f64 * k1 * cn;
            (sn, cn) = (sn * c1 + cn * s1, cn * c1 - sn * s1);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn paper() -> Bridge {
        Bridge::simply_supported(&[(30.0, 2.459e11, 3.14e4, 0.01); 3], 5)
    }

    #[test]
    fn paper_modal_frequencies() {
        let b = paper();
        let f: Vec<f64> = b.modes[..5].iter().map(|m| m.omega / (2.0 * PI)).collect();
        let expected = [4.884, 19.537, 43.958, 78.147, 122.105];
        for (fi, ei) in f.iter().zip(expected) {
            assert!((fi - ei).abs() < 5e-4, "{fi} vs {ei}");
        }
        assert_eq!(b.n_modes(), 15);
        assert_eq!(b.modes[7].span, Some(1));
        assert_eq!(b.modes[7].n, 3);
    }

    #[test]
    fn half_open_span_rule() {
        let b = paper();
        assert_eq!(b.span_at(-1e-3), None);
        assert_eq!(b.span_at(0.0), Some(0));
        assert_eq!(b.span_at(30.0), Some(1));
        assert_eq!(b.span_at(30.0 - 1e-12), Some(1));
        assert_eq!(b.span_at(89.999), Some(2));
        assert_eq!(b.span_at(90.0), None);
    }

    #[test]
    fn shapes_and_slopes() {
        let b = paper();
        let (mut g, mut gp) = ([0.0; 5], [0.0; 5]);
        b.shapes_on(1, 45.0, &mut g, &mut gp);
        assert!((g[0] - 1.0).abs() < 1e-15);
        assert!(gp[0].abs() < 1e-15);
        assert!((gp[1] + 2.0 * PI / 30.0).abs() < 1e-14);
    }
}
