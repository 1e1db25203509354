//! The coupled operator applied to many right-hand sides ("lanes", see
//! [`crate::lanes`]) at once: the wheel configuration at a time
//! ([`Configuration`]), the track input ([`Excitation`]) and the
//! accelerations and contact forces of a block of lanes.
//!
//! An integrator keeps a block's stage values in a small contiguous buffer
//! (stride `W`) while the state stays in the chunk's layout (stride
//! `lanes`); the block kernels read either through [`StateRows`]. Every
//! lane sees the same arithmetic in the same order whatever `W` or the
//! stride, so results do not depend on the blocking. The `*_rows` /
//! `*_block` functions are `#[inline(always)]`: an integrator compiled for
//! a wider instruction set (AVX2, AVX-512) gets them in its own code. The
//! forces are gathered per DOF (`System::accelerations_rows`); the plain
//! scatter they are tested against is in `reference.rs`.
//!
//! Nothing here allocates: a [`Configuration`] is made once per solve and
//! updated in place.

use super::system::System;
use crate::lanes::{
    BLOCK, RowSink, StateRows, StoreRows, lane_barrier, per_block, row, row_mut, scaled,
};

/// The time-dependent part of the operator: which modes each wheel touches
/// and their shapes `g_i = φ(x_i)`, slopes `g'_i = φ'(x_i)` there.
#[derive(Debug, Clone, PartialEq)]
pub struct Configuration {
    pub wheels: Vec<WheelContact>,
    /// The same contacts seen from the modes: mode `m`'s wheels and their
    /// `φ_m(x_i)`, `loads[load_start[m]..load_start[m + 1]]` in wheel order.
    loads: Vec<(usize, f64)>,
    load_start: Vec<usize>,
    /// The rows the kernels form: every one unless a solve from rest
    /// narrows them ([`super::activity::Activity::restrict`]).
    pub(crate) live: LiveRows,
}

/// The rows of the coupled system that a kernel forms in a configuration.
/// In an RK4 stage a row left out keeps its value: an exact zero of a mode
/// no wheel has loaded yet, or the frozen state of a car or mode the train
/// has left behind and that no output reads. At an output time the rows
/// left out are those no output reads. [`System::configure`] leaves them
/// as they are: a narrowed configuration is narrowed again after each
/// `configure` ([`super::activity::Activity::restrict`]); one never
/// narrowed forms every row.
#[derive(Debug, Clone, PartialEq, Default)]
pub(crate) struct LiveRows {
    /// Vehicle DOFs, ascending.
    pub vehicle_dofs: Vec<usize>,
    /// Runs of elements ([`super::elements::ElementTable`]), ascending.
    pub runs: Vec<usize>,
    /// Wheels, ascending.
    pub wheels: Vec<usize>,
    /// Bridge modes, ascending.
    pub modes: Vec<usize>,
}

/// The modes under one wheel (those of the span it is on; none off the bridge).
#[derive(Debug, Clone, PartialEq)]
pub struct WheelContact {
    /// Index (in bridge modes) of the first mode touched.
    pub first_mode: usize,
    /// Number of modes touched (0 when the wheel is on rigid track).
    pub len: usize,
    /// `φ_n(x_i)` of the touched modes.
    pub g: Vec<f64>,
    /// `φ'_n(x_i)` of the touched modes (1/m).
    pub gp: Vec<f64>,
    /// The span the wheel is on (`None` on rigid track) and `x_i` (m).
    pub span: Option<usize>,
    pub x: f64,
}

/// Which rows [`System::accelerations_rows`] forms.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Rows {
    /// Every DOF's.
    All,
    /// The vehicle's DOFs' only.
    Vehicle,
}

/// Track input at the wheels and whether the static loads act.
#[derive(Debug, Clone, Copy)]
pub struct Excitation<'a> {
    /// `r(x_i(t))` per wheel and lane (`r[i * stride + l]`), or `None` for smooth track.
    pub r: Option<&'a [f64]>,
    /// `d/dt r(x_i(t)) = v·r'(x_i)`, same layout as `r`.
    pub r_dot: Option<&'a [f64]>,
    /// Row stride of `r`, `r_dot` (the lanes of a chunk).
    pub stride: usize,
    /// Add `g_i·P_i` to the bridge (the moving static loads).
    pub static_loads: bool,
}

