//! Monte Carlo simulation of the coupled equations (paper §4.1): many
//! irregularity samples integrated together, each a real lane of the same
//! operator and RK4 schedule as the spectral core, with the moving static
//! loads, from rest at `t = −run_in` on rigid track so that the vehicle is
//! stationary when it reaches the bridge at `t = 0`.

use std::ops::Range;

use super::response::OutputState;
use super::rk4::{Staged, march};
use super::schedule::{Schedule, TimeGrid};
use crate::comfort::{Filter, Weighting};
use crate::lanes::{RowSink, StateRows};
use crate::model::observable::evaluate_all;
use crate::model::operator::Rows;
use crate::model::{Activity, Configuration, Excitation, Observable, System};
use crate::track::samples::{Components, ProfileBatch, phases};

/// Output time histories of a batch of samples: `values[(o * times + n) * samples + s]`.
#[derive(Debug, Clone, PartialEq)]
pub struct McHistories {
    pub times: usize,
    pub outputs: usize,
    pub samples: usize,
    pub values: Vec<f64>,
}

impl McHistories {
    /// The values of all samples of output `o` at `t_n`.
    pub fn at(&self, o: usize, n: usize) -> &[f64] {
        let i = (o * self.times + n) * self.samples;
        &self.values[i..i + self.samples]
    }
}

/// A profile a lane runs over: `(r(x), r'(x))`.
pub trait LaneProfile {
    fn eval(&self, x: f64) -> (f64, f64);
}

/// The track under every lane of a run: `r(x)` and `r'(x)` of lane `l`
/// into `r[l]`, `d[l]`.
pub trait LaneSource {
    fn lanes(&self) -> usize;
    fn eval_lanes(&self, x: f64, r: &mut [f64], d: &mut [f64]);
}

impl<P: LaneProfile> LaneSource for Vec<P> {
    fn lanes(&self) -> usize {
        self.len()
    }

    fn eval_lanes(&self, x: f64, r: &mut [f64], d: &mut [f64]) {
        for ((p, r), d) in self.iter().zip(r).zip(d) {
            (*r, *d) = p.eval(x);
        }
    }
}

impl LaneSource for ProfileBatch {
    fn lanes(&self) -> usize {
        ProfileBatch::lanes(self)
    }

    fn eval_lanes(&self, x: f64, r: &mut [f64], d: &mut [f64]) {
        self.eval_into(x, r, d);
    }
}

impl LaneProfile for crate::track::measured::MeasuredProfile {
    fn eval(&self, x: f64) -> (f64, f64) {
        crate::track::measured::MeasuredProfile::eval(self, x)
    }
}

impl<P: LaneProfile> LaneProfile for std::sync::Arc<P> {
    fn eval(&self, x: f64) -> (f64, f64) {
        P::eval(self, x)
    }
}

struct McSystem<'a, P> {
    sys: &'a System,
    /// Per stage: configuration and track input (`r[i * lanes + l]`).
    cfg: [Configuration; 3],
    r: [Vec<f64>; 3],
    r_dot: [Vec<f64>; 3],
    profiles: P,
    /// Added to the integrator's time: `−run_in` during the run-in.
    offset: f64,
    /// Integrate the vehicle's DOFs alone (the run-in: every wheel on rigid
    /// track before the bridge, the bridge at rest).
    vehicle_only: bool,
    /// Narrows each stage to the rows the train reaches (a solve from rest).
    activity: Option<Activity>,
}

impl<P: LaneSource> McSystem<'_, P> {
    /// Configuration and track input of stage `k` at integrator time `t`.
    fn fill(&mut self, k: usize, t: f64, side: f64) {
        let (t, side) = (t + self.offset, side + self.offset);
        self.sys.configure(t, side, &mut self.cfg[k]);
        if let Some(a) = &self.activity {
            a.restrict(self.sys, side, &mut self.cfg[k]);
        }
        assert!(
            !self.vehicle_only || self.cfg[k].wheels.iter().all(|w| w.len == 0),
            "the vehicle alone only while every wheel is off the bridge"
        );
        let lanes = self.profiles.lanes();
        let speed = self.sys.speed;
        for (i, w) in self.sys.vehicle.wheelsets.iter().enumerate() {
            let x = speed * t - w.offset;
            let r = &mut self.r[k][i * lanes..(i + 1) * lanes];
            let r_dot = &mut self.r_dot[k][i * lanes..(i + 1) * lanes];
            self.profiles.eval_lanes(x, r, r_dot);
            r_dot.iter_mut().for_each(|d| *d *= speed);
        }
    }

    fn excitation(&self, k: usize) -> Excitation<'_> {
        Excitation {
            r: Some(&self.r[k]),
            r_dot: Some(&self.r_dot[k]),
            stride: self.profiles.lanes(),
            static_loads: true,
        }
    }
}

