//! The exact time-dependent FRF (paper Eqs. 13, 36; physics contract).
//!
//! For a track wave `r(x) = e^{jΩx}`, `Ω = ω/v`, the response is
//! `y(ω,t) = H(jω,t)·e^{jωt}`, the solution of the coupled equations with
//! forcing `Σ_i Ψ_i(t)(k_c + jω c_c) e^{−jω e_i/v} e^{jωt}` from the
//! stationary state on rigid track. Every frequency of a chunk is integrated
//! together: each is two real lanes (real and imaginary part) of one real
//! time-varying operator, advanced by RK4 on the crossing-aware schedule.

use num_complex::Complex64;
use std::cell::RefCell;
use std::f64::consts::PI;

use super::Method;
use super::lti::vehicle_on_rigid_track;
use super::march;
use super::rk4::Staged;
use super::schedule::Schedule;
use super::step_map::{
    HarmonicInput, StepMaps, Tabulable, UnitStages, UnitSystem, tabulate, zeroed,
};
use crate::model::operator::{RowSink, Rows};
use crate::model::{Configuration, Excitation, Observable, System};

/// Output amplitudes `o(ω, t)` of a chunk of frequencies on the output grid.
#[derive(Debug, Clone, PartialEq)]
pub struct FrfChunk {
    pub freqs_hz: Vec<f64>,
    /// Number of output times.
    pub times: usize,
    /// Number of outputs.
    pub outputs: usize,
    /// Real parts, `re[(o * times + n) * freqs + j]`.
    pub re: Vec<f64>,
    /// Imaginary parts, same layout.
    pub im: Vec<f64>,
}

thread_local! {
    /// The buffers of this thread's last dropped chunk. A worker runs chunk
    /// after chunk of one size; a fresh allocation each time costs more in
    /// page faults (the allocator hands large blocks back to the kernel)
    /// than the solve's output writes.
    static SPARE: RefCell<Vec<Vec<f64>>> = const { RefCell::new(Vec::new()) };
}

/// Largest buffer kept for reuse (values, 32 MB): the chunks of long,
/// many-output cases are left to the allocator rather than pinned per
/// worker for the rest of the run.
const SPARE_MAX: usize = 1 << 22;

/// `len` zeros, in a spare buffer of this thread when it has one.
fn zeroed_buffer(len: usize) -> Vec<f64> {
    let spare = SPARE.try_with(|s| s.borrow_mut().pop()).ok().flatten();
    match spare {
        Some(mut v) => {
            v.clear();
            v.resize(len, 0.0);
            v
        }
        None => vec![0.0; len],
    }
}

impl Drop for FrfChunk {
    fn drop(&mut self) {
        let bufs = [std::mem::take(&mut self.re), std::mem::take(&mut self.im)];
        // Fails only while the thread itself is going away.
        let _ = SPARE.try_with(|s| {
            let mut s = s.borrow_mut();
            for v in bufs {
                if s.len() < 2 && v.capacity() > 0 && v.capacity() <= SPARE_MAX {
                    s.push(v);
                }
            }
        });
    }
}

impl FrfChunk {
    pub(crate) fn zeros(freqs_hz: &[f64], times: usize, outputs: usize) -> Self {
        let len = outputs * times * freqs_hz.len();
        FrfChunk {
            freqs_hz: freqs_hz.to_vec(),
            times,
            outputs,
            re: zeroed_buffer(len),
            im: zeroed_buffer(len),
        }
    }

    fn index(&self, output: usize, n: usize, j: usize) -> usize {
        (output * self.times + n) * self.freqs_hz.len() + j
    }

    /// `o(ω_j, t_n)` of output `output`.
    pub fn amplitude(&self, output: usize, n: usize, j: usize) -> Complex64 {
        let i = self.index(output, n, j);
        Complex64::new(self.re[i], self.im[i])
    }

