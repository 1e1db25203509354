//! The bridge's internal forces as outputs: the bending moment and the
//! shear at a section and the reaction of a support, by the
//! mode-acceleration method (a static correction of the modal sum).
//!
//! A modal sum of curvature converges slowly (the static deflection under a
//! point load needs many modes to bend sharply under it), so the kept modes
//! give only the dynamic part. With `X(x)` the quantity (moment, shear or
//! reaction), `X_n` its value in mode `n` (`M_n = −EI φ_n″`, `V_n = −EI φ_n‴`,
//! `R_{k,n} = V_n(X_k⁺) − V_n(X_k⁻)`), `Q_i = F_i + P_i` the force wheel `i`
//! puts on the bridge (downward) and `IL_X(x_i)` the exact static influence
//! line ([`super::bridge::influence`]):
//!
//! ```text
//! X(t) = Σ_i IL_X(x_i) Q_i − Σ_n X_n (m_n q̈_n + c_n q̇_n)/k_n
//!      = Σ_n X_n q_n + Σ_i [IL_X(x_i) − Σ_n X_n φ_n(x_i)/k_n] Q_i
//! ```
//!
//! The second line follows from the modal equations `m_n q̈_n + c_n q̇_n +
//! k_n q_n = Σ_i φ_n(x_i) Q_i` and is what is evaluated: it reads only the
//! modal displacements and the contact forces, so it is linear in the state
//! and the track input like every other output (FRF, mean, Monte Carlo and
//! tabulated maps alike). The bracket is the part of the wheel's static
//! influence the kept modes miss; it vanishes off the bridge. With every
//! mode kept it is zero, and at crawl speed `X` is `Σ IL_X(x_i) P_i`.

use super::bridge::{Bridge, InfluenceLine, Target};
use super::operator::WheelContact;

/// Which internal force.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ForceKind {
    /// Bending moment, N·m, sagging positive.
    BendingMoment,
    /// Shear force `V = dM/dx`, N.
    ShearForce,
    /// Upward force of a support on the bridge, N.
    SupportReaction,
}

impl ForceKind {
    pub fn unit(self) -> &'static str {
        match self {
            ForceKind::BendingMoment => "N·m",
            ForceKind::ShearForce | ForceKind::SupportReaction => "N",
        }
    }
}

/// One kept mode's share of the output.
#[derive(Debug, Clone, Copy, PartialEq)]
struct ModalTerm {
    /// Index of the mode among the bridge's modes.
    mode: usize,
    /// Its DOF in the coupled state.
    dof: usize,
    /// `X_n`.
    value: f64,
    /// `X_n / k_n`.
    flexibility: f64,
}

/// An internal force of the bridge, ready to evaluate.
#[derive(Debug, Clone, PartialEq)]
pub struct InternalForce {
    pub kind: ForceKind,
    modal: Vec<ModalTerm>,
    line: InfluenceLine,
    /// Where each span starts (m).
    starts: Vec<f64>,
}

impl InternalForce {
    /// The bending moment or shear at `fraction` of span `span`'s length
    /// (0-based span), with the modes from DOF `first_dof` on; `None` for
    /// tabulated shapes (no curvature, no stiffness).
    pub fn section(
        bridge: &Bridge,
        first_dof: usize,
        span: usize,
        fraction: f64,
        kind: ForceKind,
    ) -> Option<Self> {
        let s = bridge.spans[span];
        let xi = fraction * s.length;
        let target = match kind {
            ForceKind::BendingMoment => Target::Moment { span, xi },
            ForceKind::ShearForce => Target::Shear { span, xi },
            ForceKind::SupportReaction => panic!("a reaction is at a support, not a section"),
        };
        let line = bridge.influence_line(target)?;
        let (first, n) = bridge.touched(span);
        let (mut d2, mut d3) = (vec![0.0; n], vec![0.0; n]);
        if !bridge.bending_on(span, s.start + xi, &mut d2, &mut d3) {
            return None;
        }
        let derivative = if kind == ForceKind::BendingMoment {
            d2
        } else {
            d3
        };
        let values = derivative
            .iter()
            .enumerate()
            .map(|(k, d)| (first + k, -s.bending_stiffness * d));
        Some(Self::new(bridge, first_dof, kind, line, values))
    }

