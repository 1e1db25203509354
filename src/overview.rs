//! `vbi-study model STUDY`: what the model of a case is, before anything
//! runs — the bridge's modes (frequency, damping ratio, modal mass), the
//! vehicles' suspension modes on rigid track, the static wheel loads, the
//! train's length and the crossing, the resonance speeds `v = f₁·d/i` of
//! the train's regular axle spacings, and the step rule's internal step.
//! Pure: from the resolved [`CaseModel`] alone; recorded in the manifest and
//! shown in the report.

use nalgebra::{DMatrix, SymmetricEigen};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;
use std::fmt::Write;

use crate::model::{Bridge, Vehicle};
use crate::plan::CaseModel;
use crate::study::format_number;

/// One bridge mode.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BridgeMode {
    /// The span (1-based) of a simply supported span's mode; none for a
    /// mode of the whole (continuous or tabulated) bridge.
    pub span: Option<usize>,
    pub n: usize,
    pub f_hz: f64,
    pub damping_ratio: f64,
    /// Modal mass `∫ m φ² dx`, kg.
    pub modal_mass: f64,
}

/// A suspension mode of the train on rigid track (wheelsets held).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct VehicleMode {
    pub f_hz: f64,
    /// The DOF with the largest share of the mode's kinetic energy.
    pub dominant: String,
    /// How many modes of the train share this frequency and DOF kind (the
    /// same mode of identical vehicles).
    pub count: usize,
}

/// A resonance speed: the i-th sub-harmonic of the first bridge mode
/// excited by a load pattern repeating every `d`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Resonance {
    /// What repeats: `vehicle length`, `bogie centres`, `bogie axles`, …
    pub spacing: String,
    pub d: f64,
    /// `v_i = f₁·d/i` for i = 1, 2, 3, m/s.
    pub speeds: Vec<f64>,
}

/// The model of one case.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Overview {
    pub bridge_kind: String,
    pub bridge_length: f64,
    pub bridge_modes: Vec<BridgeMode>,
    /// Suspension modes (none for moving forces).
    pub vehicle_modes: Vec<VehicleMode>,
    /// Static axle loads, N, front to back.
    pub axle_loads: Vec<f64>,
    /// First to last axle, m.
    pub train_length: f64,
    pub speed: f64,
    /// When the last axle leaves the bridge, s (the first enters at 0).
    pub leaves_at: f64,
    pub window_end: f64,
    pub resonances: Vec<Resonance>,
    /// The integrator's step inside an output step, s, and the substeps;
    /// none for the exact moving-force solution.
    pub internal_step: Option<(f64, usize)>,
}

fn bridge_modes(b: &Bridge) -> Vec<BridgeMode> {
    b.modes
        .iter()
        .map(|m| BridgeMode {
            span: m.span.map(|s| s + 1),
            n: m.n,
            f_hz: m.omega / (2.0 * PI),
            damping_ratio: if m.omega > 0.0 && m.mass > 0.0 {
                m.damping / (2.0 * m.omega * m.mass)
            } else {
                0.0
            },
            modal_mass: m.mass,
        })
        .collect()
}

