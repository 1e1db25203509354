//! Classical fourth-order Runge–Kutta for `ü = a(t, u, u̇)` over many lanes.
//!
//! RK4 is explicit, so one real operator evaluation per stage serves every
//! lane (frequency or sample) at once; with support crossings on the grid
//! ([`super::schedule`]) it is fourth-order accurate. Its stability limit
//! (`|λ|h ≲ 2.8`) is far above the accuracy limit the step rule uses.

use super::schedule::{Schedule, Substep};
use crate::lanes::{BLOCK, Lines, RowSink, StateRows, per_block, row, row_mut};

/// A second-order system `ü = a(t, u, u̇)` over many lanes, evaluated in
/// stages: per substep the integrator first readies the three stage times
/// for every lane (`prepare`), then asks for accelerations block by block.
/// `side` is the time that decides the span under each wheel (the step's
/// midpoint).
pub trait Staged {
    /// Readies stage `k` for every lane: `k = 0` at `t`, `1` at `t + h/2`
    /// (both midpoint stages), `2` at `t + h`. Called in that order.
    fn prepare(&mut self, k: usize, t: f64, side: f64);

    /// Rows (of stride `W`) of scratch space that [`Self::accelerations`] may use.
    fn scratch_rows(&self) -> usize {
        0
    }

    /// Accelerations of the block of `W` lanes `x` at prepared stage `k`
    /// (its rows of the stage's `u`, `v`); row `d` of the result goes to
    /// `sink.put(d, a_d)`, at most once per DOF (so the integrator can fold
    /// it into its stage update at once); a row not put keeps its state
    /// over the substep, and its stage values are not to be read. `scratch` has [`Self::scratch_rows`]
    /// rows of stride `W`. Implementations should be `#[inline(always)]` so
    /// that they are compiled into the integrator's vectorised code.
    fn accelerations<const W: usize>(
        &self,
        k: usize,
        x: StateRows<'_>,
        scratch: &mut [f64],
        sink: &mut impl RowSink<W>,
    );
}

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

/// One block's stage buffers (sized once for the widest block, reused).
/// The stage values ping-pong between `(ut, vt)` and `(ut2, vt2)`: a stage
/// reads one pair while its accelerations, row by row, write the next.
#[derive(Debug, Clone)]
pub struct Rk4 {
    n: usize,
    ut: Lines,
    vt: Lines,
    ut2: Lines,
    vt2: Lines,
    su: Lines,
    sv: Lines,
    scratch: Lines,
}

impl Rk4 {
    /// For a system of `n` DOFs whose accelerations need `scratch_rows`
    /// rows of scratch ([`Staged::scratch_rows`]).
    pub fn new(n: usize, scratch_rows: usize) -> Self {
        let len = n * BLOCK;
        Rk4 {
            n,
            ut: Lines::zeros(len),
            vt: Lines::zeros(len),
            ut2: Lines::zeros(len),
            vt2: Lines::zeros(len),
            su: Lines::zeros(len),
            sv: Lines::zeros(len),
            scratch: Lines::zeros(scratch_rows * BLOCK),
        }
    }

    /// Advances `(u, v)` (`lanes` lanes, rows `u[d * lanes + l]`) over one
    /// substep of classical RK4. A block's four stages run back to back in
    /// buffers that stay in L1; the per-lane arithmetic is the textbook one
    /// in a fixed order, so the result does not depend on the blocking or on
    /// the instruction set the blocks are compiled for.
    pub fn step<S: Staged>(
        &mut self,
        sys: &mut S,
        s: Substep,
        lanes: usize,
        u: &mut [f64],
        v: &mut [f64],
    ) {
        self.step_first(sys, s, lanes, lanes, u, v);
    }

