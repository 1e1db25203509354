//! A continuous Euler–Bernoulli beam over several spans, pinned on every
//! support: its exact (transcendental) modes.
//!
//! On span `s` (local `ξ ∈ [0, l_s]`, `β_s = (ω² m_s / EI_s)^{1/4}`) the
//! shape is `φ_s = a sin βξ + b cos βξ + c e^{−βξ} + d e^{−β(l−ξ)}` — the
//! classical `sin, cos, sinh, cosh` basis rewritten with decaying
//! exponentials so that every entry stays below 1 however high the mode.
//! The conditions: `φ = 0` at both ends of every span; at an interior
//! support the slope and the bending moment `EI φ''` are continuous; the
//! moment vanishes at the two ends of the bridge. That is `4S` homogeneous
//! equations in `4S` coefficients; the natural frequencies are the `ω` at
//! which their determinant vanishes (found by a scan in `ω` and bisection),
//! the shapes its null vectors (SVD).
//!
//! Shapes are scaled to a largest deflection of 1 (as the simply supported
//! `sin`), so the modal mass is `Σ_s m_s ∫ φ_s² dξ`; the modal damping ratio
//! is the spans' ratios weighted by each span's share of that integral.

use nalgebra::DMatrix;
use std::f64::consts::PI;

use super::super::quadrature::integrate;
use super::span::{Mode, Span};

/// One mode: frequency, coefficients per span, mass and damping ratio.
#[derive(Debug, Clone, PartialEq)]
struct BeamMode {
    omega: f64,
    /// `β_s` per span (1/m).
    beta: Vec<f64>,
    /// `[a, b, c, d]` per span, already scaled to a largest deflection of 1.
    coef: Vec<[f64; 4]>,
    mass: f64,
    damping_ratio: f64,
}

/// The continuous beam and its lowest modes.
#[derive(Debug, Clone, PartialEq)]
pub struct ContinuousBeam {
    spans: Vec<Span>,
    modes: Vec<BeamMode>,
}

/// Basis values and first three derivatives at `ξ` on a span of length
/// `l` (rows 2 and 3: the bending moment's and the shear's shapes, up to
/// `−EI`).
fn basis(beta: f64, l: f64, xi: f64) -> [[f64; 4]; 4] {
    let (s, c) = (beta * xi).sin_cos();
    let e0 = (-beta * xi).exp();
    let e1 = (-beta * (l - xi)).exp();
    let (b2, b3) = (beta * beta, beta * beta * beta);
    [
        [s, c, e0, e1],
        [beta * c, -beta * s, -beta * e0, beta * e1],
        [-b2 * s, -b2 * c, b2 * e0, b2 * e1],
        [-b3 * c, b3 * s, -b3 * e0, b3 * e1],
    ]
}

fn betas(spans: &[Span], omega: f64) -> Vec<f64> {
    spans
        .iter()
        .map(|s| (omega * omega * s.mass_per_length / s.bending_stiffness).powf(0.25))
        .collect()
}

/// The `4S × 4S` matrix of the support conditions at `ω` (rows scaled to O(1)).
fn conditions(spans: &[Span], omega: f64) -> DMatrix<f64> {
    let n = spans.len();
    let beta = betas(spans, omega);
    let mut m = DMatrix::zeros(4 * n, 4 * n);
    let mut row = 0;
    let put = |m: &mut DMatrix<f64>, row: usize, span: usize, v: [f64; 4], scale: f64| {
        for k in 0..4 {
            m[(row, 4 * span + k)] += v[k] * scale;
        }
    };
    for (s, sp) in spans.iter().enumerate() {
        let (b, l) = (beta[s], sp.length);
        let at0 = basis(b, l, 0.0);
        let at1 = basis(b, l, l);
        put(&mut m, row, s, at0[0], 1.0);
        put(&mut m, row + 1, s, at1[0], 1.0);
        row += 2;
        if s + 1 < n {
            let (b2, l2) = (beta[s + 1], spans[s + 1].length);
            let next0 = basis(b2, l2, 0.0);
            put(&mut m, row, s, at1[1], 1.0 / b);
            put(&mut m, row, s + 1, next0[1], -1.0 / b);
            let moment = sp.bending_stiffness * b * b;
            put(&mut m, row + 1, s, at1[2], sp.bending_stiffness / moment);
            put(
                &mut m,
                row + 1,
                s + 1,
                next0[2],
                -spans[s + 1].bending_stiffness / moment,
            );
            row += 2;
        }
    }
    let (b0, bl) = (beta[0], beta[n - 1]);
    put(
        &mut m,
        row,
        0,
        basis(b0, spans[0].length, 0.0)[2],
        1.0 / (b0 * b0),
    );
    let last = &spans[n - 1];
    put(
        &mut m,
        row + 1,
        n - 1,
        basis(bl, last.length, last.length)[2],
        1.0 / (bl * bl),
    );
    m
}