    /// `|o(ω_j, t_n)|²`.
    pub fn norm_sqr(&self, output: usize, n: usize, j: usize) -> f64 {
        let i = self.index(output, n, j);
        self.re[i] * self.re[i] + self.im[i] * self.im[i]
    }

    /// The largest difference from `other` in output `output`, over the
    /// largest magnitude of that output here (tests of one solve against
    /// another).
    #[cfg(test)]
    pub(crate) fn max_diff_over_peak(&self, other: &FrfChunk, output: usize) -> f64 {
        let per = self.times * self.freqs_hz.len();
        let r = output * per..(output + 1) * per;
        let (re, im) = (&self.re[r.clone()], &self.im[r.clone()]);
        let peak = re.iter().chain(im).fold(0.0f64, |m, x| m.max(x.abs()));
        let diff = r
            .map(|i| {
                (self.re[i] - other.re[i])
                    .abs()
                    .max((self.im[i] - other.im[i]).abs())
            })
            .fold(0.0f64, f64::max);
        diff / peak
    }

    /// Stores lanes `[re_0 … re_{L−1}, im_0 … im_{L−1}]` of one output at `t_n`.
    pub(crate) fn store(&mut self, output: usize, n: usize, lanes: &[f64]) {
        let l = self.freqs_hz.len();
        let i = self.index(output, n, 0);
        self.re[i..i + l].copy_from_slice(&lanes[..l]);
        self.im[i..i + l].copy_from_slice(&lanes[l..]);
    }
}

/// The track input `r_i(t) = e^{−jω e_i/v} e^{jωt}`, `ṙ_i = jω r_i`, as
/// real lanes: lane `j` the real part, lane `L + j` the imaginary part.
/// Complex numbers are kept as separate real and imaginary arrays so that
/// the per-frequency loops vectorise; the products are `num_complex`'s
/// (`(a + jb)(c + jd) = (ac − bd) + j(ad + bc)`, in that order), so the
/// values are those of `Complex64` arithmetic.
#[derive(Debug, Clone)]
pub(crate) struct Harmonic {
    omega: Vec<f64>,
    /// `e^{−jω_j e_i/v}` at `[i * L + j]`.
    lag: Split,
    pub r: Vec<f64>,
    pub r_dot: Vec<f64>,
    /// The phase generation `r`, `r_dot` were last written at.
    written: Option<u64>,
    /// Time of the phase `z`.
    phase_at: f64,
    /// Counts changes of `z`, so that a stage buffer can tell whether it
    /// holds the current phase's input.
    phase_gen: u64,
    /// `e^{jω_j t}` at `phase_at`.
    z: Split,
    /// `e^{jω_j·rot_dt}`: advancing by the usual stage spacing is one
    /// complex multiplication instead of a `sin_cos`.
    rot: Split,
    rot_dt: f64,
    /// Rotations since `z` was last computed exactly.
    since_exact: usize,
}

/// Complex numbers as separate real and imaginary parts.
#[derive(Debug, Clone)]
struct Split {
    re: Vec<f64>,
    im: Vec<f64>,
}

impl Split {
    fn polar(angles: impl Iterator<Item = f64>) -> Self {
        let (re, im) = angles
            .map(|a| {
                let z = Complex64::from_polar(1.0, a);
                (z.re, z.im)
            })
            .unzip();
        Split { re, im }
    }

    /// `self *= other`, element by element.
    fn mul_assign(&mut self, other: &Split) {
        let zs = self.re.iter_mut().zip(self.im.iter_mut());
        for ((zr, zi), (&or, &oi)) in zs.zip(other.re.iter().zip(&other.im)) {
            let (a, b) = (*zr, *zi);
            *zr = a * or - b * oi;
            *zi = a * oi + b * or;
        }
    }
}

/// Rotations between exact recomputations of `e^{jωt}` (bounds the drift
/// of repeated multiplication far below 1e-12).
const RESYNC: usize = 64;

