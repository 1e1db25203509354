//! Whether a case's solves run through tabulated step maps
//! ([`maps_pay`]): the maps' dense products and memory against the
//! lane kernel's sparse operator, per stride, from the model alone. The
//! generic part (strides, their inputs, the tabulation's overhead) is here;
//! each method supplies what one of its strides costs ([`MapCost`]).

use std::f64::consts::PI;

use super::layout::{MapLayout, band_top, padded, stride_nodes, strides};
use crate::model::System;
use crate::solve::schedule::{Schedule, Substep, TIME_TOL, stage_times};

/// How many times more multiply–adds per lane the model's dense estimate
/// may count than its sparse one and the maps still win. The product runs
/// at the multiply–add rate and the sparse RK4 operator is load-bound, and
/// the estimate counts whole trains as one block where the maps find
/// vehicles off the bridge apart. Calibrated against the lane kernel on
/// trains of one to four coaches on an AVX2 machine, where the dense
/// product is slowest relative to it (BENCHMARKS.md): the two break even at
/// two coaches. The choice must not depend on the CPU (a resumed run on
/// another machine must take the same path), so AVX-512 machines, where
/// the maps win further, use the same figure.
const DENSE_ADVANTAGE: f64 = 3.0;

/// The tabulation's cost in RK4 solves of its lanes (padded to whole
/// blocks): packing, interning and the inner output rows come on top of
/// the integration (measured on the paper case, BENCHMARKS.md).
const TABULATION_OVERHEAD: f64 = 1.5;

/// The most memory the maps of one case may take (bytes).
const MAP_BUDGET: f64 = 256e6;

/// One stride of output intervals as the cost model sees it.
#[derive(Debug, Clone)]
pub struct StrideShape<'a> {
    /// Its output intervals.
    pub intervals: std::ops::Range<usize>,
    /// Its RK4 substeps.
    pub substeps: &'a [Substep],
    /// Input columns of its map: the wheels times the stride's nodes or
    /// stage times, whichever are fewer.
    pub inputs: f64,
    /// Input columns an inner output time reads: all the nodes, or on
    /// average half the stage times.
    pub inner_inputs: f64,
    /// RK4 stages of the stride (four per substep).
    pub stages: f64,
    /// Output times inside the stride.
    pub inner: f64,
    /// Outputs of the solve.
    pub outputs: f64,
    /// Unit inputs of the stride's largest piece (lanes of its RK4 run
    /// beyond the states).
    pub piece_inputs: f64,
}

/// What one stride of a method's maps costs, in multiply–adds per lane
/// (`dense` of the maps, `sparse` of the lane kernel's stages), values
/// held (`stored`), and lanes of its tabulation (`tab_lanes`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StrideCost {
    pub dense: f64,
    pub stored: f64,
    pub sparse: f64,
    pub tab_lanes: f64,
}

