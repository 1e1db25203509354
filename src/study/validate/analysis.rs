//! Which blocks each kind of analysis needs and refuses, and the settings of
//! a random analysis: the solver, the EPSD output and the Monte Carlo run.

use super::super::format::{MAX_MC_PATHS, Solver, StudyDoc};
use super::super::keypath::path;
use super::super::number::format_number as num;
use super::checker::Checker;

/// Highest accepted `solver.order`.
const MAX_ORDER: u32 = 10;
/// Monte Carlo samples and components above which a study is refused.
const MAX_SAMPLES: u32 = 10_000_000;
const MAX_COMPONENTS: u32 = 1_000_000;

impl Checker {
    /// Which blocks an analysis needs and which it refuses.
    pub(super) fn analysis_blocks(&mut self, doc: &StudyDoc) {
        let profile = doc.track.as_ref().is_some_and(|t| t.profile.is_some());
        let why = if doc.moving_forces.is_some() {
            "a `moving_forces` study is the exact response to constant forces (no irregularity, \
             no vehicle, no random part)"
        } else if profile {
            "a `track.profile` study is one deterministic time history of the measured profile"
        } else {
            ""
        };
        let refuse = |c: &mut Checker, key: &str, present: bool| {
            if present {
                c.fail(
                    path(key),
                    format!("`{key}` has no meaning here: {why}; remove it"),
                );
            }
        };
        if doc.moving_forces.is_some() {
            if doc.vehicle.is_some() || doc.train.is_some() {
                let key = if doc.vehicle.is_some() {
                    "vehicle"
                } else {
                    "train"
                };
                self.fail(
                    path(key),
                    "give either `moving_forces` (constant axle forces) or a `vehicle`/`train` \
                     (the coupled model), not both",
                );
            }
            refuse(self, "track", doc.track.is_some());
        }
        if doc.is_deterministic() {
            refuse(self, "frequency", doc.frequency.is_some());
            refuse(self, "solver", doc.solver.is_some());
            refuse(self, "epsd", doc.epsd.is_some());
            refuse(self, "monte_carlo", doc.monte_carlo.is_some());
            refuse(self, "checks", doc.checks.is_some());
            return;
        }
        let hint = "(or `moving_forces` / `track.profile` for a deterministic time history)";
        match &doc.track {
            None => self.fail(
                path("track"),
                format!("the study needs `track`: an irregularity `spectrum` {hint}"),
            ),
            Some(t) if t.spectrum.is_none() => self.fail(
                path("track.spectrum"),
                "`track` needs `spectrum` (a random analysis) or `profile` (a measured profile CSV)",
            ),
            Some(_) => {}
        }
        if doc.frequency.is_none() {
            self.fail(
                path("frequency"),
                format!("a spectral study needs `frequency`: min_hz, max_hz, points {hint}"),
            );
        }
        if doc.solver.is_none() {
            self.fail(
                path("solver"),
                format!("a spectral study needs `solver`: method exact or perturbation {hint}"),
            );
        }
    }

    pub(super) fn solver(&mut self, s: &Solver) {
        if s.order > MAX_ORDER {
            self.fail(
                path("solver.order"),
                format!("order must be from 0 to {MAX_ORDER}, got {}", s.order),
            );
        }
        if s.substeps == Some(0) {
            self.fail(
                path("solver.substeps"),
                "substeps must be a whole number ≥ 1 (or left out for automatic)",
            );
        }
    }

    pub(super) fn epsd(&mut self, doc: &StudyDoc) {
        let Some(every) = doc.epsd.as_ref().and_then(|e| e.every) else {
            return;
        };
        let key = path("epsd.every");
        if !(every.is_finite() && every > 0.0) {
            self.fail(
                key,
                format!(
                    "epsd.every must be a finite number > 0 s, got {}",
                    num(every)
                ),
            );
        } else if doc.time.step.is_finite() && every < doc.time.step {
            self.fail(
                key,
                format!(
                    "epsd.every = {} s is finer than time.step = {} s; use a value ≥ time.step",
                    num(every),
                    num(doc.time.step)
                ),
            );
        }
    }

    pub(super) fn monte_carlo(&mut self, doc: &StudyDoc) {
        let Some(mc) = &doc.monte_carlo else {
            return;
        };
        if mc.samples < 2 {
            self.fail(
                path("monte_carlo.samples"),
                format!(
                    "samples must be ≥ 2 (a standard deviation needs two), got {}",
                    mc.samples
                ),
            );
        }
        if mc.samples > MAX_SAMPLES {
            self.fail(
                path("monte_carlo.samples"),
                format!(
                    "samples = {} is more than the limit of {MAX_SAMPLES}",
                    mc.samples
                ),
            );
        }
        if mc.components > MAX_COMPONENTS {
            self.fail(
                path("monte_carlo.components"),
                format!(
                    "components = {} is more than the limit of {MAX_COMPONENTS}",
                    mc.components
                ),
            );
        }
        self.non_negative(path("monte_carlo.run_in"), mc.run_in, "run_in (s)");
        if mc.paths > MAX_MC_PATHS {
            self.fail(
                path("monte_carlo.paths"),
                format!(
                    "paths (sample histories kept for plots) must be at most {MAX_MC_PATHS}, got {}",
                    mc.paths
                ),
            );
        }
        if mc.components < 1 {
            self.fail(
                path("monte_carlo.components"),
                "components must be ≥ 1, got 0",
            );
        }
    }
}