/// Undamped modes of the vehicle DOFs with every wheelset held still:
/// `K_ff φ = ω² M_ff φ`, `K = Σ k·bᵀb` of the suspension elements.
pub fn suspension_modes(v: &Vehicle) -> Vec<VehicleMode> {
    let held: Vec<usize> = v.wheelsets.iter().map(|w| w.dof).collect();
    let free: Vec<usize> = (0..v.dofs.len()).filter(|d| !held.contains(d)).collect();
    let n = free.len();
    if n == 0 {
        return Vec::new();
    }
    let at = |d: usize| free.iter().position(|&f| f == d);
    let mut k = DMatrix::<f64>::zeros(n, n);
    for e in &v.elements {
        for &(a, ca) in &e.terms {
            for &(b, cb) in &e.terms {
                if let (Some(i), Some(j)) = (at(a), at(b)) {
                    k[(i, j)] += e.stiffness * ca * cb;
                }
            }
        }
    }
    // M^{-1/2} K M^{-1/2}: symmetric, the same eigenvalues ω².
    let s: Vec<f64> = free
        .iter()
        .map(|&d| 1.0 / v.dofs[d].inertia.sqrt())
        .collect();
    let a = DMatrix::from_fn(n, n, |i, j| k[(i, j)] * s[i] * s[j]);
    let eig = SymmetricEigen::new(a);
    let mut modes: Vec<(f64, String)> = (0..n)
        .map(|m| {
            let f = eig.eigenvalues[m].max(0.0).sqrt() / (2.0 * PI);
            // y = M^{1/2}φ: its squares are the DOFs' shares of the modal mass.
            let dom = (0..n)
                .max_by(|&i, &j| {
                    eig.eigenvectors[(i, m)]
                        .abs()
                        .total_cmp(&eig.eigenvectors[(j, m)].abs())
                })
                .unwrap_or(0);
            (f, v.dofs[free[dom]].name.clone())
        })
        .collect();
    modes.sort_by(|a, b| a.0.total_cmp(&b.0));
    // Identical vehicles (and bogies) give the same mode several times:
    // list it once, by its DOF's kind (`vehicle3.bogie2.pitch` → `bogie.pitch`).
    let kind = |name: &str| -> String {
        let tail = name
            .split_once('.')
            .filter(|(h, _)| h.starts_with("vehicle"));
        let t = tail.map_or(name, |(_, t)| t);
        t.chars().filter(|c| !c.is_ascii_digit()).collect()
    };
    let mut out: Vec<VehicleMode> = Vec::new();
    for (f, name) in modes {
        match out
            .iter_mut()
            .find(|m| (m.f_hz - f).abs() <= 1e-6 * f.max(1e-9) && kind(&m.dominant) == kind(&name))
        {
            Some(m) => m.count += 1,
            None => out.push(VehicleMode {
                f_hz: f,
                dominant: kind(&name),
                count: 1,
            }),
        }
    }
    out
}

/// The spacings that repeat along the train: distances at which many axle
/// pairs stand apart (at least two pairs, and a quarter of the axles),
/// most pairs first, leaving out multiples of a spacing with more pairs
/// (the same pattern again, whose speeds it adds nothing to); at most four.
pub fn regular_spacings(offsets: &[f64]) -> Vec<(String, f64)> {
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-6 * a.abs().max(1.0);
    let mut counted: Vec<(f64, usize)> = Vec::new();
    for (i, a) in offsets.iter().enumerate() {
        for b in &offsets[i + 1..] {
            let d = (b - a).abs();
            if d <= 0.0 {
                continue;
            }
            match counted.iter_mut().find(|c| close(c.0, d)) {
                Some(c) => c.1 += 1,
                None => counted.push((d, 1)),
            }
        }
    }
    let least = 2.max(offsets.len().div_ceil(4));
    counted.retain(|c| c.1 >= least);
    counted.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.total_cmp(&b.0)));
    let mut out: Vec<(String, f64, usize)> = Vec::new();
    for (d, n) in counted {
        // A multiple of a spacing with more pairs is that pattern seen
        // again, not a pattern of its own (18 m coaches give 72 m pairs).
        let multiple = out.iter().any(|&(_, k, m)| {
            let r = d / k;
            m > n && r > 1.5 && close(r, r.round())
        });
        if !multiple && out.len() < 4 {
            out.push((format!("{n} axle pairs this far apart"), d, n));
        }
    }
    out.into_iter().map(|(s, d, _)| (s, d)).collect()
}

fn resonances(f1: f64, offsets: &[f64]) -> Vec<Resonance> {
    regular_spacings(offsets)
        .into_iter()
        .map(|(spacing, d)| Resonance {
            spacing,
            d,
            speeds: (1..=3).map(|i| f1 * d / i as f64).collect(),
        })
        .collect()
}

fn bridge_kind(b: &Bridge) -> String {
    let spans = b.spans.len();
    match b.modes.first().map(|m| m.span) {
        Some(Some(_)) | None => format!("{spans} simply supported span(s)"),
        Some(None) => {
            format!("{spans} span(s), modes of the whole bridge (continuous or tabulated)")
        }
    }
}

/// What a vehicle-driven model gives the overview: bridge, vehicle, axle
/// offsets and loads, speed, and the internal step with its substeps.
type Parts<'a> = (
    &'a Bridge,
    Option<&'a Vehicle>,
    Vec<f64>,
    Vec<f64>,
    f64,
    Option<(f64, usize)>,
);

