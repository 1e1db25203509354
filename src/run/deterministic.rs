//! Deterministic cases (`moving_forces`, `track.profile`): the history job
//! and its reduction to `history.parquet` (output, t, value) and
//! `peaks.parquet` (output, quantity, max_abs, t_at_max) per case.

use super::files::{StudyFolder, case_metadata, key_columns};
use super::outcome::CaseOutcome;
use super::results::{self, HistoryResult, Stored};
use crate::case::HistoryCase;
use crate::case::history::ForceOutput;
use crate::comfort::Filter;
use crate::error::{Error, Result};
use crate::plan::CasePlan;
use crate::solve::monte_carlo::simulate_profiles;
use crate::solve::moving_force::{Axles, internal_force, respond};
use crate::store::manifest::{FileInfo, SolverInfo};
use crate::store::parquet::{Column, Table};
use crate::study::OutputTarget;

/// Every output's history on the output grid: `values[o * times + n]`.
pub fn solve(h: &HistoryCase) -> Vec<f64> {
    match h {
        HistoryCase::MovingForces(m) => {
            let times = m.grid.times();
            let axles = Axles {
                offsets: &m.offsets,
                loads: &m.loads,
                speed: m.speed,
            };
            let points: Vec<(usize, f64)> = m
                .outputs
                .iter()
                .filter_map(|o| match o.what {
                    ForceOutput::Deflection { span, x, .. } => Some((span, x)),
                    ForceOutput::Internal(_) => None,
                })
                .collect();
            let r = respond(&m.bridge, axles, &times, &points);
            let mut point = 0;
            m.outputs
                .iter()
                .flat_map(|o| {
                    let mut series = match &o.what {
                        ForceOutput::Deflection { acceleration, .. } => {
                            point += 1;
                            if *acceleration {
                                r.acc[point - 1].clone()
                            } else {
                                r.disp[point - 1].clone()
                            }
                        }
                        ForceOutput::Internal(f) => internal_force(&m.bridge, f, axles, &times),
                    };
                    // The bridge is at rest until the first axle enters at t = 0.
                    if let Some(w) = o.weighting {
                        Filter::new(w, m.grid.step).apply(&mut series);
                    }
                    series
                })
                .collect()
        }
        HistoryCase::Profile(p) => {
            let obs: Vec<_> = p.outputs.iter().map(|o| o.observable.clone()).collect();
            let weightings: Vec<_> = p.outputs.iter().map(|o| o.weighting).collect();
            // One lane: the histories' layout (o·times + n)·1 is the one above.
            simulate_profiles(
                &p.system,
                &p.schedule,
                &obs,
                vec![p.profile.clone()],
                p.run_in,
                &weightings,
            )
            .values
        }
    }
}

/// The history job of case `case_id` (named in errors).
pub fn history(h: &HistoryCase, case_id: &str) -> Result<HistoryResult> {
    let values = solve(h);
    let names = h.outputs();
    let grid = h.grid();
    if let Some(i) = values.iter().position(|x| !x.is_finite()) {
        return Err(Error::Solver(format!(
            "case {case_id}: the response of output `{}` is not finite at t = {} s",
            names[i / grid.len()].0,
            grid.time(i % grid.len())
        )));
    }
    Ok(HistoryResult {
        outputs: names.len(),
        times: grid.len(),
        history: values,
    })
}

/// What an output reports, as written in `peaks.parquet`.
fn quantity_name(cp: &CasePlan, o: usize) -> &'static str {
    match cp.case.doc.outputs[o].target() {
        Ok(OutputTarget::ContactForce { .. }) => "contact_force",
        Ok(OutputTarget::SupportReaction { .. }) => "support_reaction",
        Ok(OutputTarget::Dof { quantity, .. } | OutputTarget::BridgePoint { quantity, .. }) => {
            quantity.name()
        }
        Err(_) => unreachable!("outputs are validated by case::load"),
    }
}