impl Harmonic {
    pub fn new(sys: &System, freqs_hz: &[f64]) -> Self {
        let omega: Vec<f64> = freqs_hz.iter().map(|f| 2.0 * PI * f).collect();
        let lag = Split::polar(
            sys.vehicle
                .wheelsets
                .iter()
                .flat_map(|w| omega.iter().map(move |&om| -om * w.offset / sys.speed)),
        );
        let len = sys.n_wheels() * 2 * omega.len();
        let ones = || Split {
            re: vec![1.0; freqs_hz.len()],
            im: vec![0.0; freqs_hz.len()],
        };
        Harmonic {
            omega,
            lag,
            r: vec![0.0; len],
            r_dot: vec![0.0; len],
            written: None,
            phase_at: f64::NAN,
            phase_gen: 0,
            z: ones(),
            rot: ones(),
            rot_dt: f64::NAN,
            since_exact: 0,
        }
    }

    /// Moves the phase `z` to time `t` (a no-op when already there: the two
    /// RK4 midpoint stages share their time).
    fn advance_to(&mut self, t: f64) {
        if t == self.phase_at {
            return;
        }
        let dt = t - self.phase_at;
        if dt.is_nan() || dt <= 0.0 || self.since_exact >= RESYNC {
            self.z = Split::polar(self.omega.iter().map(|&om| om * t));
            self.since_exact = 0;
        } else {
            // Stage spacings repeat up to rounding; a relative 1e-12 mismatch
            // is a phase error of ~1e-13 rad per step, reset every RESYNC steps.
            if self.rot_dt.is_nan() || (dt - self.rot_dt).abs() > 1e-12 * dt {
                self.rot_dt = dt;
                self.rot = Split::polar(self.omega.iter().map(|&om| om * dt));
            }
            self.z.mul_assign(&self.rot);
            self.since_exact += 1;
        }
        self.phase_at = t;
        self.phase_gen += 1;
    }

    /// Writes the track input of the current phase into `r`, `r_dot`
    /// (layout of [`Self::r`]).
    fn write(&self, r: &mut [f64], r_dot: &mut [f64]) {
        let l = self.omega.len();
        let rows = r.chunks_exact_mut(2 * l).zip(r_dot.chunks_exact_mut(2 * l));
        for (i, (r, rd)) in rows.enumerate() {
            let (lr, li) = (&self.lag.re[i * l..][..l], &self.lag.im[i * l..][..l]);
            let (r_re, r_im) = r.split_at_mut(l);
            let (rd_re, rd_im) = rd.split_at_mut(l);
            for j in 0..l {
                let (zr, zi) = (self.z.re[j], self.z.im[j]);
                let (re, im) = (lr[j] * zr - li[j] * zi, lr[j] * zi + li[j] * zr);
                let om = self.omega[j];
                r_re[j] = re;
                r_im[j] = im;
                // ṙ = jω r
                rd_re[j] = -om * im;
                rd_im[j] = om * re;
            }
        }
    }

    /// Fills `r`, `r_dot` for time `t`.
    pub fn fill(&mut self, t: f64) {
        self.advance_to(t);
        if self.written == Some(self.phase_gen) {
            return;
        }
        let (mut r, mut r_dot) = (std::mem::take(&mut self.r), std::mem::take(&mut self.r_dot));
        self.write(&mut r, &mut r_dot);
        (self.r, self.r_dot) = (r, r_dot);
        self.written = Some(self.phase_gen);
    }

    pub fn excitation(&self) -> Excitation<'_> {
        Excitation {
            r: Some(&self.r),
            r_dot: Some(&self.r_dot),
            stride: 2 * self.omega.len(),
            static_loads: false,
        }
    }

    /// Writes the track input at time `t` into `stage` (unless it already
    /// holds this phase's).
    pub fn fill_stage(&mut self, t: f64, stage: &mut StageInput) {
        self.advance_to(t);
        if stage.phase_gen != Some(self.phase_gen) {
            self.write(&mut stage.r, &mut stage.r_dot);
            stage.phase_gen = Some(self.phase_gen);
        }
    }
}