fn driven<'a>(
    system: &'a crate::model::System,
    schedule: &crate::solve::schedule::Schedule,
) -> Parts<'a> {
    (
        &system.bridge,
        Some(&system.vehicle),
        system.vehicle.wheelsets.iter().map(|w| w.offset).collect(),
        system.static_loads.clone(),
        system.speed,
        Some((
            schedule.grid.step / schedule.substeps as f64,
            schedule.substeps,
        )),
    )
}

/// The overview of one case's model.
pub fn overview(model: &CaseModel, window_end: f64) -> Overview {
    use crate::case::HistoryCase;
    let (bridge, vehicle, offsets, loads, speed, internal): Parts = match model {
        CaseModel::Spectral(r) => driven(&r.system, &r.schedule),
        CaseModel::Deterministic(HistoryCase::Profile(p)) => driven(&p.system, &p.schedule),
        CaseModel::Deterministic(HistoryCase::MovingForces(m)) => (
            &m.bridge,
            None,
            m.offsets.clone(),
            m.loads.clone(),
            m.speed,
            None,
        ),
    };
    let offsets: Vec<f64> = offsets;
    let train_length = offsets.iter().copied().fold(0.0, f64::max);
    let modes = bridge_modes(bridge);
    let f1 = modes.iter().map(|m| m.f_hz).fold(f64::INFINITY, f64::min);
    Overview {
        bridge_kind: bridge_kind(bridge),
        bridge_length: bridge.end(),
        bridge_modes: modes,
        vehicle_modes: vehicle.map(suspension_modes).unwrap_or_default(),
        axle_loads: loads,
        train_length,
        speed,
        leaves_at: (bridge.end() + train_length) / speed,
        window_end,
        resonances: if f1.is_finite() {
            resonances(f1, &offsets)
        } else {
            Vec::new()
        },
        internal_step: internal,
    }
}

fn g(x: f64) -> String {
    format_number(crate::study::number::round_sig(x))
}

impl Overview {
    /// The overview as text (SI, with km/h for speeds).
    pub fn text(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(
            s,
            "bridge: {}, {} m, {} mode(s)",
            self.bridge_kind,
            g(self.bridge_length),
            self.bridge_modes.len()
        );
        let _ = writeln!(s, "  span(s)   mode    f (Hz)       ξ   modal mass (kg)");
        for (spans, modes) in span_groups(&self.bridge_modes) {
            for m in modes {
                let _ = writeln!(
                    s,
                    "  {:<8}  {:>4}  {:>8}  {:>6}  {:>16}",
                    spans,
                    m.n,
                    g(m.f_hz),
                    g(m.damping_ratio),
                    g(m.modal_mass)
                );
            }
        }
        if !self.vehicle_modes.is_empty() {
            let _ = writeln!(
                s,
                "vehicle suspension modes on rigid track (wheelsets held):"
            );
            let _ = writeln!(s, "    f (Hz)  mainly              count");
            for m in &self.vehicle_modes {
                let _ = writeln!(s, "  {:>8}  {:<20}  {}", g(m.f_hz), m.dominant, m.count);
            }
        }
        let loads: Vec<String> = group_equal(&self.axle_loads)
            .into_iter()
            .map(|(v, n)| {
                if n > 1 {
                    format!("{} kN ×{n}", g(v / 1e3))
                } else {
                    format!("{} kN", g(v / 1e3))
                }
            })
            .collect();
        let _ = writeln!(
            s,
            "axles: {} (static loads {}, {} kN in all); first to last axle {} m",
            self.axle_loads.len(),
            loads.join(", "),
            g(self.axle_loads.iter().sum::<f64>() / 1e3),
            g(self.train_length)
        );
        let _ = writeln!(
            s,
            "crossing at {} m/s ({} km/h): the first axle enters at t = 0, the last leaves at t = {} s; the window ends at {} s{}",
            g(self.speed),
            g(self.speed * 3.6),
            g(self.leaves_at),
            g(self.window_end),
            if self.window_end + 1e-9 < self.leaves_at {
                " (before it leaves)"
            } else {
                ""
            }
        );
        if !self.resonances.is_empty() {
            let f1 = self
                .bridge_modes
                .iter()
                .map(|m| m.f_hz)
                .fold(f64::INFINITY, f64::min);
            let _ = writeln!(
                s,
                "resonance speeds v = f₁·d/i (f₁ = {} Hz), i = 1, 2, 3:",
                g(f1)
            );
            for r in &self.resonances {
                let v: Vec<String> = r
                    .speeds
                    .iter()
                    .map(|v| format!("{} m/s ({} km/h)", g(*v), g(v * 3.6)))
                    .collect();
                let _ = writeln!(s, "  d = {} m ({}): {}", g(r.d), r.spacing, v.join(", "));
            }
        }
        match self.internal_step {
            Some((h, n)) => {
                let _ = writeln!(
                    s,
                    "integrator: RK4, internal step {} s ({n} substeps per output step)",
                    g(h)
                );
            }
            None => {
                let _ = writeln!(
                    s,
                    "solution: exact modal response to moving forces (no time stepping)"
                );
            }
        }
        s
    }
}