fn determinant(spans: &[Span], omega: f64) -> f64 {
    conditions(spans, omega).lu().determinant()
}

impl ContinuousBeam {
    /// The `n_modes` lowest modes of the beam over `spans` (their lengths,
    /// `EI`, mass per length and damping ratios).
    pub fn new(spans: &[Span], n_modes: usize) -> Self {
        // No mode lies below the lowest simply supported frequency of any
        // span (continuity only stiffens), so the scan starts under it.
        let first = spans
            .iter()
            .map(|s| (PI / s.length).powi(2) * (s.bending_stiffness / s.mass_per_length).sqrt())
            .fold(f64::INFINITY, f64::min);
        // ω steps of 0.2 %: β moves by 0.05 %, far finer than the spacing of
        // neighbouring roots (a few per cent of β even in a cluster).
        let ratio = 1.002;
        let mut omegas = Vec::with_capacity(n_modes);
        let (mut lo, mut f_lo) = (0.5 * first, determinant(spans, 0.5 * first));
        while omegas.len() < n_modes {
            let hi = lo * ratio;
            let f_hi = determinant(spans, hi);
            if f_lo == 0.0 || f_lo.signum() != f_hi.signum() {
                omegas.push(bisect(spans, lo, hi, f_lo));
            }
            (lo, f_lo) = (hi, f_hi);
        }
        let modes = omegas.into_iter().map(|w| shape(spans, w)).collect();
        ContinuousBeam {
            spans: spans.to_vec(),
            modes,
        }
    }

    /// The coupled system's modes (`span: None`).
    pub fn modes(&self) -> Vec<Mode> {
        self.modes
            .iter()
            .enumerate()
            .map(|(i, m)| Mode::global(i + 1, m.omega, m.damping_ratio, m.mass))
            .collect()
    }

    /// `φ_n(x)`, `φ'_n(x)` of every mode, using span `span`'s expression.
    pub fn shapes(&self, span: usize, x: f64, g: &mut [f64], gp: &mut [f64]) {
        self.derivatives(span, x, [0, 1], g, gp);
    }

    /// `φ″_n(x)`, `φ‴_n(x)` of every mode, using span `span`'s expression.
    pub fn bending(&self, span: usize, x: f64, d2: &mut [f64], d3: &mut [f64]) {
        self.derivatives(span, x, [2, 3], d2, d3);
    }

    /// The derivatives of orders `orders` of every mode at `x` on span
    /// `span` into `a` and `b`.
    fn derivatives(&self, span: usize, x: f64, orders: [usize; 2], a: &mut [f64], b: &mut [f64]) {
        let sp = &self.spans[span];
        let xi = x - sp.start;
        for (k, m) in self.modes.iter().enumerate() {
            let d = basis(m.beta[span], sp.length, xi);
            let c = &m.coef[span];
            a[k] = (0..4).map(|i| c[i] * d[orders[0]][i]).sum();
            b[k] = (0..4).map(|i| c[i] * d[orders[1]][i]).sum();
        }
    }

    /// `π/β` of the highest mode on the span where it is shortest (m).
    pub fn shortest_half_wave(&self) -> f64 {
        self.modes.last().map_or(f64::INFINITY, |m| {
            m.beta.iter().map(|b| PI / b).fold(f64::INFINITY, f64::min)
        })
    }
}