impl<'a, P: LaneSource> McSystem<'a, P> {
    fn new(
        sys: &'a System,
        profiles: P,
        offset: f64,
        vehicle_only: bool,
        activity: Option<Activity>,
    ) -> Self {
        let len = sys.n_wheels() * profiles.lanes();
        McSystem {
            sys,
            cfg: std::array::from_fn(|_| sys.new_configuration()),
            r: std::array::from_fn(|_| vec![0.0; len]),
            r_dot: std::array::from_fn(|_| vec![0.0; len]),
            profiles,
            offset,
            vehicle_only,
            activity,
        }
    }

    /// Integrates from rest over the run-in `warm` (integrator times `0 ..
    /// run_in`, offset to end at `t = 0`). Before `t = 0` every wheel is on
    /// rigid track and the bridge stays at rest, its rows exact zeros: with
    /// `vehicle_only` the run-in (most of the steps) integrates the
    /// vehicle's rows alone, to the same bits.
    /// `at_output(k, mc, u, v)` sees the state at each of the run-in's
    /// output times (only the vehicle's rows with `vehicle_only`).
    fn run_in(
        &mut self,
        warm: &Schedule,
        u: &mut [f64],
        v: &mut [f64],
        at_output: impl FnMut(usize, &mut Self, &[f64], &[f64]),
    ) {
        if warm.intervals.is_empty() {
            return;
        }
        let lanes = self.profiles.lanes();
        let rows = if self.vehicle_only {
            self.sys.vehicle.n_dofs()
        } else {
            self.sys.n_dofs()
        };
        let (u, v) = (&mut u[..rows * lanes], &mut v[..rows * lanes]);
        march(self, warm, lanes, u, v, at_output);
    }

    /// Every output of every lane at output time `k` of `schedule` into
    /// `rows[o * lanes + l]`.
    fn outputs_at(
        &mut self,
        schedule: &Schedule,
        k: usize,
        observables: &[Observable],
        x: StateRows<'_>,
        out: &mut OutputState,
        rows: &mut [f64],
    ) {
        let t = schedule.grid.time(k);
        // The output stage reuses stage 0's buffers: the next substep
        // prepares them again.
        self.fill(0, t, schedule.output_side(k));
        if let Some(a) = &self.activity {
            a.restrict_to_outputs(&mut self.cfg[0]);
        }
        let r = out.response(self.sys, &self.cfg[0], self.excitation(0), x);
        evaluate_all(observables, self.sys, r, true, rows);
    }
}

impl<P: LaneSource> Staged for McSystem<'_, P> {
    fn prepare(&mut self, k: usize, t: f64, side: f64) {
        self.fill(k, t, side);
    }

    fn scratch_rows(&self) -> usize {
        self.sys.scratch_rows()
    }

    #[inline(always)]
    fn accelerations<const W: usize>(
        &self,
        k: usize,
        x: StateRows<'_>,
        scratch: &mut [f64],
        sink: &mut impl RowSink<W>,
    ) {
        let (exc, cfg) = (self.excitation(k), &self.cfg[k]);
        let rows = match self.vehicle_only {
            true => Rows::Vehicle,
            false => Rows::All,
        };
        self.sys
            .accelerations_rows::<W>(cfg, exc, x, scratch, sink, rows);
    }
}

/// Which irregularity samples a batch draws: indices `range` into the
/// sequence of seed `seed`, each a sum of `components`' cosines.
#[derive(Debug, Clone)]
pub struct SampleSet<'a> {
    pub components: &'a Components,
    pub seed: u64,
    pub range: Range<u64>,
}

/// Simulates the samples `set` and returns every output's history on the
/// schedule's output grid (`weightings` as in [`simulate_profiles`]).
pub fn simulate(
    sys: &System,
    schedule: &Schedule,
    observables: &[Observable],
    set: SampleSet<'_>,
    run_in: f64,
    weightings: &[Option<Weighting>],
) -> McHistories {
    let SampleSet {
        components,
        seed,
        range: samples,
    } = set;
    let run_in = TimeGrid::new(run_in, schedule.grid.step).end();
    let last_offset = sys
        .vehicle
        .wheelsets
        .iter()
        .map(|w| w.offset)
        .fold(0.0, f64::max);
    let (x0, x1) = (
        -sys.speed * run_in - last_offset - 1.0,
        sys.speed * schedule.grid.end() + 1.0,
    );
    let mut planner = crate::track::samples::Transforms::default();
    let ph: Vec<Vec<f64>> = samples
        .map(|s| phases(seed, s, components.omega.len()))
        .collect();
    let batch = ProfileBatch::tabulate(components, &ph, x0, x1, &mut planner);
    simulate_profiles(sys, schedule, observables, batch, run_in, weightings)
}

/// Integrates one lane per profile (from rest at `t = −run_in`, `run_in`
/// rounded down to whole output steps) and returns every output's history on
/// the schedule's output grid: the engine of [`simulate`], and of the
/// deterministic response to a measured profile. An output with a
/// weighting (`weightings[o]`, none when the slice is empty) passes through
/// its filter from rest at `t = −run_in`, so that the filter too is
/// stationary at `t = 0`.
pub fn simulate_profiles<P: LaneSource>(
    sys: &System,
    schedule: &Schedule,
    observables: &[Observable],
    profiles: P,
    run_in: f64,
    weightings: &[Option<Weighting>],
) -> McHistories {
    simulate_profiles_narrowed(
        sys,
        schedule,
        observables,
        profiles,
        run_in,
        weightings,
        true,
    )
}