/// The modes by span, spans with the same modes merged (`1–10`); the
/// whole bridge's modes as one group `–`.
fn span_groups(modes: &[BridgeMode]) -> Vec<(String, Vec<&BridgeMode>)> {
    let mut groups: Vec<(Vec<usize>, Vec<&BridgeMode>)> = Vec::new();
    let mut spans: Vec<Option<usize>> = modes.iter().map(|m| m.span).collect();
    spans.dedup();
    let same = |a: &[&BridgeMode], b: &[&BridgeMode]| {
        a.len() == b.len()
            && a.iter().zip(b).all(|(x, y)| {
                x.n == y.n
                    && x.f_hz == y.f_hz
                    && x.damping_ratio == y.damping_ratio
                    && x.modal_mass == y.modal_mass
            })
    };
    let mut whole = Vec::new();
    for sp in spans {
        let these: Vec<&BridgeMode> = modes.iter().filter(|m| m.span == sp).collect();
        let Some(k) = sp else {
            whole = these;
            continue;
        };
        match groups.iter_mut().find(|g| same(&g.1, &these)) {
            Some(g) => g.0.push(k),
            None => groups.push((vec![k], these)),
        }
    }
    let mut out: Vec<(String, Vec<&BridgeMode>)> = groups
        .into_iter()
        .map(|(k, m)| (span_list(&k), m))
        .collect();
    if !whole.is_empty() {
        out.push(("–".to_string(), whole));
    }
    out
}

/// `1–3, 5`: runs of consecutive span numbers.
fn span_list(k: &[usize]) -> String {
    let mut parts: Vec<String> = Vec::new();
    let mut i = 0;
    while i < k.len() {
        let mut j = i;
        while j + 1 < k.len() && k[j + 1] == k[j] + 1 {
            j += 1;
        }
        parts.push(if j > i {
            format!("{}–{}", k[i], k[j])
        } else {
            k[i].to_string()
        });
        i = j + 1;
    }
    parts.join(", ")
}