    /// The reaction of support `support` (0-based from `x = 0`, `0 …
    /// spans`); `None` for tabulated shapes.
    pub fn reaction(bridge: &Bridge, first_dof: usize, support: usize) -> Option<Self> {
        let line = bridge.influence_line(Target::Reaction { support })?;
        let mut values: Vec<(usize, f64)> = Vec::new();
        // V_n just after the support (span `support`) minus just before it.
        let sides = [(support, 0.0, 1.0), (support.wrapping_sub(1), 1.0, -1.0)];
        for (span, at, sign) in sides {
            let Some(s) = bridge.spans.get(span) else {
                continue;
            };
            let (first, n) = bridge.touched(span);
            let (mut d2, mut d3) = (vec![0.0; n], vec![0.0; n]);
            if !bridge.bending_on(span, s.start + at * s.length, &mut d2, &mut d3) {
                return None;
            }
            for (k, d) in d3.iter().enumerate() {
                let v = -sign * s.bending_stiffness * d;
                match values.iter_mut().find(|(m, _)| *m == first + k) {
                    Some((_, x)) => *x += v,
                    None => values.push((first + k, v)),
                }
            }
        }
        values.sort_by_key(|&(m, _)| m);
        Some(Self::new(
            bridge,
            first_dof,
            ForceKind::SupportReaction,
            line,
            values.into_iter(),
        ))
    }

    fn new(
        bridge: &Bridge,
        first_dof: usize,
        kind: ForceKind,
        line: InfluenceLine,
        values: impl Iterator<Item = (usize, f64)>,
    ) -> Self {
        let modal = values
            .map(|(mode, value)| ModalTerm {
                mode,
                dof: first_dof + mode,
                value,
                flexibility: value / bridge.modes[mode].stiffness,
            })
            .collect();
        InternalForce {
            kind,
            modal,
            line,
            starts: bridge.spans.iter().map(|s| s.start).collect(),
        }
    }