    /// [`Self::step`] of the first `active` lanes only, of rows with stride
    /// `lanes`: the others are left as they are, which is their value when
    /// they are at rest and unforced over the substep. Each lane's
    /// arithmetic is its own, so the active lanes get the same bits.
    pub(crate) fn step_first<S: Staged>(
        &mut self,
        sys: &mut S,
        s: Substep,
        active: usize,
        lanes: usize,
        u: &mut [f64],
        v: &mut [f64],
    ) {
        let (t, h) = (s.t, s.h);
        let side = s.side();
        sys.prepare(0, t, side);
        sys.prepare(1, t + 0.5 * h, side);
        sys.prepare(2, t + h, side);
        let active = active.min(lanes);
        self.advance(
            &*sys,
            h,
            Lanes {
                active,
                lanes,
                u,
                v,
            },
        );
    }

    /// [`Self::advance_blocks`] compiled for the widest instruction set the
    /// CPU has ([`crate::lanes::widest`]; the same bits on every path).
    fn advance<S: Staged>(&mut self, sys: &S, h: f64, x: Lanes<'_>) {
        crate::lanes::widest(
            #[inline(always)]
            || self.advance_blocks(sys, h, x),
        )
    }

    #[inline(always)]
    fn advance_blocks<S: Staged>(&mut self, sys: &S, h: f64, x: Lanes<'_>) {
        let Lanes {
            active,
            lanes,
            u,
            v,
        } = x;
        per_block!(active, |first, W| self
            .block::<S, W>(sys, first, h, lanes, u, v));
    }

    /// The four stages of one block of `W` lanes from lane `first`: the
    /// block's state is copied into contiguous buffers (rows of stride `W`),
    /// and each stage's accelerations go row by row straight into the
    /// textbook stage update (`k_i` sums in `su`, `sv`; the next stage's
    /// arguments), per lane in a fixed order.
    #[inline(always)]
    fn block<S: Staged, const W: usize>(
        &mut self,
        sys: &S,
        first: usize,
        h: f64,
        lanes: usize,
        u: &mut [f64],
        v: &mut [f64],
    ) {
        let m = self.n * W;
        let half = 0.5 * h;
        let Rk4 {
            ut,
            vt,
            ut2,
            vt2,
            su,
            sv,
            scratch,
            ..
        } = self;
        let (ut, vt, ut2, vt2, su, sv) = (
            &mut ut[..m],
            &mut vt[..m],
            &mut ut2[..m],
            &mut vt2[..m],
            &mut su[..m],
            &mut sv[..m],
        );
        let scratch = &mut scratch[..sys.scratch_rows() * W];
        let (u, v) = (&mut u[first..], &mut v[first..]);
        let mut start = Start {
            x: u,
            xd: v,
            stride: lanes,
            s: su,
            sd: sv,
            y: ut,
            yd: vt,
            half,
        };
        let x = StateRows {
            u,
            v,
            stride: lanes,
            first,
        };
        sys.accelerations::<W>(0, x, scratch, &mut start);
        let (mut cur, mut next) = ((ut, vt), (ut2, vt2));
        for step in [half, h] {
            let mut mid = Middle {
                x: u,
                xd: v,
                stride: lanes,
                vs: cur.1,
                s: su,
                sd: sv,
                y: next.0,
                yd: next.1,
                step,
            };
            let x = StateRows {
                u: cur.0,
                v: cur.1,
                stride: W,
                first,
            };
            sys.accelerations::<W>(1, x, scratch, &mut mid);
            std::mem::swap(&mut cur, &mut next);
        }
        let mut finish = Finish {
            vs: cur.1,
            s: su,
            sd: sv,
            x: u,
            xd: v,
            stride: lanes,
            sixth: h / 6.0,
        };
        let x = StateRows {
            u: cur.0,
            v: cur.1,
            stride: W,
            first,
        };
        sys.accelerations::<W>(2, x, scratch, &mut finish);
    }
}

/// The state a substep advances: its first `active` lanes of rows `u[d *
/// lanes + l]`, `v[d * lanes + l]`.
struct Lanes<'a> {
    active: usize,
    lanes: usize,
    u: &'a mut [f64],
    v: &'a mut [f64],
}

