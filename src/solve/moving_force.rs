//! Moving point forces on the bridge modes (no vehicle dynamics): the
//! deterministic response used for the EN 1991-2 dynamic check with the
//! HSLM trains ([`crate::model::hslm`]).
//!
//! Axle `k` carries the constant downward force `P_k` at `x_k(t) = v·t − e_k`.
//! The modal equations are uncoupled (docs/physics.md, "Physics in brief"):
//! `m_j q̈_j + c_j q̇_j + k_j q_j = Σ_k P_k φ_j(x_k(t))`. For mode `(n, s)` every
//! axle on span `s` forces it at the same frequency `ω_f = nπv/l_s`, so between
//! two events (an axle entering or leaving the span) the force is
//! `Re(Z e^{iω_f t})` with a constant `Z`, and the solution is exact: the
//! steady harmonic part `Re(H Z e^{iω_f t})`, `H = 1/(k − mω_f² + icω_f)`, plus
//! the damped free vibration that matches the state at the interval's start
//! (Frýba, *Vibration of Solids and Structures under Moving Loads*, 1972,
//! §1.2, for one force). No time step: the output grid only samples it.
//! Needs `0 < ξ < 1` (ξ = 0 with `ω_f` exactly at a natural frequency has no
//! bounded solution).

use crate::model::{Bridge, InternalForce};
use num_complex::Complex64;
use std::f64::consts::PI;

/// Response at `points` on `times`: `disp[p][t]` (m, downward positive) and
/// `acc[p][t]` (m/s²).
#[derive(Debug, Clone, PartialEq)]
pub struct ForcedResponse {
    pub disp: Vec<Vec<f64>>,
    pub acc: Vec<Vec<f64>>,
}

impl ForcedResponse {
    /// `(max |disp|, max |acc|)` of every point over the window.
    pub fn peaks(&self) -> Vec<(f64, f64)> {
        let max = |v: &[f64]| v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        self.disp
            .iter()
            .zip(&self.acc)
            .map(|(d, a)| (max(d), max(a)))
            .collect()
    }
}

/// The axles crossing a bridge: offsets (m behind the leading axle, which
/// is at `x = v·t`), forces (N) and speed (m/s).
#[derive(Debug, Clone, Copy)]
pub struct Axles<'a> {
    pub offsets: &'a [f64],
    pub loads: &'a [f64],
    pub speed: f64,
}

impl Axles<'_> {
    /// `(span, x, P)` of every axle on the bridge at time `t`.
    pub fn on_bridge<'b>(
        &'b self,
        bridge: &'b Bridge,
        t: f64,
    ) -> impl Iterator<Item = (usize, f64, f64)> + 'b {
        self.offsets
            .iter()
            .zip(self.loads)
            .filter_map(move |(e, &p)| {
                let x = self.speed * t - e;
                bridge.span_at(x).map(|s| (s, x, p))
            })
    }
}

