//! Integrators of the coupled equations: the exact time-dependent FRF, its
//! perturbation series, the mean response to the moving static loads,
//! Monte Carlo samples and the step rule they share. Pure functions of a
//! [`crate::model::System`].
//!
//! The stack, from the bottom: [`schedule`] (the time grid and RK4's
//! substeps), [`rk4`] (the integrator over many lanes), `input` (the
//! track waves and where each stage takes its input), [`step_map`] (the
//! harmonic solves as tabulated linear maps, generic over the method),
//! [`method`] (the methods and their maps' layout), then the solves:
//! [`frf`] (exact), [`perturbation`] (with `averaged`), [`mean`],
//! [`monte_carlo`], with the output evaluation they share (`response`) and
//! the FRF results ([`chunk`]). Beside the stack: [`lti`] (the vehicle on
//! rigid track, the initial state), [`step_rule`] (the internal step) and
//! [`moving_force`] (the closed-form modal response to moving forces).
//! This file dispatches a chunk of frequencies to its method
//! ([`solve_chunk`], [`maps_for`]).

pub(crate) mod averaged;
pub mod chunk;
pub mod frf;
pub(crate) mod input;
#[cfg(test)]
mod internal_forces;
#[cfg(test)]
mod long_train;
pub mod lti;
pub mod mean;
pub mod method;
pub mod monte_carlo;
pub mod moving_force;
pub mod perturbation;
mod response;
pub mod rk4;
pub mod schedule;
pub mod step_map;
pub mod step_rule;

pub use chunk::FrfChunk;
pub use frf::{exact_maps, solve_exact, solve_exact_with};
pub use mean::{MeanResponse, solve_mean};
pub use method::Method;
pub use perturbation::{
    PerturbationFigures, perturbation_maps, solve_perturbation, solve_perturbation_with,
};
pub use schedule::{Schedule, TimeGrid};
pub use step_map::StepMaps;

use crate::model::{Observable, System};
use frf::ExactCost;
use perturbation::SeriesCost;

/// Solves one chunk of frequencies by `method`, through `maps` when given
/// (tabulated by [`maps_for`] for the same system, schedule, observables
/// and method, and a band reaching the chunk's frequencies: maps panic on
/// a frequency above their band's top).
pub fn solve_chunk(
    sys: &System,
    schedule: &Schedule,
    freqs_hz: &[f64],
    observables: &[Observable],
    method: Method,
    maps: Option<&StepMaps>,
) -> (FrfChunk, Option<PerturbationFigures>) {
    let times = schedule.grid.len();
    match (method, maps) {
        (Method::Exact, Some(m)) => (
            solve_exact_with(m, sys, schedule, freqs_hz, observables),
            None,
        ),
        (Method::Exact, None) => (solve_exact(sys, schedule, freqs_hz, observables), None),
        (Method::Perturbation { order }, Some(m)) => {
            let (c, f) = solve_perturbation_with(m, sys, freqs_hz, observables, order, times);
            (c, Some(f))
        }
        (Method::Perturbation { order }, None) => {
            let (c, f) = solve_perturbation(sys, schedule, freqs_hz, observables, order);
            (c, Some(f))
        }
    }
}

/// Whether the solve of `sys` over `schedule` for the frequencies
/// `freqs_hz` and `outputs` outputs by `method` runs through tabulated step
/// maps (`step_map::cost::maps_pay` with the method's costs).
pub fn tabulation_pays(
    sys: &System,
    schedule: &Schedule,
    freqs_hz: &[f64],
    outputs: usize,
    method: Method,
) -> bool {
    let layout = method.map_layout();
    match method {
        Method::Exact => {
            step_map::cost::maps_pay(layout, &ExactCost, sys, schedule, freqs_hz, outputs)
        }
        Method::Perturbation { order } => {
            let cost = SeriesCost { order };
            step_map::cost::maps_pay(layout, &cost, sys, schedule, freqs_hz, outputs)
        }
    }
}

/// The step maps `method` takes on this case of the frequencies
/// `freqs_hz`, when it takes any ([`tabulation_pays`]); with `parallel`,
/// tabulated on as many threads as the current rayon pool has.
pub fn maps_for(
    sys: &System,
    schedule: &Schedule,
    observables: &[Observable],
    method: Method,
    freqs_hz: &[f64],
    parallel: bool,
) -> Option<StepMaps> {
    if !tabulation_pays(sys, schedule, freqs_hz, observables.len(), method) {
        return None;
    }
    let max_hz = step_map::band_top(freqs_hz);
    Some(match method {
        Method::Exact => exact_maps(sys, schedule, observables, max_hz, parallel),
        Method::Perturbation { order } => {
            perturbation_maps(sys, schedule, observables, order, max_hz, parallel)
        }
    })
}
