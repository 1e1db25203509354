//! Integrators of the coupled equations: the exact time-dependent FRF, its
//! perturbation series, the mean response to the moving static loads, and
//! the step rule they share. Pure functions of a [`crate::model::System`].

pub mod block_basis;
pub mod frf;
pub mod lti;
pub mod mean;
pub mod monte_carlo;
pub mod moving_force;
pub mod nodes;
pub mod perturbation;
pub mod product;
pub mod rk4;
pub mod schedule;
pub mod step_map;
pub mod step_rule;

pub use frf::{FrfChunk, exact_maps, solve_exact, solve_exact_with};
pub use mean::{MeanResponse, solve_mean};
pub use perturbation::{
    PerturbationFigures, perturbation_maps, solve_perturbation, solve_perturbation_with,
};
pub use schedule::{Schedule, TimeGrid};
pub use step_map::{StepMaps, tabulation_pays};

use rk4::{Rk4, Staged};

/// Integrates `sys` (`lanes` lanes) over `schedule` from `(u, v)`, calling
/// `observe(n, sys, u, v)` at every output time `t_n` (including `t_0`,
/// before the first step).
pub(crate) fn march<S: Staged>(
    sys: &mut S,
    schedule: &Schedule,
    lanes: usize,
    u: &mut [f64],
    v: &mut [f64],
    mut observe: impl FnMut(usize, &mut S, &[f64], &[f64]),
) {
    let mut rk = Rk4::new(u.len() / lanes.max(1), sys.scratch_rows());
    observe(0, sys, u, v);
    for (n, interval) in schedule.intervals.iter().enumerate() {
        for &s in interval {
            rk.step(sys, s, lanes, u, v);
        }
        observe(n + 1, sys, u, v);
    }
}

/// How the time-dependent FRF is computed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    /// Integrate the time-varying equations themselves.
    Exact,
    /// The perturbation series up to this order (paper Eqs. 15–18).
    Perturbation { order: usize },
}

/// Solves one chunk of frequencies by `method`, through `maps` when given
/// (tabulated by [`maps_for`] for the same system, schedule, observables
/// and method, and a band reaching the chunk's frequencies: maps panic on
/// a frequency above their band's top).
pub fn solve_chunk(
    sys: &crate::model::System,
    schedule: &Schedule,
    freqs_hz: &[f64],
    observables: &[crate::model::Observable],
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

/// The step maps `method` takes on this case of the frequencies
/// `freqs_hz`, when it takes any ([`tabulation_pays`]); with `parallel`,
/// tabulated on as many threads as the current rayon pool has.
pub fn maps_for(
    sys: &crate::model::System,
    schedule: &Schedule,
    observables: &[crate::model::Observable],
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