/// A method's cost model of its maps, stride by stride.
pub trait MapCost {
    fn stride_cost(&self, sys: &System, stride: &StrideShape<'_>) -> StrideCost;
}

/// Whether the solve of `sys` over `schedule` for the frequencies
/// `freqs_hz` and `outputs` outputs runs through step maps laid out as
/// `layout` and costing `cost`, decided from the model before any work
/// (and so the same in a resumed run, and on any CPU): the maps' dense
/// products must beat the lane kernel's sparse operator by the margin the
/// product's speed allows, with enough frequencies to share the
/// tabulation (one RK4 solve of its lanes), within the memory budget.
pub fn maps_pay(
    layout: MapLayout,
    cost: &impl MapCost,
    sys: &System,
    schedule: &Schedule,
    freqs_hz: &[f64],
    outputs: usize,
) -> bool {
    let freqs = freqs_hz.len();
    let max_omega = 2.0 * PI * band_top(freqs_hz);
    let wheels = sys.n_wheels();
    let tol = TIME_TOL * schedule.grid.step;
    let (mut dense, mut stored, mut sparse, mut tab_lanes) = (0.0, 0.0, 0.0, 0.0);
    let piece = layout.piece;
    for (ivs, times) in strides(schedule, layout.stride, tol) {
        let substeps: Vec<Substep> = schedule.intervals[ivs.clone()].concat();
        let stage_inputs = (wheels * times.len()) as f64;
        let piece_inputs = ivs
            .clone()
            .step_by(piece)
            .map(|n| {
                let p = n..(n + piece).min(ivs.end);
                wheels * stage_times(&schedule.intervals[p].concat(), tol).len()
            })
            .max()
            .unwrap_or(0) as f64;
        // Folded onto nodes, the inputs are fewer, but an inner output time
        // reads all of them instead of (on average) half.
        let (inputs, inner_inputs) =
            match stride_nodes(max_omega, &ivs, schedule.grid.step, times.len()) {
                Some(k) => ((wheels * k) as f64, (wheels * k) as f64),
                None => (stage_inputs, stage_inputs / 2.0),
            };
        let shape = StrideShape {
            inner: (ivs.len() - 1) as f64,
            intervals: ivs,
            stages: substeps.len() as f64 * 4.0,
            substeps: &substeps,
            inputs,
            inner_inputs,
            outputs: outputs as f64,
            piece_inputs,
        };
        let c = cost.stride_cost(sys, &shape);
        dense += c.dense;
        stored += c.stored;
        sparse += c.sparse;
        tab_lanes = f64::max(tab_lanes, c.tab_lanes);
    }
    let lanes = 2.0 * freqs as f64;
    let share = 1.0 - TABULATION_OVERHEAD * padded(tab_lanes as usize) as f64 / lanes;
    share > 0.0 && dense <= DENSE_ADVANTAGE * share * sparse && stored * 8.0 <= MAP_BUDGET
}

#[cfg(test)]
mod tests {
    use crate::model::testing::paper_system;
    use crate::solve::{Method, Schedule, TimeGrid, tabulation_pays};

    /// The paper case's maps pay at its 1000 frequencies (exact and
    /// perturbation order 2), not at 100 (the tabulation costs about 1.5
    /// solves of 128 lanes), and not for trains of four or eight coaches
    /// coupled through the bridge (measured slower there, BENCHMARKS.md).
    #[test]
    fn tabulation_pays_where_measured() {
        use crate::model::testing::paper_system_with;
        use crate::model::{FourAxleParams, Vehicle};
        let sys = paper_system();
        let grid = TimeGrid::new(2.0, 0.001);
        let sch = Schedule::new(grid, 2, &sys.crossing_times(grid.end()));
        let band = |n: usize| -> Vec<f64> {
            (0..n)
                .map(|j| 0.6 + 59.4 * j as f64 / (n - 1) as f64)
                .collect()
        };
        assert!(tabulation_pays(&sys, &sch, &band(1000), 5, Method::Exact));
        assert!(tabulation_pays(
            &sys,
            &sch,
            &band(1000),
            5,
            Method::Perturbation { order: 2 }
        ));
        assert!(!tabulation_pays(&sys, &sch, &band(100), 5, Method::Exact));
        let grid = TimeGrid::new(1.0, 0.001);
        let sch = Schedule::new(grid, 2, &sys.crossing_times(grid.end()));
        assert!(tabulation_pays(&sys, &sch, &band(250), 5, Method::Exact));
        let coach = Vehicle::four_axle(&FourAxleParams::paper());
        for coaches in [4, 8] {
            let long = paper_system_with(Vehicle::train(
                &vec![coach.clone(); coaches],
                &vec![7.5; coaches],
            ));
            let sch = Schedule::new(grid, 2, &long.crossing_times(grid.end()));
            assert!(!tabulation_pays(&long, &sch, &band(250), 5, Method::Exact));
        }
    }
}