/// Stage 1's update: `k_1 = (v, a)` starts the sums, the argument of
/// stage 2 is `(u + h/2·v, v + h/2·a)`.
struct Start<'a> {
    /// The state at the step's start (rows of stride `stride`).
    x: &'a [f64],
    xd: &'a [f64],
    stride: usize,
    s: &'a mut [f64],
    sd: &'a mut [f64],
    y: &'a mut [f64],
    yd: &'a mut [f64],
    half: f64,
}

impl<const W: usize> RowSink<W> for Start<'_> {
    #[inline(always)]
    fn put(&mut self, d: usize, a: &[f64; W]) {
        let (a, x, xd) = (
            *a,
            *row::<W>(self.x, d, self.stride),
            *row::<W>(self.xd, d, self.stride),
        );
        let (mut y, mut yd) = ([0.0; W], [0.0; W]);
        for l in 0..W {
            y[l] = self.half.mul_add(xd[l], x[l]);
            yd[l] = self.half.mul_add(a[l], xd[l]);
        }
        *row_mut::<W>(self.s, d, W) = xd;
        *row_mut::<W>(self.sd, d, W) = a;
        *row_mut::<W>(self.y, d, W) = y;
        *row_mut::<W>(self.yd, d, W) = yd;
    }
}

/// Stages 2 and 3: `k_i = (vs, a)` enters the sums twice, the next argument
/// is `(u + step·vs, v + step·a)`.
struct Middle<'a> {
    x: &'a [f64],
    xd: &'a [f64],
    stride: usize,
    /// This stage's argument velocity.
    vs: &'a [f64],
    s: &'a mut [f64],
    sd: &'a mut [f64],
    y: &'a mut [f64],
    yd: &'a mut [f64],
    step: f64,
}

impl<const W: usize> RowSink<W> for Middle<'_> {
    #[inline(always)]
    fn put(&mut self, d: usize, a: &[f64; W]) {
        let (a, x, xd) = (
            *a,
            *row::<W>(self.x, d, self.stride),
            *row::<W>(self.xd, d, self.stride),
        );
        let vs = *row::<W>(self.vs, d, W);
        let (mut s, mut sd) = (*row::<W>(self.s, d, W), *row::<W>(self.sd, d, W));
        let (mut y, mut yd) = ([0.0; W], [0.0; W]);
        for l in 0..W {
            s[l] += 2.0 * vs[l];
            sd[l] += 2.0 * a[l];
            y[l] = self.step.mul_add(vs[l], x[l]);
            yd[l] = self.step.mul_add(a[l], xd[l]);
        }
        *row_mut::<W>(self.s, d, W) = s;
        *row_mut::<W>(self.sd, d, W) = sd;
        *row_mut::<W>(self.y, d, W) = y;
        *row_mut::<W>(self.yd, d, W) = yd;
    }
}

/// Stage 4: `u += h/6·(s + vs)`, `v += h/6·(sd + a)`.
struct Finish<'a> {
    vs: &'a [f64],
    s: &'a [f64],
    sd: &'a [f64],
    /// The state, advanced in place (rows of stride `stride`).
    x: &'a mut [f64],
    xd: &'a mut [f64],
    stride: usize,
    sixth: f64,
}

