//! Plain scattering versions of the operator's block kernels, used only by
//! tests: each element's and wheel's force is scattered onto the DOFs it
//! acts on, element by element, which is the obvious reading of the
//! equations. The gathered rows of `operator.rs` must give their bits.

use super::operator::{Configuration, Excitation};
use super::system::System;
use crate::lanes::{StateRows, lane_barrier, row, row_mut};

impl System {
    /// `out −= C_0 u̇ + K_0 u` on one block: suspension elements and the
    /// bridge's modal dampers and springs (the time-invariant part). Each
    /// element's force `k·Bu + c·Bu̇` (the element table's, as in the
    /// gathered rows) is scattered back with `−Bᵀ` element by element.
    fn internal_forces_block<const W: usize>(
        &self,
        x: StateRows<'_>,
        out: &mut [f64],
        s_out: usize,
    ) {
        let mut f = vec![0.0; self.elements().len() * W];
        self.elements()
            .forces_block::<W>(x.u, x.v, x.stride, &mut f);
        for (e, el) in self.vehicle.elements.iter().enumerate() {
            let fe = *row::<W>(&f, e, W);
            for &(d, b) in &el.terms {
                lane_barrier();
                let o = row_mut::<W>(out, d, s_out);
                let mut t = *o;
                for l in 0..W {
                    t[l] = (-b).mul_add(fe[l], t[l]);
                }
                *o = t;
            }
        }
        let nv = self.vehicle.n_dofs();
        for (m, mode) in self.bridge.modes.iter().enumerate() {
            lane_barrier();
            let (q, qd) = (x.u_row::<W>(nv + m), x.v_row::<W>(nv + m));
            let o = row_mut::<W>(out, nv + m, s_out);
            let mut t = *o;
            for l in 0..W {
                t[l] -= mode.stiffness.mul_add(q[l], mode.damping * qd[l]);
            }
            *o = t;
        }
    }

    /// Adds the wheel–rail contact forces on one block by scattering: the
    /// wheel gets `−F`, each touched mode `g_n·(F + P_i)` (with `P_i` only
    /// when `exc.static_loads`), `F` from `contact_rows_block`; with
    /// `forces`, `F` is also stored in its row `i`.
    fn contact_forces_block<const W: usize>(
        &self,
        cfg: &Configuration,
        exc: Excitation<'_>,
        x: StateRows<'_>,
        (out, s_out): (&mut [f64], usize),
        mut forces: Option<(&mut [f64], usize)>,
    ) {
        let nv = self.vehicle.n_dofs();
        let mut f = vec![0.0; self.n_wheels() * W];
        self.contact_rows_block::<W>(cfg, exc, x, &mut f, W);
        for (i, (w, wheel)) in cfg.wheels.iter().zip(&self.vehicle.wheelsets).enumerate() {
            let fi = *row::<W>(&f, i, W);
            let o = row_mut::<W>(out, wheel.dof, s_out);
            for l in 0..W {
                o[l] -= fi[l];
            }
            if let Some((fs, s_f)) = forces.as_mut() {
                *row_mut::<W>(fs, i, *s_f) = fi;
            }
            let p = if exc.static_loads {
                self.static_loads[i]
            } else {
                0.0
            };
            for k in 0..w.len {
                let g = w.g[k];
                let o = row_mut::<W>(out, nv + w.first_mode + k, s_out);
                for l in 0..W {
                    o[l] = g.mul_add(fi[l] + p, o[l]);
                }
            }
        }
    }

    /// `a[d] *= 1/M_dd` on one block: generalised forces into accelerations.
    fn inverse_mass_block<const W: usize>(&self, a: &mut [f64], s: usize) {
        for (d, &im) in self.inv_mass().iter().enumerate() {
            lane_barrier();
            let x = row_mut::<W>(a, d, s);
            let mut t = *x;
            for y in t.iter_mut() {
                *y *= im;
            }
            *x = t;
        }
    }

    /// Accelerations of the full time-varying system on one block:
    /// `a = M⁻¹ (input − C(t) u̇ − K(t) u)` into rows of stride `s_out` of
    /// `a`, by scattering each element's and wheel's forces; with `forces`,
    /// the contact forces too: what `accelerations_rows` must give bit for
    /// bit.
    pub(crate) fn accelerations_block<const W: usize>(
        &self,
        cfg: &Configuration,
        exc: Excitation<'_>,
        x: StateRows<'_>,
        (a, s_out): (&mut [f64], usize),
        forces: Option<(&mut [f64], usize)>,
    ) {
        for d in 0..self.n_dofs() {
            lane_barrier();
            *row_mut::<W>(a, d, s_out) = [0.0; W];
        }
        self.internal_forces_block::<W>(x, a, s_out);
        self.contact_forces_block::<W>(cfg, exc, x, (&mut *a, s_out), forces);
        self.inverse_mass_block::<W>(a, s_out);
    }
}
