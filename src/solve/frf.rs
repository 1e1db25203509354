//! The exact time-dependent FRF (paper Eqs. 13, 36; docs/physics.md, "Physics in brief").
//!
//! For a track wave `r(x) = e^{jΩx}`, `Ω = ω/v`, the response is
//! `y(ω,t) = H(jω,t)·e^{jωt}`, the solution of the coupled equations with
//! forcing `Σ_i Ψ_i(t)(k_c + jω c_c) e^{−jω e_i/v} e^{jωt}` from the
//! stationary state on rigid track. Every frequency of a chunk is integrated
//! together: each is two real lanes (real and imaginary part) of one real
//! time-varying operator, advanced by RK4 on the crossing-aware schedule
//! ([`solve_exact`]), or stepped through the case's tabulated step maps
//! ([`exact_maps`], [`solve_exact_with`]).

use super::chunk::FrfChunk;
use super::input::{HarmonicInput, HarmonicStages, StageSource, UnitStages, initial_state};
use super::method::Method;
use super::response::OutputState;
use super::rk4::{Staged, march};
use super::schedule::Schedule;
use super::step_map::StepMaps;
use super::step_map::cost::{MapCost, StrideCost, StrideShape};
use super::step_map::tabulate::{Tabulable, tabulate};
use crate::lanes::{RowSink, StateRows};
use crate::model::observable::evaluate_all;
use crate::model::operator::Rows;
use crate::model::{Activity, Configuration, Excitation, Observable, System};

/// The exact coupled system driven by the track input of `stages`.
struct ExactFrf<'a, I> {
    sys: &'a System,
    stages: I,
}

impl<I: StageSource> Staged for ExactFrf<'_, I> {
    fn prepare(&mut self, k: usize, t: f64, side: f64) {
        self.stages.prepare(self.sys, k, t, side);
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
        let (cfg, exc) = self.stages.stage(k);
        self.sys
            .accelerations_rows::<W>(cfg, exc, x, scratch, sink, Rows::All);
    }
}

/// Solves the exact time-dependent FRF of every frequency in `freqs_hz`
/// together and returns each observable's complex amplitude `o(ω, t_n)` on
/// the output grid. Values at a support crossing are right limits.
pub fn solve_exact(
    sys: &System,
    schedule: &Schedule,
    freqs_hz: &[f64],
    observables: &[Observable],
) -> FrfChunk {
    solve_exact_narrowed(sys, schedule, freqs_hz, observables, true)
}

/// [`solve_exact`], forming only the rows the train reaches (`narrow`, see
/// [`Activity`]) or every row (the plain lane kernel, the same bits).
pub(crate) fn solve_exact_narrowed(
    sys: &System,
    schedule: &Schedule,
    freqs_hz: &[f64],
    observables: &[Observable],
    narrow: bool,
) -> FrfChunk {
    let lanes = 2 * freqs_hz.len();
    let mut out = FrfChunk::zeros(freqs_hz, schedule.grid.len(), observables.len());
    let activity = if narrow {
        Activity::new(sys, observables)
    } else {
        None
    };
    let stages = HarmonicStages::new(sys, freqs_hz).narrowed_to(activity);
    let mut exact = ExactFrf { sys, stages };
    let mut cfg = sys.new_configuration();
    let (mut u, mut v) = initial_state(sys, freqs_hz);
    let mut state = OutputState::default();
    let mut rows = vec![0.0; observables.len() * lanes];
    march(
        &mut exact,
        schedule,
        lanes,
        &mut u,
        &mut v,
        |k, ex, u, v| {
            let t = schedule.grid.time(k);
            let side = schedule.output_side(k);
            ex.sys.configure(t, side, &mut cfg);
            if let Some(a) = ex.stages.activity() {
                a.restrict_to_outputs(&mut cfg);
            }
            ex.stages.harmonic.fill(t);
            let exc = ex.stages.harmonic.excitation();
            let r = state.response(ex.sys, &cfg, exc, StateRows::all(u, v, lanes));
            evaluate_all(observables, ex.sys, r, false, &mut rows);
            for o in 0..observables.len() {
                out.store(o, k, &rows[o * lanes..(o + 1) * lanes]);
            }
        },
    );
    out
}