/// A copy of the track input at one RK4 stage time.
#[derive(Debug, Clone)]
pub(crate) struct StageInput {
    pub r: Vec<f64>,
    pub r_dot: Vec<f64>,
    /// The [`Harmonic`] phase generation the values belong to.
    phase_gen: Option<u64>,
}

impl StageInput {
    pub fn new(len: usize) -> Self {
        StageInput {
            r: vec![0.0; len],
            r_dot: vec![0.0; len],
            phase_gen: None,
        }
    }

    pub fn excitation(&self, lanes: usize, static_loads: bool) -> Excitation<'_> {
        Excitation {
            r: Some(&self.r),
            r_dot: Some(&self.r_dot),
            stride: lanes,
            static_loads,
        }
    }
}

/// The stationary initial state on rigid track for every lane:
/// `y_v(0) = Y_v(ω)`, `ẏ_v(0) = jω Y_v(ω)`, bridge at rest.
pub(crate) fn initial_state(sys: &System, freqs_hz: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let l = freqs_hz.len();
    let lanes = 2 * l;
    let mut u = vec![0.0; sys.n_dofs() * lanes];
    let mut v = vec![0.0; sys.n_dofs() * lanes];
    for (j, f) in freqs_hz.iter().enumerate() {
        let om = 2.0 * PI * f;
        for (d, y) in vehicle_on_rigid_track(sys, om).into_iter().enumerate() {
            u[d * lanes + j] = y.re;
            u[d * lanes + l + j] = y.im;
            v[d * lanes + j] = -om * y.im;
            v[d * lanes + l + j] = om * y.re;
        }
    }
    (u, v)
}

/// What every harmonic-input system keeps per RK4 stage time: its wheel
/// configuration and a copy of the track input (shared by the exact solve
/// and the perturbation series).
pub(crate) struct HarmonicStages {
    cfg: [Configuration; 3],
    input: [StageInput; 3],
    pub harmonic: Harmonic,
    pub lanes: usize,
}

impl HarmonicStages {
    pub fn new(sys: &System, freqs_hz: &[f64]) -> Self {
        let harmonic = Harmonic::new(sys, freqs_hz);
        let len = harmonic.r.len();
        HarmonicStages {
            cfg: std::array::from_fn(|_| sys.new_configuration()),
            input: std::array::from_fn(|_| StageInput::new(len)),
            harmonic,
            lanes: 2 * freqs_hz.len(),
        }
    }
}

/// Where a harmonic-input system takes each RK4 stage's configuration and
/// track input from: the track waves of a chunk ([`HarmonicStages`]), or
/// unit inputs for tabulating step maps ([`UnitStages`]).
pub(crate) trait StageSource {
    /// Readies stage `k` at time `t` (see [`Staged::prepare`]).
    fn prepare(&mut self, sys: &System, k: usize, t: f64, side: f64);
    /// Configuration and track input of prepared stage `k`.
    fn stage(&self, k: usize) -> (&Configuration, Excitation<'_>);
}

impl StageSource for HarmonicStages {
    fn prepare(&mut self, sys: &System, k: usize, t: f64, side: f64) {
        sys.configure(t, side, &mut self.cfg[k]);
        if k == 0 {
            // The last stage of the previous step was at this time.
            self.input.swap(0, 2);
        }
        self.harmonic.fill_stage(t, &mut self.input[k]);
    }

