//! What drives the harmonic-input solves: the track waves of a chunk of
//! frequencies and where each RK4 stage takes its input from.
//!
//! For a track wave `r(x) = e^{jΩx}`, `Ω = ω/v`, wheel `i` (`e_i` behind the
//! leading one) sees `r_i(t) = e^{−jω e_i/v} e^{jωt}`, `ṙ_i = jω r_i`. Complex
//! numbers are kept as separate real and imaginary arrays so that the
//! per-frequency loops vectorise; the products are `num_complex`'s
//! (`(a + jb)(c + jd) = (ac − bd) + j(ad + bc)`, in that order), so the
//! values are those of `Complex64` arithmetic.
//!
//! * [`Phase`] — `e^{jωt}`, the one phase generator of the lane solves and
//!   the maps' stepping.
//! * [`Harmonic`], [`HarmonicStages`] — the track input at the stage and
//!   output times of the lane solves; [`initial_state`] — the stationary
//!   state they start from.
//! * [`HarmonicInput`] — the same input in the step maps' form.
//! * [`StageSource`] — where a system takes each stage's configuration and
//!   input: the track waves, or [`UnitStages`], the unit inputs the maps are
//!   tabulated on.

use num_complex::Complex64;
use std::f64::consts::PI;

use super::lti::vehicle_on_rigid_track;
use super::schedule::{TIME_TOL, stage_index};
use crate::model::{Activity, Configuration, Excitation, System};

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

    fn ones(len: usize) -> Self {
        Split {
            re: vec![1.0; len],
            im: vec![0.0; len],
        }
    }

    fn at(&self, i: usize) -> Complex64 {
        Complex64::new(self.re[i], self.im[i])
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

/// Rotations between exact values of the lane solves' stage phase.
const STAGE_ROTATIONS: usize = 64;

/// Rotations between exact values of the maps' output-grid phase: exact at
/// every 64th output time.
pub(crate) const GRID_ROTATIONS: usize = 63;

/// `e^{jω_j t}` of every frequency, moved from time to time by a rotation
/// `e^{jω_j·dt}` (one complex multiplication instead of a `sin_cos`; the
/// rotation is kept while the steps repeat) and recomputed exactly at the
/// first time and after `max_rotations` rotations, which keeps the drift of
/// repeated multiplication far below 1e-12.
#[derive(Debug, Clone)]
pub(crate) struct Phase {
    omega: Vec<f64>,
    z: Split,
    /// The time of `z` (none before the first move).
    at: f64,
    rot: Split,
    rot_dt: f64,
    rotations: usize,
    max_rotations: usize,
    /// Counts the moves, so that a buffer can tell whether it holds the
    /// current phase's input.
    generation: u64,
}

impl Phase {
    pub fn new(omega: &[f64], max_rotations: usize) -> Self {
        Phase {
            omega: omega.to_vec(),
            z: Split::ones(omega.len()),
            at: f64::NAN,
            rot: Split::ones(omega.len()),
            rot_dt: f64::NAN,
            rotations: 0,
            max_rotations,
            generation: 0,
        }
    }

    /// Moves to time `t`, `dt` after the current time: a rotation by
    /// `e^{jω·dt}`, or the exact value when there is no current time, `dt`
    /// is not a step forward or the rotations are used up. A no-op at the
    /// current time (the two RK4 midpoint stages share theirs).
    pub fn move_to(&mut self, t: f64, dt: f64) {
        if t == self.at {
            return;
        }
        if dt.is_nan() || dt <= 0.0 || self.rotations >= self.max_rotations {
            self.z = Split::polar(self.omega.iter().map(|&om| om * t));
            self.rotations = 0;
        } else {
            // Stage spacings repeat up to rounding; a relative 1e-12 mismatch
            // is a phase error of ~1e-13 rad per step, reset with the exact
            // values.
            if self.rot_dt.is_nan() || (dt - self.rot_dt).abs() > 1e-12 * dt {
                self.rot_dt = dt;
                self.rot = Split::polar(self.omega.iter().map(|&om| om * dt));
            }
            self.z.mul_assign(&self.rot);
            self.rotations += 1;
        }
        self.at = t;
        self.generation += 1;
    }

    /// Moves to time `t`, whatever the current one.
    fn advance_to(&mut self, t: f64) {
        self.move_to(t, t - self.at);
    }

    /// `e^{jω_j t}` of the first `f` frequencies, real and imaginary parts.
    #[inline(always)]
    fn parts(&self, f: usize) -> (&[f64], &[f64]) {
        (&self.z.re[..f], &self.z.im[..f])
    }
}

/// The track waves of a chunk of frequencies: `ω_j` and every wheel's lag
/// `e^{−jω_j e_i/v}`, at `[i * freqs + j]`.
#[derive(Debug, Clone)]
struct Waves {
    omega: Vec<f64>,
    lag: Split,
}

impl Waves {
    fn new(sys: &System, freqs_hz: &[f64]) -> Self {
        let omega: Vec<f64> = freqs_hz.iter().map(|f| 2.0 * PI * f).collect();
        let lag = Split::polar(
            sys.vehicle
                .wheelsets
                .iter()
                .flat_map(|w| omega.iter().map(move |&om| -om * w.offset / sys.speed)),
        );
        Waves { omega, lag }
    }
}

/// The track input `r_i(t) = e^{−jω e_i/v} e^{jωt}`, `ṙ_i = jω r_i`, as
/// real lanes: lane `j` the real part, lane `L + j` the imaginary part.
#[derive(Debug, Clone)]
pub(crate) struct Harmonic {
    waves: Waves,
    r: Vec<f64>,
    r_dot: Vec<f64>,
    /// The phase generation `r`, `r_dot` were last written at.
    written: Option<u64>,
    phase: Phase,
}

impl Harmonic {
    pub fn new(sys: &System, freqs_hz: &[f64]) -> Self {
        let waves = Waves::new(sys, freqs_hz);
        let len = sys.n_wheels() * 2 * freqs_hz.len();
        let phase = Phase::new(&waves.omega, STAGE_ROTATIONS);
        Harmonic {
            waves,
            r: vec![0.0; len],
            r_dot: vec![0.0; len],
            written: None,
            phase,
        }
    }

    /// Writes the track input of the current phase into `r`, `r_dot`
    /// (layout of [`Self::r`]).
    fn write(&self, r: &mut [f64], r_dot: &mut [f64]) {
        let (omega, lag) = (&self.waves.omega, &self.waves.lag);
        let l = omega.len();
        let rows = r.chunks_exact_mut(2 * l).zip(r_dot.chunks_exact_mut(2 * l));
        for (i, (r, rd)) in rows.enumerate() {
            let (lr, li) = (&lag.re[i * l..][..l], &lag.im[i * l..][..l]);
            let (r_re, r_im) = r.split_at_mut(l);
            let (rd_re, rd_im) = rd.split_at_mut(l);
            for j in 0..l {
                let (zr, zi) = (self.phase.z.re[j], self.phase.z.im[j]);
                let (re, im) = (lr[j] * zr - li[j] * zi, lr[j] * zi + li[j] * zr);
                let om = omega[j];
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
        self.phase.advance_to(t);
        if self.written == Some(self.phase.generation) {
            return;
        }
        let (mut r, mut r_dot) = (std::mem::take(&mut self.r), std::mem::take(&mut self.r_dot));
        self.write(&mut r, &mut r_dot);
        (self.r, self.r_dot) = (r, r_dot);
        self.written = Some(self.phase.generation);
    }

    pub fn excitation(&self) -> Excitation<'_> {
        Excitation {
            r: Some(&self.r),
            r_dot: Some(&self.r_dot),
            stride: 2 * self.waves.omega.len(),
            static_loads: false,
        }
    }

    /// Writes the track input at time `t` into `stage` (unless it already
    /// holds this phase's).
    fn fill_stage(&mut self, t: f64, stage: &mut StageInput) {
        self.phase.advance_to(t);
        if stage.phase_gen != Some(self.phase.generation) {
            self.write(&mut stage.r, &mut stage.r_dot);
            stage.phase_gen = Some(self.phase.generation);
        }
    }
}

/// A copy of the track input at one RK4 stage time.
#[derive(Debug, Clone)]
struct StageInput {
    r: Vec<f64>,
    r_dot: Vec<f64>,
    /// The [`Phase`] generation the values belong to.
    phase_gen: Option<u64>,
}

impl StageInput {
    fn new(len: usize) -> Self {
        StageInput {
            r: vec![0.0; len],
            r_dot: vec![0.0; len],
            phase_gen: None,
        }
    }

    fn excitation(&self, lanes: usize) -> Excitation<'_> {
        Excitation {
            r: Some(&self.r),
            r_dot: Some(&self.r_dot),
            stride: lanes,
            static_loads: false,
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

/// Where a harmonic-input system takes each RK4 stage's configuration and
/// track input from: the track waves of a chunk ([`HarmonicStages`]), or
/// unit inputs for tabulating step maps ([`UnitStages`]).
pub(crate) trait StageSource {
    /// Readies stage `k` at time `t` (see `Staged::prepare`).
    fn prepare(&mut self, sys: &System, k: usize, t: f64, side: f64);
    /// Configuration and track input of prepared stage `k`.
    fn stage(&self, k: usize) -> (&Configuration, Excitation<'_>);
}

/// What every harmonic-input system keeps per RK4 stage time: its wheel
/// configuration and a copy of the track input (shared by the exact solve
/// and the perturbation series).
pub(crate) struct HarmonicStages {
    cfg: [Configuration; 3],
    input: [StageInput; 3],
    pub harmonic: Harmonic,
    pub lanes: usize,
    /// Narrows each stage to the rows the train reaches ([`Self::narrowed_to`]).
    activity: Option<Activity>,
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
            activity: None,
        }
    }

    /// The stages narrowed to the rows the train reaches: for a solve from
    /// rest whose kernel forms the configuration's rows only
    /// (`System::accelerations_rows`). Not for the perturbation series,
    /// whose kernel reads every wheel's contact row and whose averaged
    /// operator couples every mode from the start.
    pub fn narrowed_to(self, activity: Option<Activity>) -> Self {
        HarmonicStages { activity, ..self }
    }

    /// What the stages are narrowed by, if anything.
    pub fn activity(&self) -> Option<&Activity> {
        self.activity.as_ref()
    }
}

impl StageSource for HarmonicStages {
    fn prepare(&mut self, sys: &System, k: usize, t: f64, side: f64) {
        sys.configure(t, side, &mut self.cfg[k]);
        if let Some(a) = &self.activity {
            a.restrict(sys, side, &mut self.cfg[k]);
        }
        if k == 0 {
            // The last stage of the previous step was at this time.
            self.input.swap(0, 2);
        }
        self.harmonic.fill_stage(t, &mut self.input[k]);
    }

    #[inline(always)]
    fn stage(&self, k: usize) -> (&Configuration, Excitation<'_>) {
        (&self.cfg[k], self.input[k].excitation(self.lanes))
    }
}

/// The harmonic track input of a chunk of frequencies in the maps' form:
/// `p_i(t) = (1 + jω c_c/k_c) e^{−jω e_i/v} e^{jωt}` per wheel `i` (the
/// contact carries the track as `k_c (1 + jω c_c/k_c) r_i`).
#[derive(Debug, Clone)]
pub(crate) struct HarmonicInput {
    pub omega: Vec<f64>,
    /// `(1 + jω c_c/k_c) e^{−jω e_i/v}` at `[i * freqs + j]`.
    base: Vec<Complex64>,
}

impl HarmonicInput {
    pub fn new(sys: &System, freqs_hz: &[f64]) -> Self {
        let Waves { omega, lag } = Waves::new(sys, freqs_hz);
        let f = omega.len();
        let base = sys
            .contacts
            .iter()
            .enumerate()
            .flat_map(|(i, c)| {
                let ratio = c.damping / c.stiffness;
                let (omega, lag) = (&omega, &lag);
                (0..f).map(move |j| Complex64::new(1.0, omega[j] * ratio) * lag.at(i * f + j))
            })
            .collect();
        HarmonicInput { omega, base }
    }

    pub fn freqs(&self) -> usize {
        self.omega.len()
    }

    fn wheels(&self) -> usize {
        self.base.len() / self.freqs().max(1)
    }

    /// `e^{jωτ}` of every pattern's offsets: `[pattern][j * freqs + f]`.
    pub fn rotations(&self, patterns: &[Vec<f64>]) -> Vec<Vec<Complex64>> {
        patterns
            .iter()
            .map(|p| {
                p.iter()
                    .flat_map(|&tau| {
                        self.omega
                            .iter()
                            .map(move |&om| Complex64::from_polar(1.0, om * tau))
                    })
                    .collect()
            })
            .collect()
    }

    /// Writes `p_i(t)` (`phase` at `t`) into rows `i` of `x` (row stride
    /// `stride`: real parts in lanes `0..F`, imaginary parts in `F..2F`),
    /// or with `rho`, `p_i(t + τ_j)` into rows `j·wheels + i`.
    #[inline(always)]
    pub fn write(&self, phase: &Phase, rho: Option<&[Complex64]>, x: &mut [f64], stride: usize) {
        let (f, w) = (self.freqs(), self.wheels());
        let lanes = 2 * f;
        let (zr, zi) = phase.parts(f);
        for i in 0..w {
            let base = &self.base[i * f..][..f];
            match rho {
                None => {
                    let row = &mut x[i * stride..][..lanes];
                    for j in 0..f {
                        let p = base[j] * Complex64::new(zr[j], zi[j]);
                        row[j] = p.re;
                        row[f + j] = p.im;
                    }
                }
                Some(rho) => {
                    for (k, rho) in rho.chunks_exact(f).enumerate() {
                        let row = &mut x[(k * w + i) * stride..][..lanes];
                        for j in 0..f {
                            let p = base[j] * Complex64::new(zr[j], zi[j]) * rho[j];
                            row[j] = p.re;
                            row[f + j] = p.im;
                        }
                    }
                }
            }
        }
    }
}

/// Unit track inputs: at each stage time, `r_i = 1` on the lane of wheel
/// `i` and that time, zero elsewhere; `ṙ = 0`.
#[derive(Debug, Clone)]
pub(crate) struct UnitStages {
    cfg: [Configuration; 3],
    r: [Vec<f64>; 3],
    /// The stage-time index whose unit inputs `r[k]` holds, if any: only
    /// those entries are cleared for the next stage.
    set: [Option<usize>; 3],
    zero: Vec<f64>,
    lanes: usize,
    first_input: usize,
    wheels: usize,
    times: Vec<f64>,
    tol: f64,
}

impl UnitStages {
    pub fn new(sys: &System, step: f64) -> Self {
        UnitStages {
            cfg: std::array::from_fn(|_| sys.new_configuration()),
            r: std::array::from_fn(|_| Vec::new()),
            set: [None; 3],
            zero: Vec::new(),
            lanes: 0,
            first_input: 0,
            wheels: sys.n_wheels(),
            times: Vec::new(),
            tol: TIME_TOL * step,
        }
    }

    /// Lanes `first_input + j·wheels + i` carry wheel `i`'s unit input at
    /// `times[j]`.
    pub(crate) fn reset(&mut self, lanes: usize, first_input: usize, times: &[f64]) {
        let len = self.wheels * lanes;
        for r in &mut self.r {
            r.clear();
            r.resize(len, 0.0);
        }
        self.set = [None; 3];
        self.zero.clear();
        self.zero.resize(len, 0.0);
        self.lanes = lanes;
        self.first_input = first_input;
        self.times.clear();
        self.times.extend_from_slice(times);
    }
}

impl StageSource for UnitStages {
    fn prepare(&mut self, sys: &System, k: usize, t: f64, side: f64) {
        sys.configure(t, side, &mut self.cfg[k]);
        let j =
            stage_index(&self.times, t, self.tol).expect("every stage time is one of the stride's");
        let (lanes, w) = (self.lanes, self.wheels);
        let r = &mut self.r[k];
        let at = |i: usize, j: usize| i * lanes + self.first_input + j * w + i;
        if let Some(p) = self.set[k].replace(j) {
            (0..w).for_each(|i| r[at(i, p)] = 0.0);
        }
        (0..w).for_each(|i| r[at(i, j)] = 1.0);
    }

    #[inline(always)]
    fn stage(&self, k: usize) -> (&Configuration, Excitation<'_>) {
        (
            &self.cfg[k],
            Excitation {
                r: Some(&self.r[k]),
                r_dot: Some(&self.zero),
                stride: self.lanes,
                static_loads: false,
            },
        )
    }
}
