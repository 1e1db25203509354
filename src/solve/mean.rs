//! The mean response (paper Eq. 25): the coupled system driven by the moving
//! static wheel loads `P_i` on smooth track, from rest.

use super::response::OutputState;
use super::rk4::{Staged, march};
use super::schedule::Schedule;
use crate::lanes::{RowSink, StateRows};
use crate::model::observable::evaluate_all;
use crate::model::operator::Rows;
use crate::model::{Activity, Configuration, Excitation, Observable, System};

/// `μ_o(t_n)` of each observable, `values[o * times + n]`; contact forces
/// include `P_i`.
#[derive(Debug, Clone, PartialEq)]
pub struct MeanResponse {
    pub times: usize,
    pub outputs: usize,
    pub values: Vec<f64>,
}

impl MeanResponse {
    pub fn value(&self, output: usize, n: usize) -> f64 {
        self.values[output * self.times + n]
    }

    pub fn series(&self, output: usize) -> &[f64] {
        &self.values[output * self.times..(output + 1) * self.times]
    }
}

struct MeanSystem<'a> {
    sys: &'a System,
    cfg: [Configuration; 3],
    activity: Option<Activity>,
}

impl Staged for MeanSystem<'_> {
    fn prepare(&mut self, k: usize, t: f64, side: f64) {
        self.sys.configure(t, side, &mut self.cfg[k]);
        if let Some(a) = &self.activity {
            a.restrict(self.sys, side, &mut self.cfg[k]);
        }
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
        let exc = Excitation::STATIC_LOADS;
        self.sys
            .accelerations_rows::<W>(&self.cfg[k], exc, x, scratch, sink, Rows::All);
    }
}

/// Integrates the mean problem with zero initial state and evaluates the
/// observables on the output grid (right limits at support crossings).
pub fn solve_mean(sys: &System, schedule: &Schedule, observables: &[Observable]) -> MeanResponse {
    solve_mean_narrowed(sys, schedule, observables, true)
}

/// [`solve_mean`], forming only the rows the train reaches (`narrow`, see
/// [`Activity`]) or every row (the plain lane kernel, the same bits).
pub(crate) fn solve_mean_narrowed(
    sys: &System,
    schedule: &Schedule,
    observables: &[Observable],
    narrow: bool,
) -> MeanResponse {
    let n = sys.n_dofs();
    let times = schedule.grid.len();
    let mut values = vec![0.0; observables.len() * times];
    let mut ms = MeanSystem {
        sys,
        cfg: std::array::from_fn(|_| sys.new_configuration()),
        activity: if narrow {
            Activity::new(sys, observables)
        } else {
            None
        },
    };
    let mut cfg = sys.new_configuration();
    let (mut u, mut v) = (vec![0.0; n], vec![0.0; n]);
    let mut out = OutputState::default();
    let mut rows = vec![0.0; observables.len()];
    march(&mut ms, schedule, 1, &mut u, &mut v, |k, m, u, v| {
        let t = schedule.grid.time(k);
        let side = schedule.output_side(k);
        m.sys.configure(t, side, &mut cfg);
        if let Some(a) = &m.activity {
            a.restrict_to_outputs(&mut cfg);
        }
        let x = StateRows::all(u, v, 1);
        let r = out.response(m.sys, &cfg, Excitation::STATIC_LOADS, x);
        evaluate_all(observables, m.sys, r, true, &mut rows);
        for (o, &value) in rows.iter().enumerate() {
            values[o * times + k] = value;
        }
    });
    MeanResponse {
        times,
        outputs: observables.len(),
        values,
    }
}