/// Exact response `(q, q̈)` of one simply supported mode on `times`
/// (increasing) to the axles (module doc).
pub fn mode_history(
    bridge: &Bridge,
    mode: usize,
    axles: Axles<'_>,
    times: &[f64],
) -> [Vec<f64>; 2] {
    let Axles {
        offsets,
        loads,
        speed,
    } = axles;
    let mode = &bridge.modes[mode];
    let span_of_mode = mode
        .span
        .expect("the closed-form moving-force solution is for simply supported spans");
    let s = &bridge.spans[span_of_mode];
    let kn = mode.n as f64 * PI / s.length;
    let wf = kn * speed;
    // Events: axle k on the span during [(X_s + e_k)/v, (X_s + l + e_k)/v).
    let mut events: Vec<(f64, usize, bool)> = Vec::with_capacity(2 * offsets.len());
    for (k, &e) in offsets.iter().enumerate() {
        events.push(((s.start + e) / speed, k, true));
        events.push(((s.start + s.length + e) / speed, k, false));
    }
    events.sort_by(|a, b| a.0.total_cmp(&b.0));
    // F_k = P_k sin(kn(v t − e_k − X_s)) = Re(−i P_k e^{−iθ_k} e^{iω_f t}).
    let coeff = |k: usize| {
        let theta = kn * (offsets[k] + s.start);
        Complex64::new(0.0, -loads[k]) * Complex64::from_polar(1.0, -theta)
    };
    let (m, c, kk) = (mode.mass, mode.damping, mode.stiffness);
    let h = Complex64::new(1.0, 0.0) / Complex64::new(kk - m * wf * wf, c * wf);
    let w0 = mode.omega;
    let a = c / (2.0 * m);
    let wd = (w0 * w0 - a * a).sqrt();
    let particular = |z: Complex64, t: f64| {
        let e = Complex64::from_polar(1.0, wf * t);
        let p = h * z * e;
        (p.re, (Complex64::new(0.0, wf) * p).re)
    };
    // Advances (q, q̇) from t0 to t1 under the force Re(z e^{iω_f t}).
    let advance = |z: Complex64, t0: f64, t1: f64, q: f64, qd: f64| {
        let (p0, pd0) = particular(z, t0);
        let (u0, ud0) = (q - p0, qd - pd0);
        let tau = t1 - t0;
        let decay = (-a * tau).exp();
        let (sn, cs) = (wd * tau).sin_cos();
        let b = (ud0 + a * u0) / wd;
        let u = decay * (u0 * cs + b * sn);
        let ud = decay * ((-a * u0 + wd * b) * cs + (-a * b - wd * u0) * sn);
        let (p1, pd1) = particular(z, t1);
        (u + p1, ud + pd1)
    };
    let (mut qs, mut qdds) = (
        Vec::with_capacity(times.len()),
        Vec::with_capacity(times.len()),
    );
    let (mut t0, mut q, mut qd) = (times.first().copied().unwrap_or(0.0).min(0.0), 0.0, 0.0);
    let mut z = Complex64::new(0.0, 0.0);
    let mut next = 0;
    for &t in times {
        while next < events.len() && events[next].0 <= t {
            let (te, k, enters) = events[next];
            (q, qd) = advance(z, t0, te, q, qd);
            t0 = te;
            z += if enters { coeff(k) } else { -coeff(k) };
            next += 1;
        }
        (q, qd) = advance(z, t0, t, q, qd);
        t0 = t;
        let force = (z * Complex64::from_polar(1.0, wf * t)).re;
        qs.push(q);
        qdds.push((force - c * qd - kk * q) / m);
    }
    [qs, qdds]
}

/// Exact modal response to the axles, sampled at `times` (s, increasing),
/// at `points`: `(span index, x)` with `x` absolute (m).
/// Simply supported spans only (panics on modes of the whole bridge).
pub fn respond(
    bridge: &Bridge,
    axles: Axles<'_>,
    times: &[f64],
    points: &[(usize, f64)],
) -> ForcedResponse {
    let mut disp = vec![vec![0.0; times.len()]; points.len()];
    let mut acc = vec![vec![0.0; times.len()]; points.len()];
    for (j, mode) in bridge.modes.iter().enumerate() {
        let span_of_mode = mode
            .span
            .expect("the closed-form moving-force solution is for simply supported spans");
        let s = &bridge.spans[span_of_mode];
        let kn = mode.n as f64 * PI / s.length;
        let shapes: Vec<f64> = points
            .iter()
            .map(|&(span, x)| {
                if span == span_of_mode {
                    (kn * (x - s.start)).sin()
                } else {
                    0.0
                }
            })
            .collect();
        if shapes.iter().all(|&g| g == 0.0) {
            continue;
        }
        let [q, qdd] = mode_history(bridge, j, axles, times);
        for (p, &g) in shapes.iter().enumerate() {
            for i in 0..times.len() {
                disp[p][i] += g * q[i];
                acc[p][i] += g * qdd[i];
            }
        }
    }
    ForcedResponse { disp, acc }
}