fn bisect(spans: &[Span], mut lo: f64, mut hi: f64, mut f_lo: f64) -> f64 {
    if f_lo == 0.0 {
        return lo;
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        let f = determinant(spans, mid);
        if f == 0.0 {
            return mid;
        }
        if f.signum() == f_lo.signum() {
            (lo, f_lo) = (mid, f);
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// The mode at a root `ω`: null vector, scaling, modal mass and damping.
fn shape(spans: &[Span], omega: f64) -> BeamMode {
    let a = conditions(spans, omega);
    let svd = a.svd(false, true);
    let v_t = svd.v_t.expect("requested");
    let k = svd
        .singular_values
        .iter()
        .enumerate()
        .min_by(|x, y| x.1.total_cmp(y.1))
        .map(|(i, _)| i)
        .expect("a non-empty matrix");
    let beta = betas(spans, omega);
    let mut coef: Vec<[f64; 4]> = (0..spans.len())
        .map(|s| std::array::from_fn(|i| v_t[(k, 4 * s + i)]))
        .collect();
    let value = |coef: &[[f64; 4]], s: usize, xi: f64| -> f64 {
        let b = basis(beta[s], spans[s].length, xi);
        (0..4).map(|i| coef[s][i] * b[0][i]).sum()
    };
    // Largest deflection on a fine grid, then its sign positive and size 1.
    let mut peak = 0.0f64;
    for (s, sp) in spans.iter().enumerate() {
        for j in 0..=400 {
            let w = value(&coef, s, sp.length * j as f64 / 400.0);
            if w.abs() > peak.abs() {
                peak = w;
            }
        }
    }
    for c in &mut coef {
        for x in c.iter_mut() {
            *x /= peak;
        }
    }
    let shares: Vec<f64> = spans
        .iter()
        .enumerate()
        .map(|(s, sp)| {
            sp.mass_per_length * integrate(sp.length, 32, |xi| value(&coef, s, xi).powi(2))
        })
        .collect();
    let mass: f64 = shares.iter().sum();
    let damping_ratio = spans
        .iter()
        .zip(&shares)
        .map(|(sp, m)| sp.damping_ratio * m)
        .sum::<f64>()
        / mass;
    BeamMode {
        omega,
        beta,
        coef,
        mass,
        damping_ratio,
    }
}

#[cfg(test)]
mod tests {
    use super::super::Bridge;
    use super::*;

    const PAPER_SPAN: (f64, f64, f64, f64) = (30.0, 2.459e11, 3.14e4, 0.01);

    #[test]
    fn one_span_is_the_simply_supported_span() {
        let ss = Bridge::simply_supported(&[PAPER_SPAN], 5);
        let cb = Bridge::continuous(&[PAPER_SPAN], 5);
        let (mut g1, mut p1, mut g2, mut p2) = ([0.0; 5], [0.0; 5], [0.0; 5], [0.0; 5]);
        for (a, b) in ss.modes.iter().zip(&cb.modes) {
            assert!((a.omega - b.omega).abs() < 1e-12 * a.omega, "{a:?} {b:?}");
            assert!((a.mass - b.mass).abs() < 1e-10 * a.mass, "{a:?} {b:?}");
            assert!((a.damping - b.damping).abs() < 1e-10 * a.damping);
        }
        for x in [0.0, 3.3, 15.0, 29.9, 30.0] {
            ss.shapes_on(0, x, &mut g1, &mut p1);
            cb.shapes_on(0, x, &mut g2, &mut p2);
            // The sign of a mode is a convention: compare up to it.
            for n in 0..5 {
                assert!((g1[n].abs() - g2[n].abs()).abs() < 1e-9, "x={x} n={n}");
                assert!((p1[n].abs() - p2[n].abs()).abs() < 1e-9, "x={x} n={n}");
            }
        }
    }

    /// Two equal continuous spans: the first mode is the simply supported
    /// one (antisymmetric, the middle support needs no moment); the second
    /// is the pinned–clamped span's, `βl` the root of `tan βl = tanh βl`.
    #[test]
    fn two_equal_spans_match_the_classical_roots() {
        let cb = Bridge::continuous(&[PAPER_SPAN; 2], 4);
        let (l, ei, m, _) = PAPER_SPAN;
        let omega = |bl: f64| (bl / l).powi(2) * (ei / m).sqrt();
        let roots = [PI, 3.926_602_312_047_919, 2.0 * PI, 7.068_582_745_628_732];
        for (mode, bl) in cb.modes.iter().zip(roots) {
            assert!(
                (mode.omega - omega(bl)).abs() < 1e-10 * mode.omega,
                "{} vs {}",
                mode.omega,
                omega(bl)
            );
        }
    }

    #[test]
    fn shapes_meet_the_support_conditions() {
        let spans = [PAPER_SPAN, (40.0, 3.0e11, 3.5e4, 0.02), PAPER_SPAN];
        let cb = Bridge::continuous(&spans, 9);
        let n = cb.modes.len();
        let (mut g, mut gp, mut g2, mut gp2) =
            (vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        for s in 0..3 {
            let sp = cb.spans[s];
            cb.shapes_on(s, sp.start, &mut g, &mut gp);
            cb.shapes_on(s, sp.start + sp.length, &mut g2, &mut gp2);
            assert!(g.iter().chain(&g2).all(|w| w.abs() < 1e-9), "span {s}");
            if s + 1 < 3 {
                // Slope continuous over the support.
                let next = cb.spans[s + 1];
                let (mut h, mut hp) = (vec![0.0; n], vec![0.0; n]);
                cb.shapes_on(s + 1, next.start, &mut h, &mut hp);
                for k in 0..n {
                    assert!((gp2[k] - hp[k]).abs() < 1e-9 * gp2[k].abs().max(0.1));
                }
            }
        }
        // Frequencies increase and every damping ratio lies between the spans'.
        for w in cb.modes.windows(2) {
            assert!(w[1].omega > w[0].omega * 1.001);
        }
        for m in &cb.modes {
            let xi = m.damping / (2.0 * m.omega * m.mass);
            assert!((0.01..=0.02).contains(&xi), "{xi}");
        }
    }
}