impl Excitation<'static> {
    /// No track input, no loads: the operator alone.
    pub const NONE: Excitation<'static> = Excitation {
        r: None,
        r_dot: None,
        stride: 0,
        static_loads: false,
    };
    /// Smooth track with the moving static loads (the mean problem, Eq. 25).
    pub const STATIC_LOADS: Excitation<'static> = Excitation {
        r: None,
        r_dot: None,
        stride: 0,
        static_loads: true,
    };
}

impl Configuration {
    /// Rebuilds the per-mode view `loads` from `wheels` (a counting sort by
    /// mode, which keeps wheel order within each mode).
    fn index_loads(&mut self) {
        self.load_start.fill(0);
        for w in &self.wheels {
            for m in w.first_mode..w.first_mode + w.len {
                self.load_start[m + 1] += 1;
            }
        }
        for m in 1..self.load_start.len() {
            self.load_start[m] += self.load_start[m - 1];
        }
        let total = *self.load_start.last().expect("one past the last mode");
        self.loads.resize(total, (0, 0.0));
        // Fill each mode's slots from its end, walking the wheels backwards:
        // afterwards `load_start[m + 1]` holds the start of mode m.
        for (i, w) in self.wheels.iter().enumerate().rev() {
            for k in (0..w.len).rev() {
                let end = &mut self.load_start[w.first_mode + k + 1];
                *end -= 1;
                self.loads[*end] = (i, w.g[k]);
            }
        }
        self.load_start.rotate_left(1);
        *self.load_start.last_mut().expect("one past the last mode") = total;
    }

    /// Mode `m`'s wheels `(i, φ_m(x_i))`, in wheel order.
    #[inline(always)]
    pub(crate) fn loads_on(&self, m: usize) -> &[(usize, f64)] {
        &self.loads[self.load_start[m]..self.load_start[m + 1]]
    }
}

impl System {
    /// A configuration sized for this system (every wheel off the bridge).
    pub fn new_configuration(&self) -> Configuration {
        let n = self.bridge.max_touched();
        Configuration {
            wheels: (0..self.n_wheels())
                .map(|_| WheelContact {
                    first_mode: 0,
                    len: 0,
                    g: vec![0.0; n],
                    gp: vec![0.0; n],
                    span: None,
                    x: 0.0,
                })
                .collect(),
            loads: Vec::with_capacity(self.n_wheels() * n),
            load_start: vec![0; self.bridge.n_modes() + 1],
            live: LiveRows {
                vehicle_dofs: (0..self.vehicle.n_dofs()).collect(),
                runs: (0..self.elements().run_groups().len()).collect(),
                wheels: (0..self.n_wheels()).collect(),
                modes: (0..self.bridge.n_modes()).collect(),
            },
        }
    }

    /// Fills `cfg` for time `t`. The span each wheel is on is decided at time
    /// `side` (the midpoint of the integration step that uses `cfg`, or just
    /// after `t` for an output): at a support crossing, each step then sees
    /// the coefficients of its own side, and outputs report the right limit
    /// (docs/physics.md, "Physics in brief").
    pub fn configure(&self, t: f64, side: f64, cfg: &mut Configuration) {
        for (i, w) in cfg.wheels.iter_mut().enumerate() {
            w.span = self.bridge.span_at(self.wheel_position(i, side));
            w.x = self.wheel_position(i, t);
            match w.span {
                Some(span) => {
                    (w.first_mode, w.len) = self.bridge.touched(span);
                    let (g, gp) = (&mut w.g[..w.len], &mut w.gp[..w.len]);
                    self.bridge.shapes_on(span, w.x, g, gp);
                }
                None => w.len = 0,
            }
        }
        cfg.index_loads();
    }

    /// Rows (of one block) of scratch space `accelerations_rows`
    /// needs: the element forces, then the contact forces.
    pub fn scratch_rows(&self) -> usize {
        self.elements().len() + self.n_wheels()
    }

