//! The coupled operator applied to many right-hand sides at once.
//!
//! State arrays are laid out DOF-major, lane-minor: `u[d * lanes + l]` is DOF
//! `d` of lane `l`. A lane is one real right-hand side: the real or the
//! imaginary part of one frequency's complex FRF (the operator is real, so
//! the two parts never mix), or one Monte Carlo sample. Inner loops run over
//! lanes with unit stride so that they vectorise.
//!
//! The kernel works on blocks of `W` lanes (a const generic: [`BLOCK`] in
//! the hot loops, 1 for a remainder) read from strided rows — row `d` of a
//! block starting at lane `first` is `x[d * stride + first ..][..W]` — so
//! that an integrator can keep a block's stage values in a small contiguous
//! buffer (stride `W`) while the state stays in the chunk's layout (stride
//! `lanes`). Every lane sees the same arithmetic in the same order whatever
//! `W` or the stride, so results do not depend on the blocking. The
//! `*_block` / `*_rows` functions are `#[inline(always)]`: an integrator
//! compiled for a wider instruction set (AVX2, AVX-512) gets them in its
//! own code. The RK4 stages use the gathered form
//! (`System::accelerations_rows`); the scattering `*_block` functions
//! remain for the contact forces of the perturbation's outputs and as the
//! reference the gathered rows are tested against.
//!
//! Nothing here allocates: a [`Configuration`] is made once per solve and
//! updated in place.

use super::System;
use super::elements::ElementTable;

