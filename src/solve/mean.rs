//! The mean response (paper Eq. 25): the coupled system driven by the moving
//! static wheel loads `P_i` on smooth track, from rest.

use super::march;
use super::rk4::Staged;
use super::schedule::Schedule;
use crate::model::operator::{RowSink, Rows};
use crate::model::{Configuration, Excitation, Observable, System};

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
}

impl Staged for MeanSystem<'_> {
    fn prepare(&mut self, k: usize, t: f64, side: f64) {
        self.sys.configure(t, side, &mut self.cfg[k]);
    }

    fn scratch_rows(&self) -> usize {
        self.sys.scratch_rows()
    }

    #[inline(always)]
    fn accelerations<const W: usize>(
        &self,
        k: usize,
        first: usize,
        u: &[f64],
        v: &[f64],
        s_in: usize,
        scratch: &mut [f64],
        sink: &mut impl RowSink<W>,
    ) {
        let exc = Excitation::STATIC_LOADS;
        self.sys.accelerations_rows::<W>(
            &self.cfg[k],
            u,
            v,
            s_in,
            exc,
            first,
            scratch,
            sink,
            Rows::All,
        );
    }
}

/// Integrates the mean problem with zero initial state and evaluates the
/// observables on the output grid (right limits at support crossings).
pub fn solve_mean(sys: &System, schedule: &Schedule, observables: &[Observable]) -> MeanResponse {
    let n = sys.n_dofs();
    let times = schedule.grid.len();
    let mut values = vec![0.0; observables.len() * times];
    let mut ms = MeanSystem {
        sys,
        cfg: std::array::from_fn(|_| sys.new_configuration()),
    };
    let mut cfg = sys.new_configuration();
    let (mut u, mut v) = (vec![0.0; n], vec![0.0; n]);
    let mut a = vec![0.0; n];
    let mut forces = vec![0.0; sys.n_wheels()];
    let mut kernel_scratch = Vec::new();
    let mut one = [0.0];
    march(&mut ms, schedule, 1, &mut u, &mut v, |k, m, u, v| {
        let t = schedule.grid.time(k);
        m.sys.configure(t, schedule.output_side(k), &mut cfg);
        m.sys.accelerations(
            &cfg,
            u,
            v,
            Excitation::STATIC_LOADS,
            1,
            &mut a,
            Some(&mut forces),
            &mut kernel_scratch,
        );
        for (o, obs) in observables.iter().enumerate() {
            obs.evaluate(m.sys, u, v, &a, &forces, 1, true, &mut one);
            values[o * times + k] = one[0];
        }
    });
    MeanResponse {
        times,
        outputs: observables.len(),
        values,
    }
}