    /// Accelerations of the full time-varying system on one block,
    /// `a = M⁻¹ (input − C(t) u̇ − K(t) u)`, handed to `sink.put(d, a_d)` row by
    /// row in DOF order (each row once, already scaled by `1/M_dd`), for the
    /// rows `cfg` forms ([`LiveRows`]; every row unless a solve from rest
    /// narrowed it).
    ///
    /// The forces are gathered per DOF rather than scattered per element
    /// and wheel, so each row is formed in registers and leaves once (the
    /// caller can fold it straight into its own update): first the element
    /// forces and the contact forces `F_i` of the formed wheels into `scratch`
    /// ([`Self::scratch_rows`] rows of stride `W`), then per vehicle DOF
    /// `0 − Σ b·f_e − F_i`, per mode `0 − (k q + c q̇) + Σ_i φ(x_i)(F_i +
    /// P_i)`. Per lane these are the operations of the scatter (the test
    /// reference `accelerations_block`) in the same order: the same bits.
    /// With [`Rows::Vehicle`] only the vehicle's rows are formed (and `x`
    /// needs no mode rows): the whole system while every wheel is off the
    /// bridge and the bridge is at rest (the Monte Carlo run-in), whose mode
    /// rows are then exact zeros.
    #[inline(always)]
    pub(crate) fn accelerations_rows<const W: usize>(
        &self,
        cfg: &Configuration,
        exc: Excitation<'_>,
        x: StateRows<'_>,
        scratch: &mut [f64],
        sink: &mut impl RowSink<W>,
        rows: Rows,
    ) {
        let live = &cfg.live;
        let (ef, cf) = scratch.split_at_mut(self.elements().len() * W);
        self.elements()
            .forces_of_runs_block::<W>(&live.runs, x.u, x.v, x.stride, ef);
        self.contact_rows_block::<W>(cfg, exc, x, cf, W);
        let im = self.inv_mass();
        let wheels_of = self.elements().wheels_of_dofs();
        for &d in &live.vehicle_dofs {
            let mut t = self.elements().gather_block::<W>(d, ef);
            let wheel = wheels_of[d];
            if let Some(i) = wheel {
                let f = row::<W>(cf, i, W);
                for l in 0..W {
                    t[l] -= f[l];
                }
            }
            sink.put(d, &scaled(&t, im[d]));
        }
        if rows == Rows::Vehicle {
            return;
        }
        let nv = self.vehicle.n_dofs();
        for &m in &live.modes {
            let mode = &self.bridge.modes[m];
            lane_barrier();
            let (q, qd) = (x.u_row::<W>(nv + m), x.v_row::<W>(nv + m));
            let mut t = [0.0; W];
            for l in 0..W {
                t[l] -= mode.stiffness.mul_add(q[l], mode.damping * qd[l]);
            }
            for &(i, g) in cfg.loads_on(m) {
                lane_barrier();
                let f = row::<W>(cf, i, W);
                if exc.static_loads {
                    let p = self.static_loads[i];
                    for l in 0..W {
                        t[l] = g.mul_add(f[l] + p, t[l]);
                    }
                } else {
                    for l in 0..W {
                        t[l] = g.mul_add(f[l], t[l]);
                    }
                }
            }
            sink.put(nv + m, &scaled(&t, im[nv + m]));
        }
    }

    /// The track input of every wheel, `k_c r_i + c_c ṙ_i`, on the block of
    /// lanes from `first` into row `i` of `f` (stride `W`); zero rows for
    /// smooth track.
    #[inline(always)]
    pub(crate) fn track_rows_block<const W: usize>(
        &self,
        exc: Excitation<'_>,
        first: usize,
        f: &mut [f64],
    ) {
        for i in 0..self.n_wheels() {
            lane_barrier();
            let o = row_mut::<W>(f, i, W);
            let (Some(r), Some(rd)) = (exc.r, exc.r_dot) else {
                *o = [0.0; W];
                continue;
            };
            let (kc, cc) = (self.contacts[i].stiffness, self.contacts[i].damping);
            let ri = *row::<W>(&r[first..], i, exc.stride);
            let rdi = *row::<W>(&rd[first..], i, exc.stride);
            for l in 0..W {
                o[l] = kc.mul_add(ri[l], cc * rdi[l]);
            }
        }
    }