/// [`simulate_profiles`], forming only the rows the train reaches
/// (`narrow`, see [`Activity`]) or every row (the same bits).
pub(crate) fn simulate_profiles_narrowed<P: LaneSource>(
    sys: &System,
    schedule: &Schedule,
    observables: &[Observable],
    profiles: P,
    run_in: f64,
    weightings: &[Option<Weighting>],
    narrow: bool,
) -> McHistories {
    let lanes = profiles.lanes();
    let n = sys.n_dofs();
    let run_in_grid = TimeGrid::new(run_in, schedule.grid.step);
    let run_in = run_in_grid.end();
    // Every wheel is behind the leading one (a validated study's vehicle,
    // `e_i ≥ 0`), so none reaches the bridge before t = 0.
    let vehicle_only = sys.speed > 0.0 && sys.vehicle.wheelsets.iter().all(|w| w.offset >= 0.0);
    let activity = if narrow {
        Activity::new(sys, observables)
    } else {
        None
    };
    let mut filters: Vec<Vec<Filter>> = (0..observables.len())
        .map(|o| match weightings.get(o).copied().flatten() {
            Some(w) => vec![Filter::new(w, schedule.grid.step); lanes],
            None => Vec::new(),
        })
        .collect();
    let weighted = filters.iter().any(|f| !f.is_empty());
    // The filters run over the run-in's outputs too, which need the whole
    // state (the bridge's rows are exact zeros before t = 0 either way).
    let mut mc = McSystem::new(sys, profiles, -run_in, vehicle_only && !weighted, activity);
    let (mut u, mut v) = (vec![0.0; n * lanes], vec![0.0; n * lanes]);
    let warm = Schedule::new(run_in_grid, schedule.substeps, &[]);
    let mut out = OutputState::default();
    let mut rows = vec![0.0; observables.len() * lanes];
    let filter_rows = |filters: &mut [Vec<Filter>], rows: &mut [f64]| {
        for (o, fs) in filters.iter_mut().enumerate() {
            for (f, x) in fs.iter_mut().zip(&mut rows[o * lanes..(o + 1) * lanes]) {
                *x = f.step(*x);
            }
        }
    };
    mc.run_in(&warm, &mut u, &mut v, |k, m, u, v| {
        // The run-in's last output time is t = 0, the window's first.
        if weighted && k + 1 < warm.grid.len() {
            let x = StateRows::all(u, v, lanes);
            m.outputs_at(&warm, k, observables, x, &mut out, &mut rows);
            filter_rows(&mut filters, &mut rows);
        }
    });
    mc.offset = 0.0;
    mc.vehicle_only = false;
    let times = schedule.grid.len();
    let mut values = vec![0.0; observables.len() * times * lanes];
    march(&mut mc, schedule, lanes, &mut u, &mut v, |k, m, u, v| {
        let x = StateRows::all(u, v, lanes);
        m.outputs_at(schedule, k, observables, x, &mut out, &mut rows);
        filter_rows(&mut filters, &mut rows);
        for o in 0..observables.len() {
            let i = (o * times + k) * lanes;
            values[i..i + lanes].copy_from_slice(&rows[o * lanes..(o + 1) * lanes]);
        }
    });
    McHistories {
        times,
        outputs: observables.len(),
        samples: lanes,
        values,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::testing::paper_system;

    /// A smooth profile per lane, different in every lane.
    struct Wave(f64);

    impl LaneProfile for Wave {
        fn eval(&self, x: f64) -> (f64, f64) {
            let k = 0.3 + 0.1 * self.0;
            (
                1e-3 * (k * x + self.0).sin(),
                1e-3 * k * (k * x + self.0).cos(),
            )
        }
    }

    #[test]
    fn the_vehicle_alone_runs_in_to_the_bits_of_the_whole_system() {
        let sys = paper_system();
        let warm = Schedule::new(TimeGrid::new(0.5, 0.001), 1, &[]);
        let lanes = 11;
        let state = |vehicle_only| {
            let profiles: Vec<_> = (0..lanes).map(|l| Wave(l as f64)).collect();
            let mut mc = McSystem::new(&sys, profiles, -warm.grid.end(), vehicle_only, None);
            let n = sys.n_dofs() * lanes;
            let (mut u, mut v) = (vec![0.0; n], vec![0.0; n]);
            mc.run_in(&warm, &mut u, &mut v, |_, _, _, _| {});
            (u, v)
        };
        let (whole, alone) = (state(false), state(true));
        let bits = |x: &[f64]| x.iter().map(|a| a.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&whole.0), bits(&alone.0));
        assert_eq!(bits(&whole.1), bits(&alone.1));
        // The vehicle moved and the bridge did not.
        let nv = sys.vehicle.n_dofs() * lanes;
        assert!(alone.0[..nv].iter().any(|&x| x.abs() > 1e-6));
        assert!(whole.0[nv..].iter().all(|&x| x.to_bits() == 0));
    }
}