    #[inline(always)]
    fn stage(&self, k: usize) -> (&Configuration, Excitation<'_>) {
        (&self.cfg[k], self.input[k].excitation(self.lanes, false))
    }
}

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
        first: usize,
        u: &[f64],
        v: &[f64],
        s_in: usize,
        scratch: &mut [f64],
        sink: &mut impl RowSink<W>,
    ) {
        let (cfg, exc) = self.stages.stage(k);
        self.sys
            .accelerations_rows::<W>(cfg, u, v, s_in, exc, first, scratch, sink, Rows::All);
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
    let lanes = 2 * freqs_hz.len();
    let n = sys.n_dofs();
    let mut out = FrfChunk::zeros(freqs_hz, schedule.grid.len(), observables.len());
    let mut exact = ExactFrf {
        sys,
        stages: HarmonicStages::new(sys, freqs_hz),
    };
    let mut cfg = sys.new_configuration();
    let (mut u, mut v) = initial_state(sys, freqs_hz);
    let mut a = vec![0.0; n * lanes];
    let mut forces = vec![0.0; sys.n_wheels() * lanes];
    let mut kernel_scratch = Vec::new();
    let mut row = vec![0.0; lanes];
    march(
        &mut exact,
        schedule,
        lanes,
        &mut u,
        &mut v,
        |k, ex, u, v| {
            let t = schedule.grid.time(k);
            ex.sys.configure(t, schedule.output_side(k), &mut cfg);
            ex.stages.harmonic.fill(t);
            ex.sys.accelerations(
                &cfg,
                u,
                v,
                ex.stages.harmonic.excitation(),
                lanes,
                &mut a,
                Some(&mut forces),
                &mut kernel_scratch,
            );
            for (o, obs) in observables.iter().enumerate() {
                obs.evaluate(ex.sys, u, v, &a, &forces, lanes, false, &mut row);
                out.store(o, k, &row);
            }
        },
    );
    out
}

/// The exact system: what [`exact_maps`] tabulates.
impl<'a> Tabulable for UnitSystem<'a, ExactFrf<'a, UnitStages>> {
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
        u: &[f64],
        v: &[f64],
        exc: Excitation<'_>,
        lanes: usize,
        out: &mut [f64],
    ) {
        let sys = self.system.sys;
        sys.configure(t, side, &mut self.cfg);
        let a = zeroed(&mut self.a, sys.n_dofs() * lanes);
        let forces = zeroed(&mut self.forces, sys.n_wheels() * lanes);
        sys.accelerations(
            &self.cfg,
            u,
            v,
            exc,
            lanes,
            a,
            Some(&mut *forces),
            &mut self.scratch,
        );
        for (o, obs) in self.observables.iter().enumerate() {
            let row = &mut out[o * lanes..(o + 1) * lanes];
            obs.evaluate(sys, u, v, a, forces, lanes, false, row);
        }
    }
}

/// The step maps of the exact solve of `sys` over `schedule` with outputs
/// `observables` (see [`super::step_map`]) for frequencies up to `max_hz`;
/// with `parallel`, tabulated on rayon.
pub fn exact_maps(
    sys: &System,
    schedule: &Schedule,
    observables: &[Observable],
    max_hz: f64,
    parallel: bool,
) -> StepMaps {
    let make = || {
        let system = ExactFrf {
            sys,
            stages: UnitStages::new(sys, schedule.grid.step),
        };
        UnitSystem::new(sys, system, observables, Vec::new())
    };
    tabulate(sys, schedule, make, Method::Exact, max_hz, parallel)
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_chunk_after_a_dropped_one_gets_its_buffers_back_zeroed() {
        let f = [1.0, 2.0, 3.0];
        let mut a = FrfChunk::zeros(&f, 4, 2);
        a.re.fill(7.0);
        a.im.fill(-7.0);
        let (pr, pi) = (a.re.as_ptr(), a.im.as_ptr());
        drop(a);
        let b = FrfChunk::zeros(&f, 3, 2);
        assert_eq!((b.re.len(), b.im.len()), (18, 18));
        assert!(b.re.iter().chain(&b.im).all(|&x| x == 0.0));
        let mut reused = [b.re.as_ptr(), b.im.as_ptr()];
        reused.sort();
        let mut spare = [pr, pi];
        spare.sort();
        assert_eq!(
            reused, spare,
            "the same thread reuses the dropped chunk's buffers"
        );
    }
}