/// The exact system on unit inputs with its outputs: what [`exact_maps`]
/// tabulates.
struct ExactUnits<'a> {
    system: ExactFrf<'a, UnitStages>,
    observables: &'a [Observable],
    cfg: Configuration,
    state: OutputState,
}

impl<'a> Tabulable for ExactUnits<'a> {
    type System = ExactFrf<'a, UnitStages>;

    fn staged(&mut self) -> &mut Self::System {
        &mut self.system
    }

    fn dofs(&self) -> usize {
        self.system.sys.n_dofs()
    }

    fn units(&mut self) -> &mut UnitStages {
        &mut self.system.stages
    }

    fn output_rows(&self) -> usize {
        self.observables.len()
    }

    fn outputs(
        &mut self,
        t: f64,
        side: f64,
        exc: Excitation<'_>,
        x: StateRows<'_>,
        out: &mut [f64],
    ) {
        let sys = self.system.sys;
        sys.configure(t, side, &mut self.cfg);
        let r = self.state.response(sys, &self.cfg, exc, x);
        evaluate_all(self.observables, sys, r, false, out);
    }
}

/// The step maps of the exact solve of `sys` over `schedule` with outputs
/// `observables` (see [`super::step_map`]) for frequencies up to `max_hz`;
/// with `parallel`, tabulated on several threads.
pub fn exact_maps(
    sys: &System,
    schedule: &Schedule,
    observables: &[Observable],
    max_hz: f64,
    parallel: bool,
) -> StepMaps {
    let make = || ExactUnits {
        system: ExactFrf {
            sys,
            stages: UnitStages::new(sys, schedule.grid.step),
        },
        observables,
        cfg: sys.new_configuration(),
        state: OutputState::default(),
    };
    let layout = Method::Exact.map_layout();
    tabulate(sys, schedule, make, layout, max_hz, parallel)
}

/// [`solve_exact`] through the tabulated maps of [`exact_maps`] (the same
/// results to rounding and the input's interpolation at the nodes, within
/// 1e-15); every frequency at most the band's top the maps were tabulated
/// for.
pub fn solve_exact_with(
    maps: &StepMaps,
    sys: &System,
    schedule: &Schedule,
    freqs_hz: &[f64],
    observables: &[Observable],
) -> FrfChunk {
    let lanes = 2 * freqs_hz.len();
    let mut out = FrfChunk::zeros(freqs_hz, schedule.grid.len(), observables.len());
    let (u, v) = initial_state(sys, freqs_hz);
    maps.run(&HarmonicInput::new(sys, freqs_hz), &u, &v, |n, rows| {
        for o in 0..observables.len() {
            out.store(o, n, &rows[o * lanes..(o + 1) * lanes]);
        }
    });
    out
}

/// What a stride of the exact solve's maps costs. It couples `m` states
/// (the vehicles' and those of every mode a wheel touches in it): a dense
/// product of about `m(m + inputs)` multiply–adds per lane, the free modes'
/// two-state blocks, and at each output time inside the stride its output
/// rows over the state and the inputs; against about `10·n` per RK4 stage
/// for the sparse operator of `n` DOFs. Its tabulation runs `2n` unit
/// states and a piece's unit inputs.
pub(crate) struct ExactCost;

impl MapCost for ExactCost {
    fn stride_cost(&self, sys: &System, s: &StrideShape<'_>) -> StrideCost {
        let n = sys.n_dofs();
        let mut touched = vec![false; sys.bridge.n_modes()];
        for sub in s.substeps {
            for i in 0..sys.n_wheels() {
                let x = sys.wheel_position(i, sub.side());
                if let Some(span) = sys.bridge.span_at(x) {
                    let (first, len) = sys.bridge.touched(span);
                    touched[first..first + len].fill(true);
                }
            }
        }
        let coupled = touched.iter().filter(|&&t| t).count();
        let m = 2.0 * (sys.vehicle.n_dofs() + coupled) as f64;
        let dense = m * (m + s.inputs)
            + 4.0 * (touched.len() - coupled) as f64
            + s.inner * s.outputs * (m + s.inner_inputs);
        StrideCost {
            dense,
            stored: dense,
            sparse: s.stages * 10.0 * n as f64,
            tab_lanes: 2.0 * n as f64 + s.piece_inputs,
        }
    }
}