/// An internal force of the bridge under the axles on `times`: its kept
/// modes' exact response plus the static correction of the axle forces
/// ([`InternalForce`], mode-acceleration method).
pub fn internal_force(
    bridge: &Bridge,
    force: &InternalForce,
    axles: Axles<'_>,
    times: &[f64],
) -> Vec<f64> {
    let histories: Vec<Vec<f64>> = force
        .modes()
        .map(|m| {
            let [q, _] = mode_history(bridge, m, axles, times);
            q
        })
        .collect();
    // Shapes and slopes of the modes under a load.
    let mut scratch = vec![0.0; 2 * bridge.max_touched()];
    times
        .iter()
        .enumerate()
        .map(|(i, &t)| {
            let q = |k: usize| histories[k][i];
            force.from_loads(bridge, q, axles.on_bridge(bridge, t), &mut scratch)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    const L: f64 = 30.0;
    const EI: f64 = 2.459e11;
    const M: f64 = 3.14e4;

    fn axles<'a>(offsets: &'a [f64], loads: &'a [f64], speed: f64) -> Axles<'a> {
        Axles {
            offsets,
            loads,
            speed,
        }
    }

    fn grid(end: f64, n: usize) -> Vec<f64> {
        (0..=n).map(|i| end * i as f64 / n as f64).collect()
    }

    /// Frýba (1972) Eq. (1.29): one undamped force P at speed v on a simply
    /// supported beam, for 0 ≤ t ≤ l/v:
    /// `w(x,t) = w0 Σ 1/(n²(n² − α²))·[sin(nωt) − (α/n) sin(n²ω₁t)]·sin(nπx/l)`,
    /// `w0 = 2Pl³/(π⁴EI)`, `ω = πv/l`, `α = ω/ω₁`.
    fn fryba(p: f64, v: f64, x: f64, t: f64, modes: usize) -> f64 {
        let w1 = (PI / L).powi(2) * (EI / M).sqrt();
        let w = PI * v / L;
        let alpha = w / w1;
        let w0 = 2.0 * p * L.powi(3) / (PI.powi(4) * EI);
        (1..=modes)
            .map(|n| {
                let n = n as f64;
                w0 / (n * n * (n * n - alpha * alpha))
                    * ((n * w * t).sin() - alpha / n * (n * n * w1 * t).sin())
                    * (n * PI * x / L).sin()
            })
            .sum()
    }

    #[test]
    fn one_force_matches_frybas_closed_form() {
        // ξ tiny: Frýba's formula is undamped.
        let modes = 15;
        let b = Bridge::simply_supported(&[(L, EI, M, 1e-9)], modes);
        let (p, v) = (100e3, 40.0);
        let times = grid(L / v, 600);
        for x in [0.5 * L, 0.3 * L] {
            let r = respond(&b, axles(&[0.0], &[p], v), &times, &[(0, x)]);
            let scale = r.peaks()[0].0;
            for (i, &t) in times.iter().enumerate() {
                let want = fryba(p, v, x, t, modes);
                assert!(
                    (r.disp[0][i] - want).abs() < 1e-8 * scale,
                    "x = {x}, t = {t}: {} vs {want}",
                    r.disp[0][i]
                );
            }
        }
    }

    #[test]
    fn a_slow_force_gives_the_static_midspan_deflection() {
        let b = Bridge::simply_supported(&[(L, EI, M, 0.02)], 9);
        let (p, v) = (100e3, 0.5);
        // The force at mid-span at t = l/(2v).
        let r = respond(
            &b,
            axles(&[0.0], &[p], v),
            &[L / (2.0 * v)],
            &[(0, L / 2.0)],
        );
        let stat = p * L.powi(3) / (48.0 * EI);
        assert!(
            (r.disp[0][0] / stat - 1.0).abs() < 2e-3,
            "{} vs {stat}",
            r.disp[0][0]
        );
    }

    #[test]
    fn forces_add_and_the_other_span_stays_at_rest() {
        let b = Bridge::simply_supported(&[(L, EI, M, 0.02), (L, EI, M, 0.02)], 4);
        let times = grid(2.0, 400);
        let pts = [(0, 0.4 * L), (1, 1.5 * L)];
        let both = respond(&b, axles(&[0.0, 7.0], &[1e5, 2e5], 50.0), &times, &pts);
        let a = respond(&b, axles(&[0.0], &[1e5], 50.0), &times, &pts);
        let c = respond(&b, axles(&[7.0], &[2e5], 50.0), &times, &pts);
        for p in 0..2 {
            for i in 0..times.len() {
                let sum = a.disp[p][i] + c.disp[p][i];
                assert!((both.disp[p][i] - sum).abs() <= 1e-12 * sum.abs().max(1e-6));
            }
        }
        // Span 2 is not reached before (X_2 + 0)/v = 0.6 s.
        let early = times.iter().position(|&t| t >= 0.6).unwrap();
        assert!(both.disp[1][..early].iter().all(|&w| w == 0.0));
    }

    /// One axle creeping over a span: with three modes the corrected moment
    /// at midspan and the end reaction are the static `P a (l − x)/l`-type
    /// influence lines (the modal sum alone is a few per cent off).
    #[test]
    fn a_creeping_axle_gives_the_static_moment_and_reaction() {
        use crate::model::{ForceKind, InternalForce};
        let b = Bridge::simply_supported(&[(L, EI, M, 0.02)], 3);
        let (p, v) = (100e3, 0.5);
        let times = grid(L / v, 300);
        let loads = [p];
        let ax = axles(&[0.0], &loads, v);
        let moment = InternalForce::section(&b, 0, 0, 0.5, ForceKind::BendingMoment).unwrap();
        let reaction = InternalForce::reaction(&b, 0, 0).unwrap();
        let m = internal_force(&b, &moment, ax, &times);
        let r = internal_force(&b, &reaction, ax, &times);
        for (i, &t) in times.iter().enumerate() {
            let a = v * t;
            let want_m = if a <= L / 2.0 {
                p * a / 2.0
            } else {
                p * (L - a) / 2.0
            };
            let want_r = if a < L { p * (L - a) / L } else { 0.0 };
            assert!(
                (m[i] - want_m).abs() < 2e-3 * p * L / 4.0,
                "t = {t}: {} vs {want_m}",
                m[i]
            );
            assert!(
                (r[i] - want_r).abs() < 2e-3 * p,
                "t = {t}: {} vs {want_r}",
                r[i]
            );
        }
    }

    /// At speed, three modes with the static correction give the moment of
    /// the plain modal sum `Σ EI k_n² sin(k_n x) q_n` over eighty modes
    /// (which converges like `1/n²`), within 0.5 % of the peak.
    #[test]
    fn the_corrected_moment_matches_many_modes_at_speed() {
        use crate::model::{ForceKind, InternalForce};
        let ax = axles(&[0.0, 2.5, 17.5, 20.0], &[1.35e5; 4], 60.0);
        let times = grid(1.0, 400);
        let x = 0.4 * L;
        let b = Bridge::simply_supported(&[(L, EI, M, 0.01)], 3);
        let f = InternalForce::section(&b, 0, 0, 0.4, ForceKind::BendingMoment).unwrap();
        let few = internal_force(&b, &f, ax, &times);
        let many = Bridge::simply_supported(&[(L, EI, M, 0.01)], 80);
        let mut plain = vec![0.0; times.len()];
        for (j, mode) in many.modes.iter().enumerate() {
            let kn = mode.n as f64 * PI / L;
            let [q, _] = mode_history(&many, j, ax, &times);
            for (p, q) in plain.iter_mut().zip(q) {
                *p += EI * kn * kn * (kn * x).sin() * q;
            }
        }
        let peak = plain.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let gap = few
            .iter()
            .zip(&plain)
            .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        assert!(peak > 1e6 && gap < 5e-3 * peak, "{gap} of {peak}");
    }
}