/// Runs of equal values: `(value, count)`.
fn group_equal(v: &[f64]) -> Vec<(f64, usize)> {
    let mut out: Vec<(f64, usize)> = Vec::new();
    for &x in v {
        match out.last_mut() {
            Some(last) if (last.0 - x).abs() <= 1e-9 * x.abs().max(1.0) => last.1 += 1,
            _ => out.push((x, 1)),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::library;

    #[test]
    fn simply_supported_frequencies_are_the_closed_form() {
        let (l, ei, m, xi) = (30.0, 2.459e11, 3.14e4, 0.01);
        let b = Bridge::simply_supported(&[(l, ei, m, xi)], 3);
        let modes = bridge_modes(&b);
        for (k, mode) in modes.iter().enumerate() {
            let n = (k + 1) as f64;
            let f = (n * PI / l).powi(2) * (ei / m).sqrt() / (2.0 * PI);
            assert!((mode.f_hz - f).abs() < 1e-12 * f, "{} vs {f}", mode.f_hz);
            assert!((mode.damping_ratio - xi).abs() < 1e-12);
            assert!((mode.modal_mass - m * l / 2.0).abs() < 1e-9 * m * l);
            assert_eq!(mode.span, Some(1));
        }
    }

    /// The paper's coach: body bounce √(2k₂/m_b), body pitch √(2k₂a²/J_b),
    /// bogie bounce √((k₂ + 2k₁)/m_t) and pitch √(2k₁b²/J_t) — exact for
    /// this symmetric vehicle with held wheelsets (body bounce and pitch
    /// couple to the bogies, so those two are checked against the 3-DOF
    /// closed forms: the 2×2 problems of bounce and of pitch).
    #[test]
    fn the_paper_coach_modes_are_the_closed_forms() {
        let preset = library::preset("paper").expect("the paper preset");
        let v = preset.vehicle();
        let crate::model::library::Layout::FourAxle(p) = preset.layout else {
            panic!("the paper coach has four axles")
        };
        let modes = suspension_modes(&v);
        assert_eq!(modes.iter().map(|m| m.count).sum::<usize>(), 6);
        // Bogie pitch is decoupled: primary springs only.
        let bogie_pitch = (2.0 * p.primary_stiffness * p.half_axle_distance.powi(2)
            / p.bogie_pitch_inertia)
            .sqrt()
            / (2.0 * PI);
        assert!(
            modes.iter().any(|m| m.dominant.ends_with("pitch")
                && m.dominant.starts_with("bogie")
                && (m.f_hz - bogie_pitch).abs() < 1e-9 * bogie_pitch),
            "{modes:?} vs {bogie_pitch}"
        );
        // Bounce: [2k2, -2k2; -2k2, 2k2 + 4k1] on (m_b, 2m_t) for the
        // symmetric (in-phase bogies) pair.
        let (k1, k2) = (p.primary_stiffness, p.secondary_stiffness);
        let (mb, mt) = (p.body_mass, p.bogie_mass);
        let kk =
            DMatrix::from_row_slice(2, 2, &[2.0 * k2, -2.0 * k2, -2.0 * k2, 2.0 * k2 + 4.0 * k1]);
        let s = [1.0 / mb.sqrt(), 1.0 / (2.0 * mt).sqrt()];
        let a = DMatrix::from_fn(2, 2, |i, j| kk[(i, j)] * s[i] * s[j]);
        let mut w: Vec<f64> = SymmetricEigen::new(a)
            .eigenvalues
            .iter()
            .map(|x| x.sqrt() / (2.0 * PI))
            .collect();
        w.sort_by(f64::total_cmp);
        let body = modes.iter().find(|m| m.dominant == "body.bounce").unwrap();
        assert!(
            (body.f_hz - w[0]).abs() < 1e-9 * w[0],
            "{} vs {}",
            body.f_hz,
            w[0]
        );
    }

    #[test]
    fn spacings_of_a_coach_and_of_a_train() {
        // One coach: the bogie axles and the bogie centres, two pairs each.
        let coach = [0.0, 2.5, 17.5, 20.0];
        let d: Vec<f64> = regular_spacings(&coach).into_iter().map(|x| x.1).collect();
        assert_eq!(d, [2.5, 17.5]);
        // Three identical coaches 26 m apart: the coach length first (8
        // pairs), not its multiple 52 m; the 6 m between coaches is rare.
        let train: Vec<f64> = (0..3)
            .flat_map(|k| coach.iter().map(move |e| e + 26.0 * k as f64))
            .collect();
        let d: Vec<f64> = regular_spacings(&train).into_iter().map(|x| x.1).collect();
        assert_eq!(d[0], 26.0, "{d:?}");
        assert!(
            d.contains(&2.5) && d.contains(&17.5) && !d.contains(&52.0),
            "{d:?}"
        );
        // HSLM-A8: its coach length D = 25 m is among the spacings.
        let a8 = crate::model::hslm::HslmTrain::by_name("A8").unwrap();
        let d: Vec<f64> = regular_spacings(&a8.axle_offsets())
            .into_iter()
            .map(|x| x.1)
            .collect();
        assert!(d.iter().any(|x| (x - 25.0).abs() < 1e-9), "{d:?}");
        assert!(
            !d.iter().any(|x| (x - 100.0).abs() < 1e-9),
            "a multiple of D: {d:?}"
        );
        // HSLM-A1 (D = 18 m, d = 2 m): no 72 m or 90 m.
        let a1 = crate::model::hslm::HslmTrain::by_name("A1").unwrap();
        let d: Vec<f64> = regular_spacings(&a1.axle_offsets())
            .into_iter()
            .map(|x| x.1)
            .collect();
        assert!(d.contains(&18.0) && d.contains(&2.0), "{d:?}");
        assert!(d.iter().all(|x| *x < 36.0), "{d:?}");
    }
}