/// Writes the two files of deterministic case `cp` (model `h`).
pub fn reduce(
    cp: &CasePlan,
    h: &HistoryCase,
    stored: Stored,
    folder: &StudyFolder,
) -> Result<CaseOutcome> {
    let values = stored.load::<HistoryResult>(cp.main)?.history;
    let grid = h.grid();
    let (times, n_out) = (grid.len(), h.outputs().len());
    if values.len() != times * n_out {
        return Err(results::corrupt(
            &stored.jobs[cp.main].key,
            "the history has the wrong size; run with --force to recompute".into(),
        ));
    }
    let t: Vec<f64> = grid.times();
    let mut cols = key_columns(cp, times);
    cols.push((
        "t".into(),
        Column::Float64((0..n_out).flat_map(|_| t.iter().copied()).collect()),
    ));
    cols.push(("value".into(), Column::Float64(values.clone())));
    let meta = |extra| case_metadata(cp, extra);
    let solver = match h {
        HistoryCase::MovingForces(_) => "moving_forces: exact modal response".to_string(),
        HistoryCase::Profile(p) => format!(
            "track.profile: RK4, {} substeps, run_in {} s",
            p.schedule.substeps,
            crate::study::format_number(p.run_in)
        ),
    };
    let history = Table {
        columns: cols,
        metadata: meta(vec![("vbi_study.solver".into(), solver.clone())]),
    };
    let mut files: Vec<FileInfo> = vec![folder.write(cp, "history.parquet", history)?];

    let (mut max_abs, mut t_at) = (Vec::new(), Vec::new());
    let mut quantity = Vec::new();
    for o in 0..n_out {
        let series = &values[o * times..(o + 1) * times];
        // First time of the largest |value| (ties keep the earliest).
        let (k, m) = series
            .iter()
            .enumerate()
            .fold((0, f64::NEG_INFINITY), |(bk, bm), (k, x)| {
                if x.abs() > bm { (k, x.abs()) } else { (bk, bm) }
            });
        max_abs.push(m);
        t_at.push(t[k]);
        quantity.push(quantity_name(cp, o));
    }
    let mut cols = key_columns(cp, 1);
    let names: Vec<String> = [
        "displacement",
        "velocity",
        "acceleration",
        "contact_force",
        "bending_moment",
        "shear_force",
        "support_reaction",
    ]
    .into_iter()
    .filter(|q| quantity.contains(q))
    .map(String::from)
    .collect();
    cols.push((
        "quantity".into(),
        Column::Dictionary {
            keys: quantity
                .iter()
                .map(|q| names.iter().position(|n| n == q).unwrap_or(0) as i32)
                .collect(),
            values: names,
        },
    ));
    cols.push(("max_abs".into(), Column::Float64(max_abs)));
    cols.push(("t_at_max".into(), Column::Float64(t_at)));
    let peaks = Table {
        columns: cols,
        metadata: meta(vec![("vbi_study.solver".into(), solver)]),
    };
    files.push(folder.write(cp, "peaks.parquet", peaks)?);
    Ok(CaseOutcome {
        files,
        ..CaseOutcome::default()
    })
}

/// The manifest's solver entry of a deterministic case.
pub fn solver_info(h: &HistoryCase) -> SolverInfo {
    let grid = h.grid();
    let (method, integrator, substeps) = match h {
        HistoryCase::MovingForces(_) => (
            "moving_forces",
            "closed-form modal response between axle events (no time stepping)",
            0,
        ),
        HistoryCase::Profile(p) => (
            "profile",
            "classical RK4 on a crossing-aware grid, from rest at t = -run_in",
            p.schedule.substeps,
        ),
    };
    SolverInfo {
        method: method.into(),
        order: None,
        strict: false,
        substeps,
        internal_step_s: if substeps == 0 {
            0.0
        } else {
            grid.step / substeps as f64
        },
        integrator: integrator.into(),
        convergence_every_s: None,
        convergence: Vec::new(),
    }
}