impl<const W: usize> RowSink<W> for Finish<'_> {
    #[inline(always)]
    fn put(&mut self, d: usize, a: &[f64; W]) {
        let (a, vs) = (*a, *row::<W>(self.vs, d, W));
        let (s, sd) = (*row::<W>(self.s, d, W), *row::<W>(self.sd, d, W));
        let (mut x, mut xd) = (
            *row::<W>(self.x, d, self.stride),
            *row::<W>(self.xd, d, self.stride),
        );
        for l in 0..W {
            x[l] = self.sixth.mul_add(s[l] + vs[l], x[l]);
            xd[l] = self.sixth.mul_add(sd[l] + a[l], xd[l]);
        }
        *row_mut::<W>(self.x, d, self.stride) = x;
        *row_mut::<W>(self.xd, d, self.stride) = xd;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Oscillators `ü = −ω² u − ζω u̇`, one natural frequency per lane.
    struct Damped {
        omega: Vec<f64>,
        zeta: f64,
    }

    impl Staged for Damped {
        fn prepare(&mut self, _k: usize, _t: f64, _side: f64) {}

        fn accelerations<const W: usize>(
            &self,
            _k: usize,
            x: StateRows<'_>,
            _scratch: &mut [f64],
            sink: &mut impl RowSink<W>,
        ) {
            let mut a = [0.0; W];
            for (l, a) in a.iter_mut().enumerate() {
                let om = self.omega[x.first + l];
                *a = (-om * om).mul_add(x.u[l], -self.zeta * om * x.v[l]);
            }
            sink.put(0, &a);
        }
    }

    /// The kernel compiled for the CPU's widest instruction set (FMA in
    /// hardware) and the baseline build (FMA from the C library) give the
    /// same bits, full blocks and remainder lanes alike.
    #[test]
    fn every_instruction_set_gives_the_same_bits() {
        let lanes = BLOCK + 3;
        let sys = Damped {
            omega: (0..lanes).map(|l| 1.0 + 0.37 * l as f64).collect(),
            zeta: 0.1,
        };
        let run = |dispatched: bool| {
            let (mut u, mut v) = (vec![1.0; lanes], vec![0.5; lanes]);
            let mut rk = Rk4::new(1, 0);
            for _ in 0..200 {
                let x = Lanes {
                    active: lanes,
                    lanes,
                    u: &mut u,
                    v: &mut v,
                };
                match dispatched {
                    true => rk.advance(&sys, 0.01, x),
                    false => rk.advance_blocks(&sys, 0.01, x),
                }
            }
            u.iter().chain(&v).map(|x| x.to_bits()).collect::<Vec<_>>()
        };
        assert_eq!(run(true), run(false));
    }

    /// Stepping the first lanes only gives them the bits of a step of all,
    /// whole blocks and single lanes alike, and leaves the others alone.
    #[test]
    fn the_first_lanes_step_as_in_a_step_of_all() {
        let lanes = 2 * BLOCK + 3;
        let mut sys = Damped {
            omega: (0..lanes).map(|l| 1.0 + 0.37 * l as f64).collect(),
            zeta: 0.1,
        };
        let start = |l: usize| (1.0 + l as f64, 0.5 - l as f64);
        let (u0, v0): (Vec<f64>, Vec<f64>) = (0..lanes).map(start).unzip();
        let s = Substep { t: 0.0, h: 0.01 };
        let (mut u, mut v) = (u0.clone(), v0.clone());
        Rk4::new(1, 0).step(&mut sys, s, lanes, &mut u, &mut v);
        let active = BLOCK + 2;
        let (mut uf, mut vf) = (u0.clone(), v0.clone());
        Rk4::new(1, 0).step_first(&mut sys, s, active, lanes, &mut uf, &mut vf);
        let bits = |x: &[f64]| x.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&uf[..active]), bits(&u[..active]));
        assert_eq!(bits(&vf[..active]), bits(&v[..active]));
        assert_eq!(bits(&uf[active..]), bits(&u0[active..]));
        assert_eq!(bits(&vf[active..]), bits(&v0[active..]));
    }

    #[test]
    fn fourth_order_on_an_oscillator() {
        let err = |n: usize| {
            let mut sys = Damped {
                omega: vec![2.0],
                zeta: 0.0,
            };
            let (mut u, mut v) = (vec![1.0], vec![0.0]);
            let mut rk = Rk4::new(1, 0);
            let h = 1.0 / n as f64;
            for k in 0..n {
                rk.step(&mut sys, Substep { t: k as f64 * h, h }, 1, &mut u, &mut v);
            }
            (u[0] - 2.0f64.cos()).abs()
        };
        let ratio = err(20) / err(40);
        assert!((ratio - 16.0).abs() < 1.0, "ratio {ratio}");
    }
}
