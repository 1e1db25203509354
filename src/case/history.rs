//! Resolution of the deterministic studies: `moving_forces` (constant axle
//! forces on the bridge modes, EN 1991-2 6.4.6 with the HSLM-A trains of
//! Annex E) and `track.profile` (a measured profile through the coupled
//! vehicle–bridge model). Pure: no I/O beyond the loader's cached profile.

use std::sync::Arc;

use super::outputs::{NamedOutput, internal_force, outputs};
use super::system::{bridge, system};
use crate::model::{self, InternalForce, System, hslm::HslmTrain};
use crate::solve::{Schedule, TimeGrid, step_rule};
use crate::study::{self, StudyDoc};
use crate::track::measured::MeasuredProfile;

/// An output of a moving-force case.
#[derive(Debug, Clone, PartialEq)]
pub struct ForcePoint {
    pub name: String,
    pub what: ForceOutput,
    /// The frequency weighting its history passes through (from rest).
    pub weighting: Option<crate::comfort::Weighting>,
}

/// What a moving-force output observes.
#[derive(Debug, Clone, PartialEq)]
pub enum ForceOutput {
    /// The deflection (or its acceleration) at absolute `x` (m) on 0-based `span`.
    Deflection {
        span: usize,
        x: f64,
        acceleration: bool,
    },
    /// A bending moment, shear or support reaction.
    Internal(InternalForce),
}

impl ForcePoint {
    pub fn unit(&self) -> &'static str {
        match &self.what {
            ForceOutput::Deflection {
                acceleration: true, ..
            } => "m/s^2",
            ForceOutput::Deflection { .. } => "m",
            ForceOutput::Internal(f) => f.kind.unit(),
        }
    }
}

/// Constant forces crossing simply supported spans.
#[derive(Debug, Clone)]
pub struct MovingForceCase {
    pub bridge: model::Bridge,
    /// Axle offsets behind the leading axle, m, and their forces, N.
    pub offsets: Vec<f64>,
    pub loads: Vec<f64>,
    pub speed: f64,
    pub grid: TimeGrid,
    pub outputs: Vec<ForcePoint>,
}

/// The coupled model running over a measured profile.
#[derive(Debug, Clone)]
pub struct ProfileCase {
    pub system: System,
    pub schedule: Schedule,
    pub outputs: Vec<NamedOutput>,
    pub profile: Arc<MeasuredProfile>,
    /// Time on the profile before t = 0, from rest, s.
    pub run_in: f64,
}

/// A resolved deterministic case.
#[derive(Debug, Clone)]
pub enum HistoryCase {
    MovingForces(MovingForceCase),
    Profile(ProfileCase),
}

impl HistoryCase {
    pub fn grid(&self) -> TimeGrid {
        match self {
            HistoryCase::MovingForces(m) => m.grid,
            HistoryCase::Profile(p) => p.schedule.grid,
        }
    }

    /// `(name, unit)` of every output, in study order.
    pub fn outputs(&self) -> Vec<(String, &'static str)> {
        match self {
            HistoryCase::MovingForces(m) => m
                .outputs
                .iter()
                .map(|o| (o.name.clone(), o.unit()))
                .collect(),
            HistoryCase::Profile(p) => p.outputs.iter().map(|o| (o.name.clone(), o.unit)).collect(),
        }
    }

    /// RK4 substeps per output step (0: exact, no time stepping).
    pub fn substeps(&self) -> usize {
        match self {
            HistoryCase::MovingForces(_) => 0,
            HistoryCase::Profile(p) => p.schedule.substeps,
        }
    }

    /// Degrees of freedom integrated (modes, or the coupled model's DOFs).
    pub fn n_dofs(&self) -> usize {
        match self {
            HistoryCase::MovingForces(m) => m.bridge.modes.len(),
            HistoryCase::Profile(p) => p.system.n_dofs(),
        }
    }
}

/// The axles of a validated `moving_forces` block: offsets (m) and forces (N).
pub fn axles(mf: &study::MovingForces) -> (Vec<f64>, Vec<f64>) {
    match (&mf.hslm, &mf.axles) {
        (Some(name), _) => {
            let t = HslmTrain::by_name(name).expect("the HSLM name is validated by case::check");
            let e = t.axle_offsets();
            let p = vec![t.force; e.len()];
            (e, p)
        }
        (None, Some(list)) => list.iter().map(|a| (a.offset, a.load)).unzip(),
        (None, None) => unreachable!("moving_forces is validated by case::check"),
    }
}

/// Resolves a validated deterministic document.
pub fn resolve_history(doc: &StudyDoc) -> HistoryCase {
    let grid = TimeGrid::new(doc.time.end, doc.time.step);
    if let Some(mf) = &doc.moving_forces {
        let bridge = bridge(&doc.bridge);
        let (offsets, loads) = axles(mf);
        let outputs = doc
            .outputs
            .iter()
            .map(|o| {
                let target = o
                    .target()
                    .expect("moving-force outputs are validated by study::load");
                let what = match internal_force(&bridge, 0, &target) {
                    Some(f) => ForceOutput::Internal(f),
                    None => {
                        let p = o
                            .bridge_point
                            .as_ref()
                            .expect("moving-force outputs are validated as bridge points");
                        let s = &bridge.spans[p.span as usize - 1];
                        ForceOutput::Deflection {
                            span: p.span as usize - 1,
                            x: s.start + p.position * s.length,
                            acceleration: o.quantity == Some(study::Quantity::Acceleration),
                        }
                    }
                };
                ForcePoint {
                    name: o.name.clone(),
                    what,
                    weighting: o.weighting,
                }
            })
            .collect();
        return HistoryCase::MovingForces(MovingForceCase {
            bridge,
            offsets,
            loads,
            speed: doc.speed,
            grid,
            outputs,
        });
    }
    let track = doc.track();
    let resolved = track
        .resolved
        .as_ref()
        .expect("study::load reads the profile before resolution");
    let profile = study::profile_file::of(resolved);
    let system = system(doc);
    // The profile's content reaches v/(2Δx) Hz; the output grid shows up to its
    // Nyquist frequency, and the step rule resolves the smaller of the two.
    let content_hz = doc.speed / (2.0 * profile.min_spacing());
    let max_hz = content_hz.min(0.5 / doc.time.step);
    let rate = step_rule::fastest_motion(&system, &grid, max_hz);
    let substeps = step_rule::substeps_for(rate, grid.step);
    let schedule = Schedule::new(grid, substeps, &system.crossing_times(grid.end()));
    let outputs = outputs(doc, &system);
    HistoryCase::Profile(ProfileCase {
        system,
        schedule,
        outputs,
        profile,
        run_in: track.run_in.unwrap_or(study::DEFAULT_PROFILE_RUN_IN),
    })
}