    /// The dynamic contact force `F_i = k_c δ_i + c_c δ̇_i` of every wheel
    /// `cfg` forms ([`LiveRows::wheels`]) on one block into row `i` of `f`
    /// (stride `s_f`); the other rows are left as they are. Per wheel `i` and lane:
    /// `δ = z_w − g·q − r`, `δ̇ = ż_w − g·q̇ − v·g'·q − ṙ` (Eq. 30 with the
    /// convective term), `F = k_c δ + c_c δ̇`; the block's track input is
    /// `exc.r[i * stride + x.first ..]`.
    #[inline(always)]
    pub(crate) fn contact_rows_block<const W: usize>(
        &self,
        cfg: &Configuration,
        exc: Excitation<'_>,
        x: StateRows<'_>,
        f: &mut [f64],
        s_f: usize,
    ) {
        let speed = self.speed;
        let nv = self.vehicle.n_dofs();
        for &i in &cfg.live.wheels {
            let (w, wheel) = (&cfg.wheels[i], &self.vehicle.wheelsets[i]);
            lane_barrier();
            let (kc, cc) = (self.contacts[i].stiffness, self.contacts[i].damping);
            let mut delta = x.u_row::<W>(wheel.dof);
            let mut delta_dot = x.v_row::<W>(wheel.dof);
            for k in 0..w.len {
                lane_barrier();
                let q = nv + w.first_mode + k;
                let (g, gp) = (w.g[k], speed * w.gp[k]);
                let (uq, vq) = (x.u_row::<W>(q), x.v_row::<W>(q));
                for l in 0..W {
                    delta[l] = (-g).mul_add(uq[l], delta[l]);
                    delta_dot[l] = (-g).mul_add(vq[l], (-gp).mul_add(uq[l], delta_dot[l]));
                }
            }
            if let Some(r) = exc.r {
                let r = *row::<W>(&r[x.first..], i, exc.stride);
                for l in 0..W {
                    delta[l] -= r[l];
                }
            }
            if let Some(rd) = exc.r_dot {
                let rd = *row::<W>(&rd[x.first..], i, exc.stride);
                for l in 0..W {
                    delta_dot[l] -= rd[l];
                }
            }
            let o = row_mut::<W>(f, i, s_f);
            for l in 0..W {
                o[l] = kc.mul_add(delta[l], cc * delta_dot[l]);
            }
        }
    }

    /// The dynamic contact forces `F_i = k_c δ_i + c_c δ̇_i` of every lane
    /// of `x` ([`StateRows::all`]) into `forces[i * lanes + l]`, for the
    /// wheels `cfg` forms (see `contact_rows_block`).
    pub fn contact_forces(
        &self,
        cfg: &Configuration,
        exc: Excitation<'_>,
        x: StateRows<'_>,
        forces: &mut [f64],
    ) {
        let lanes = x.stride;
        crate::lanes::widest(
            #[inline(always)]
            || {
                per_block!(lanes, |first, W| {
                    let f = &mut forces[first..];
                    self.contact_rows_block::<W>(cfg, exc, x.block(first), f, lanes)
                })
            },
        )
    }

    /// Accelerations of the full time-varying system for every lane of `x`
    /// ([`StateRows::all`]): `a = M⁻¹ (input − C(t) u̇ − K(t) u)`; with
    /// `forces`, the dynamic contact forces at `forces[i * lanes + l]`; both
    /// for the rows `cfg` forms (the others are left as they are). The
    /// kernel of the RK4 stages (`accelerations_rows`); `scratch` is its
    /// work space, sized here once and reused by later calls. Compiled for
    /// AVX-512 or AVX2 with FMA when the CPU has them
    /// ([`crate::lanes::widest`]).
    pub fn accelerations(
        &self,
        cfg: &Configuration,
        exc: Excitation<'_>,
        x: StateRows<'_>,
        a: &mut [f64],
        mut forces: Option<&mut [f64]>,
        scratch: &mut Vec<f64>,
    ) {
        let lanes = x.stride;
        let rows = self.scratch_rows();
        scratch.resize(rows * BLOCK, 0.0);
        let ne = self.elements().len();
        crate::lanes::widest(
            #[inline(always)]
            || {
                per_block!(lanes, |first, W| {
                    let s = &mut scratch[..rows * W];
                    let mut store = StoreRows::new(&mut a[first..], lanes);
                    let block = x.block(first);
                    self.accelerations_rows::<W>(cfg, exc, block, s, &mut store, Rows::All);
                    if let Some(f) = forces.as_deref_mut() {
                        for &i in &cfg.live.wheels {
                            let fi = *row::<W>(&s[ne * W..], i, W);
                            *row_mut::<W>(&mut f[first..], i, lanes) = fi;
                        }
                    }
                })
            },
        )
    }
}