/// The time-dependent part of the operator: which modes each wheel touches
/// and their shapes `g_i = φ(x_i)`, slopes `g'_i = φ'(x_i)` there.
#[derive(Debug, Clone, PartialEq)]
pub struct Configuration {
    pub wheels: Vec<WheelContact>,
    /// The same contacts seen from the modes: mode `m`'s wheels and their
    /// `φ_m(x_i)`, `loads[load_start[m]..load_start[m + 1]]` in wheel order.
    loads: Vec<(usize, f64)>,
    load_start: Vec<usize>,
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
                })
                .collect(),
            loads: Vec::with_capacity(self.n_wheels() * n),
            load_start: vec![0; self.bridge.n_modes() + 1],
        }
    }

    /// Fills `cfg` for time `t`. The span each wheel is on is decided at time
    /// `side` (the midpoint of the integration step that uses `cfg`, or just
    /// after `t` for an output): at a support crossing, each step then sees
    /// the coefficients of its own side, and outputs report the right limit
    /// (physics contract, numerical notes).
    pub fn configure(&self, t: f64, side: f64, cfg: &mut Configuration) {
        for (i, w) in cfg.wheels.iter_mut().enumerate() {
            match self.bridge.span_at(self.wheel_position(i, side)) {
                Some(span) => {
                    (w.first_mode, w.len) = self.bridge.touched(span);
                    let x = self.wheel_position(i, t);
                    let (g, gp) = (&mut w.g[..w.len], &mut w.gp[..w.len]);
                    self.bridge.shapes_on(span, x, g, gp);
                }
                None => w.len = 0,
            }
        }
        cfg.index_loads();
    }

    /// Rows (of one block) of scratch space `accelerations_rows`
    /// needs: the element forces, then the contact forces.
    pub fn scratch_rows(&self) -> usize {
        self.elements.len() + self.n_wheels()
    }

    /// Accelerations of the full time-varying system on one block,
    /// `a = M⁻¹ (input − C(t) u̇ − K(t) u)`, handed to `sink.put(d, a_d)` row by
    /// row in DOF order (each row once, already scaled by `1/M_dd`).
    ///
    /// The forces are gathered per DOF rather than scattered per element
    /// and wheel, so each row is formed in registers and leaves once (the
    /// caller can fold it straight into its own update): first the element
    /// forces and the contact forces `F_i` of every wheel into `scratch`
    /// ([`Self::scratch_rows`] rows of stride `W`), then per vehicle DOF
    /// `0 − Σ b·f_e − F_i`, per mode `0 − (k q + c q̇) + Σ_i φ(x_i)(F_i +
    /// P_i)`. Per lane these are the operations of the scatter
    /// ([`Self::accelerations_block`]) in the same order: the same bits.
    /// With [`Rows::Vehicle`] only the vehicle's rows are formed (and `u`,
    /// `v` need no mode rows): the whole system while every wheel is off
    /// the bridge and the bridge is at rest (the Monte Carlo run-in), whose
    /// mode rows are then exact zeros.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    pub(crate) fn accelerations_rows<const W: usize>(
        &self,
        cfg: &Configuration,
        u: &[f64],
        v: &[f64],
        s_in: usize,
        exc: Excitation<'_>,
        first: usize,
        scratch: &mut [f64],
        sink: &mut impl RowSink<W>,
        rows: Rows,
    ) {
        let (ef, cf) = scratch.split_at_mut(self.elements.len() * W);
        self.elements.forces_block::<W>(u, v, s_in, ef);
        self.contact_rows_block::<W>(cfg, u, v, s_in, exc, first, cf, W);
        let im = self.inv_mass();
        for (d, &wheel) in self.elements.wheels_of_dofs().iter().enumerate() {
            let mut t = self.elements.gather_block::<W>(d, ef);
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
        for (m, mode) in self.bridge.modes.iter().enumerate() {
            lane_barrier();
            let (x, xd) = (*row::<W>(u, nv + m, s_in), *row::<W>(v, nv + m, s_in));
            let mut t = [0.0; W];
            for l in 0..W {
                t[l] -= mode.stiffness.mul_add(x[l], mode.damping * xd[l]);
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

    /// The vehicle's elements in the kernel's flat form.
    pub(crate) fn elements(&self) -> &ElementTable {
        &self.elements
    }

    /// The track input of every wheel, `k_c r_i + c_c ṙ_i`, on one block
    /// into row `i` of `f` (stride `W`); zero rows for smooth track.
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

    /// The dynamic contact force `F_i = k_c δ_i + c_c δ̇_i` of every wheel on
    /// one block into row `i` of `f` (stride `s_f`). Per wheel `i` and lane:
    /// `δ = z_w − g·q − r`, `δ̇ = ż_w − g·q̇ − v·g'·q − ṙ` (Eq. 30 with the
    /// convective term), `F = k_c δ + c_c δ̇`; the block's track input is
    /// `exc.r[i * stride + first ..]`.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    pub(crate) fn contact_rows_block<const W: usize>(
        &self,
        cfg: &Configuration,
        u: &[f64],
        v: &[f64],
        s_in: usize,
        exc: Excitation<'_>,
        first: usize,
        f: &mut [f64],
        s_f: usize,
    ) {
        let speed = self.speed;
        let nv = self.vehicle.n_dofs();
        for (i, (w, wheel)) in cfg.wheels.iter().zip(&self.vehicle.wheelsets).enumerate() {
            lane_barrier();
            let (kc, cc) = (self.contacts[i].stiffness, self.contacts[i].damping);
            let mut delta = *row::<W>(u, wheel.dof, s_in);
            let mut delta_dot = *row::<W>(v, wheel.dof, s_in);
            for k in 0..w.len {
                lane_barrier();
                let q = nv + w.first_mode + k;
                let (g, gp) = (w.g[k], speed * w.gp[k]);
                let (uq, vq) = (*row::<W>(u, q, s_in), *row::<W>(v, q, s_in));
                for l in 0..W {
                    delta[l] = (-g).mul_add(uq[l], delta[l]);
                    delta_dot[l] = (-g).mul_add(vq[l], (-gp).mul_add(uq[l], delta_dot[l]));
                }
            }
            if let Some(r) = exc.r {
                let r = *row::<W>(&r[first..], i, exc.stride);
                for l in 0..W {
                    delta[l] -= r[l];
                }
            }
            if let Some(rd) = exc.r_dot {
                let rd = *row::<W>(&rd[first..], i, exc.stride);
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

    /// `out −= C_0 u̇ + K_0 u` on one block: suspension elements and the
    /// bridge's modal dampers and springs (the time-invariant part). Each
    /// element's force `k·Bu + c·Bu̇` (the element table's, as in the
    /// gathered rows) is scattered back with `−Bᵀ` element by element: the
    /// reference the gathered rows are tested against.
    #[cfg(test)]
    #[inline(always)]
    pub(crate) fn internal_forces_block<const W: usize>(
        &self,
        u: &[f64],
        v: &[f64],
        s_in: usize,
        out: &mut [f64],
        s_out: usize,
    ) {
        let mut f = vec![0.0; self.elements.len() * W];
        self.elements.forces_block::<W>(u, v, s_in, &mut f);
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
            let (x, xd) = (*row::<W>(u, nv + m, s_in), *row::<W>(v, nv + m, s_in));
            let o = row_mut::<W>(out, nv + m, s_out);
            let mut t = *o;
            for l in 0..W {
                t[l] -= mode.stiffness.mul_add(x[l], mode.damping * xd[l]);
            }
            *o = t;
        }
    }

    /// Adds the wheel–rail contact forces on one block by scattering: the
    /// wheel gets `−F`, each touched mode `g_n·(F + P_i)` (with `P_i` only
    /// when `exc.static_loads`), `F` from [`Self::contact_rows_block`]; with
    /// `forces`, `F` is also stored in its row `i`. The reference the
    /// gathered rows are tested against.
    #[cfg(test)]
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn contact_forces_block<const W: usize>(
        &self,
        cfg: &Configuration,
        u: &[f64],
        v: &[f64],
        s_in: usize,
        exc: Excitation<'_>,
        first: usize,
        out: &mut [f64],
        s_out: usize,
        mut forces: Option<(&mut [f64], usize)>,
    ) {
        let nv = self.vehicle.n_dofs();
        let mut f = vec![0.0; self.n_wheels() * W];
        self.contact_rows_block::<W>(cfg, u, v, s_in, exc, first, &mut f, W);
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

    /// `a[d] *= 1/M_dd` on one block: generalised forces into accelerations
    /// (the scattering reference).
    #[cfg(test)]
    #[inline(always)]
    pub(crate) fn inverse_mass_block<const W: usize>(&self, a: &mut [f64], s: usize) {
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
    /// `a = M⁻¹ (input − C(t) u̇ − K(t) u)`, by scattering each element's and
    /// wheel's forces: the reference [`Self::accelerations_rows`] is tested
    /// against bit for bit.
    #[cfg(test)]
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    pub(crate) fn accelerations_block<const W: usize>(
        &self,
        cfg: &Configuration,
        u: &[f64],
        v: &[f64],
        s_in: usize,
        exc: Excitation<'_>,
        first: usize,
        a: &mut [f64],
        s_out: usize,
        forces: Option<(&mut [f64], usize)>,
    ) {
        for d in 0..self.n_dofs() {
            lane_barrier();
            *row_mut::<W>(a, d, s_out) = [0.0; W];
        }
        self.internal_forces_block::<W>(u, v, s_in, a, s_out);
        self.contact_forces_block::<W>(cfg, u, v, s_in, exc, first, a, s_out, forces);
        self.inverse_mass_block::<W>(a, s_out);
    }

    /// The dynamic contact forces `F_i = k_c δ_i + c_c δ̇_i` of every lane
    /// into `forces[i * lanes + l]` (see `contact_rows_block`).
    pub fn contact_forces(
        &self,
        cfg: &Configuration,
        u: &[f64],
        v: &[f64],
        exc: Excitation<'_>,
        lanes: usize,
        forces: &mut [f64],
    ) {
        crate::simd::widest(
            #[inline(always)]
            || {
                per_block!(lanes, |first, W| {
                    let (u, v, f) = (&u[first..], &v[first..], &mut forces[first..]);
                    self.contact_rows_block::<W>(cfg, u, v, lanes, exc, first, f, lanes)
                })
            },
        )
    }

    /// Accelerations of the full time-varying system for every lane:
    /// `a = M⁻¹ (input − C(t) u̇ − K(t) u)`; with `forces`, the dynamic
    /// contact forces at `forces[i * lanes + l]`. The kernel of the RK4
    /// stages (`accelerations_rows`); `scratch` is its work space,
    /// sized here once and reused by later calls. Compiled for AVX-512 or
    /// AVX2 with FMA when the CPU has them ([`crate::simd::widest`]).
    #[allow(clippy::too_many_arguments)]
    pub fn accelerations(
        &self,
        cfg: &Configuration,
        u: &[f64],
        v: &[f64],
        exc: Excitation<'_>,
        lanes: usize,
        a: &mut [f64],
        mut forces: Option<&mut [f64]>,
        scratch: &mut Vec<f64>,
    ) {
        let rows = self.scratch_rows();
        scratch.resize(rows * BLOCK, 0.0);
        let ne = self.elements.len();
        crate::simd::widest(
            #[inline(always)]
            || {
                per_block!(lanes, |first, W| {
                    let (u, v) = (&u[first..], &v[first..]);
                    let s = &mut scratch[..rows * W];
                    let mut store = StoreRows::new(&mut a[first..], lanes);
                    self.accelerations_rows::<W>(
                        cfg,
                        u,
                        v,
                        lanes,
                        exc,
                        first,
                        s,
                        &mut store,
                        Rows::All,
                    );
                    if let Some(f) = forces.as_deref_mut() {
                        for i in 0..self.n_wheels() {
                            let fi = *row::<W>(&s[ne * W..], i, W);
                            *row_mut::<W>(&mut f[first..], i, lanes) = fi;
                        }
                    }
                })
            },
        )
    }
}

/// `t·s` lane by lane (a row of generalised forces into accelerations).
#[inline(always)]
pub(crate) fn scaled<const W: usize>(t: &[f64; W], s: f64) -> [f64; W] {
    let mut r = [0.0; W];
    for l in 0..W {
        r[l] = t[l] * s;
    }
    r
}

/// Takes the rows of a block's accelerations as they are formed.
pub trait RowSink<const W: usize> {
    /// Row `d` (DOF `d`'s `W` lanes).
    fn put(&mut self, d: usize, a: &[f64; W]);
}

/// A [`RowSink`] that stores rows into a strided lane array.
pub(crate) struct StoreRows<'a> {
    out: &'a mut [f64],
    stride: usize,
}

impl<'a> StoreRows<'a> {
    /// Row `d` goes to `out[d * stride..][..W]`.
    pub fn new(out: &'a mut [f64], stride: usize) -> Self {
        StoreRows { out, stride }
    }
}

impl<const W: usize> RowSink<W> for StoreRows<'_> {
    #[inline(always)]
    fn put(&mut self, d: usize, a: &[f64; W]) {
        *row_mut::<W>(self.out, d, self.stride) = *a;
    }
}

/// Lanes per block in the hot loops: two AVX-512 registers of `f64`, four
/// AVX2 ones. With rows gathered in registers the kernel is bound by its
/// per-row bookkeeping (indices, bounds, loop control), which a wider row
/// shares among more lanes: 16 measured 10 % faster than 8 on the exact
/// solve and 20 % on the perturbation series; 32 spills.
pub const BLOCK: usize = 16;

/// Lanes per block of a kernel that holds only a few rows in registers
/// (the step maps' product) on a CPU with AVX-512: four registers a row.
pub const WIDE_BLOCK: usize = 2 * BLOCK;

/// Runs `body` for every block of [`blocks`]`(lanes, wide)` with `first`
/// its first lane and `W` a const of its width (so `body` can call a
/// `::<W>` kernel); without `wide:`, blocks of [`BLOCK`] and single lanes
/// only (the kernels are not instantiated at [`WIDE_BLOCK`]).
macro_rules! per_block {
    ($lanes:expr, |$first:ident, $w:ident| $body:expr) => {
        for ($first, width) in $crate::model::operator::blocks($lanes, false) {
            if width == $crate::model::operator::BLOCK {
                const $w: usize = $crate::model::operator::BLOCK;
                $body;
            } else {
                const $w: usize = 1;
                $body;
            }
        }
    };
    ($lanes:expr, wide: $wide:expr, |$first:ident, $w:ident| $body:expr) => {
        for ($first, width) in $crate::model::operator::blocks($lanes, $wide) {
            if width == $crate::model::operator::WIDE_BLOCK {
                const $w: usize = $crate::model::operator::WIDE_BLOCK;
                $body;
            } else if width == $crate::model::operator::BLOCK {
                const $w: usize = $crate::model::operator::BLOCK;
                $body;
            } else {
                const $w: usize = 1;
                $body;
            }
        }
    };
}
pub(crate) use per_block;

/// `(first lane, width)` of the blocks covering `lanes`: with `wide`, full
/// blocks of [`WIDE_BLOCK`] first; then full blocks of [`BLOCK`], then
/// single lanes.
pub fn blocks(lanes: usize, wide: bool) -> impl Iterator<Item = (usize, usize)> {
    let wide_end = if wide {
        lanes / WIDE_BLOCK * WIDE_BLOCK
    } else {
        0
    };
    let full = wide_end + (lanes - wide_end) / BLOCK * BLOCK;
    (0..wide_end)
        .step_by(WIDE_BLOCK)
        .map(|f| (f, WIDE_BLOCK))
        .chain((wide_end..full).step_by(BLOCK).map(|f| (f, BLOCK)))
        .chain((full..lanes).map(|f| (f, 1)))
}

/// Marks a loop over rows as not to be vectorised across its iterations.
///
/// Each iteration works on one row of `W` lanes, which the compiler packs
/// into vector registers (SLP). Left alone, LLVM's loop vectoriser instead
/// vectorises the loop over rows, with gathers and scatters across rows,
/// before the lanes get a chance: measured 1.7× slower on the paper case.
/// An empty `asm!` (no memory, no flags) is opaque to the loop vectoriser
/// and costs nothing.
#[inline(always)]
pub(crate) fn lane_barrier() {
    #[cfg(any(target_arch = "x86_64", target_arch = "aarch64"))]
    // SAFETY: an empty instruction sequence touching no memory, stack or flags.
    unsafe {
        std::arch::asm!("", options(nomem, nostack, preserves_flags));
    }
}

/// Lanes `0..W` of row `d` of a strided lane array.
#[inline(always)]
pub(crate) fn row<const W: usize>(x: &[f64], d: usize, stride: usize) -> &[f64; W] {
    let i = d * stride;
    x[i..i + W].try_into().expect("a row holds W lanes")
}

/// Mutable [`row`].
#[inline(always)]
pub(crate) fn row_mut<const W: usize>(x: &mut [f64], d: usize, stride: usize) -> &mut [f64; W] {
    let i = d * stride;
    (&mut x[i..i + W]).try_into().expect("a row holds W lanes")
}