    /// The bridge modes the output reads.
    pub fn modes(&self) -> impl Iterator<Item = usize> + '_ {
        self.modal.iter().map(|t| t.mode)
    }

    /// The coupled-state DOFs (modes) the output reads.
    pub fn dofs(&self) -> impl Iterator<Item = usize> + '_ {
        self.modal.iter().map(|t| t.dof)
    }

    /// The static influence line alone: the output under a unit downward
    /// load at `x` (m) on span `span`, as the exact static solution gives it.
    pub fn influence(&self, span: usize, x: f64) -> f64 {
        self.line.at(span, x - self.starts[span])
    }

    /// The weight of a load `Q` at `x` on span `span` in the output, beyond
    /// the kept modes: `IL_X(x) − Σ_n X_n φ_n(x)/k_n` (module doc), with
    /// `g` the shapes at `x` of the modes from `first_mode` on.
    pub fn load_weight(&self, span: usize, x: f64, first_mode: usize, g: &[f64]) -> f64 {
        let mut w = self.influence(span, x);
        for t in &self.modal {
            if let Some(&phi) = t.mode.checked_sub(first_mode).and_then(|k| g.get(k)) {
                w -= t.flexibility * phi;
            }
        }
        w
    }

    /// [`Self::load_weight`] of a wheel as configured (0 off the bridge).
    pub fn wheel_weight(&self, w: &WheelContact) -> f64 {
        match w.span {
            Some(span) if w.len > 0 => self.load_weight(span, w.x, w.first_mode, &w.g[..w.len]),
            _ => 0.0,
        }
    }

    /// `Σ_n X_n q_n` of every lane of the modal displacements `u` (rows of
    /// `lanes`) into `out`.
    pub fn modal_part(&self, u: &[f64], lanes: usize, out: &mut [f64]) {
        out.fill(0.0);
        for t in &self.modal {
            let q = &u[t.dof * lanes..(t.dof + 1) * lanes];
            for (o, &q) in out.iter_mut().zip(q) {
                *o = t.value.mul_add(q, *o);
            }
        }
    }

    /// The output from its kept modes' displacements `q(k)` (`k` in the
    /// order of [`Self::modes`]) and the loads `(span, x, Q)` on the
    /// bridge: the same sum as for wheels ([`Self::load_weight`]), for a
    /// model without them (the moving forces), with shapes from `bridge`
    /// into `g` (at least [`Bridge::max_touched`] long).
    pub fn from_loads(
        &self,
        bridge: &Bridge,
        q: impl Fn(usize) -> f64,
        loads: impl Iterator<Item = (usize, f64, f64)>,
        g: &mut [f64],
    ) -> f64 {
        let mut x_out = 0.0;
        for (k, t) in self.modal.iter().enumerate() {
            x_out = t.value.mul_add(q(k), x_out);
        }
        for (span, x, load) in loads {
            let (first, len) = bridge.touched(span);
            let (shapes, slopes) = g.split_at_mut(len);
            bridge.shapes_on(span, x, shapes, &mut slopes[..len]);
            x_out = self
                .load_weight(span, x, first, shapes)
                .mul_add(load, x_out);
        }
        x_out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    const SPAN: (f64, f64, f64, f64) = (30.0, 2.459e11, 3.14e4, 0.01);

    /// A continuous beam of unequal spans and stiffnesses under a uniform
    /// load on one span at a time: the static modal sum `Σ_n M_n ∫φ_n/k_n`
    /// over 45 of its modes (the determinant's modes, their curvatures from
    /// the beam's own functions) gives the three-moment equation's moments
    /// over both inner supports and at midspan of the middle span (the
    /// lines integrated by the same rule) within 0.5 % of the largest. A
    /// distributed load, whose modal sum converges like `1/N³`, not a point
    /// load's `1/N`: the modal values and the static lines agree from two
    /// independent constructions, and the stiffness ratios between spans
    /// matter to both.
    #[test]
    fn a_continuous_beams_modes_sum_to_its_three_moment_lines() {
        let spans = [
            SPAN,
            (40.0, 4.0e11, 3.6e4, 0.01),
            (25.0, 1.5e11, 2.8e4, 0.01),
        ];
        let bridge = Bridge::continuous(&spans, 45);
        let n = bridge.n_modes();
        for (span, fraction) in [(0, 1.0), (1, 0.5), (2, 0.0)] {
            let f = InternalForce::section(&bridge, 0, span, fraction, ForceKind::BendingMoment)
                .unwrap();
            let mut pairs = Vec::new();
            for s in 0..3 {
                let sp = bridge.spans[s];
                let points = 400;
                let h = sp.length / points as f64;
                let (mut q, mut il) = (vec![0.0; n], 0.0);
                for j in 0..=points {
                    let w = if j == 0 || j == points { 0.5 * h } else { h };
                    let x = sp.start + j as f64 * h;
                    let (mut g, mut gp) = (vec![0.0; n], vec![0.0; n]);
                    bridge.shapes_on(s, x, &mut g, &mut gp);
                    for m in 0..n {
                        q[m] += w * g[m] / bridge.modes[m].stiffness;
                    }
                    il += w * f.influence(s, x);
                }
                let mut modal = [0.0];
                f.modal_part(&q, 1, &mut modal);
                pairs.push((modal[0], il));
            }
            let peak = pairs.iter().fold(0.0f64, |m, p| m.max(p.1.abs()));
            for (s, (modal, il)) in pairs.iter().enumerate() {
                assert!(
                    (modal - il).abs() < 5e-3 * peak,
                    "section {span}/{fraction}, load on span {s}: {modal} vs {il}"
                );
            }
            // Loads on the other spans hog the middle span's midspan.
            if span == 1 {
                assert!(pairs[0].1 < 0.0 && pairs[2].1 < 0.0);
            }
        }
    }

    /// Without the correction the modal sum converges to the line as modes
    /// are added: the modal values are right.
    #[test]
    fn the_modal_sum_alone_tends_to_the_line() {
        let err = |modes: usize| {
            let bridge = Bridge::simply_supported(&[SPAN], modes);
            let f = InternalForce::section(&bridge, 0, 0, 0.25, ForceKind::BendingMoment).unwrap();
            let x = 10.0;
            let (mut g, mut gp) = (vec![0.0; modes], vec![0.0; modes]);
            bridge.shapes_on(0, x, &mut g, &mut gp);
            let u: Vec<f64> = (0..modes)
                .map(|m| g[m] / bridge.modes[m].stiffness)
                .collect();
            let mut out = [0.0];
            f.modal_part(&u, 1, &mut out);
            (out[0] - f.influence(0, x)).abs() / f.influence(0, x)
        };
        let (e5, e50) = (err(5), err(50));
        assert!(e5 > 1e-3 && e50 < 0.2 * e5, "{e5} {e50}");
        // The reaction's modal value at an end is EI (nπ/l)³.
        let bridge = Bridge::simply_supported(&[SPAN], 3);
        let r = InternalForce::reaction(&bridge, 0, 0).unwrap();
        for (n, t) in r.modal.iter().enumerate() {
            let k = (n + 1) as f64 * PI / SPAN.0;
            assert!((t.value - SPAN.1 * k.powi(3)).abs() < 1e-9 * t.value);
        }
    }
}
