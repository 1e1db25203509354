//! The work space of an output evaluation: every lane's accelerations and
//! contact forces at an output time, in buffers kept from one output time
//! to the next.

use crate::lanes::{StateRows, zeroed};
use crate::model::{Configuration, Excitation, Response, System};

#[derive(Debug, Clone, Default)]
pub(crate) struct OutputState {
    a: Vec<f64>,
    forces: Vec<f64>,
    scratch: Vec<f64>,
}

impl OutputState {
    /// The response of every lane of `x` ([`StateRows::all`]) in
    /// configuration `cfg` under the track input and loads `exc`.
    pub fn response<'a>(
        &'a mut self,
        sys: &System,
        cfg: &'a Configuration,
        exc: Excitation<'_>,
        x: StateRows<'a>,
    ) -> Response<'a> {
        let lanes = x.stride;
        let a = zeroed(&mut self.a, sys.n_dofs() * lanes);
        let forces = zeroed(&mut self.forces, sys.n_wheels() * lanes);
        sys.accelerations(cfg, exc, x, a, Some(&mut *forces), &mut self.scratch);
        Response {
            u: x.u,
            v: x.v,
            a,
            forces,
            lanes,
            cfg,
        }
    }
}
