//! The perturbation series of the time-dependent FRF (paper Eqs. 15–18), in
//! the contract's y-form:
//!
//! ```text
//! M ÿ_0 + C̄ ẏ_0 + K̄ y_0 = F(ω,t)                         (full initial state)
//! M ÿ_k + C̄ ẏ_k + K̄ y_k = (C̄ − C(t)) ẏ_{k−1} + (K̄ − K(t)) y_{k−1}   (k ≥ 1, from rest)
//! ```
//!
//! `C̄`, `K̄` are exact time averages of `C(t)`, `K(t)` over `[0, T]`:
//! composite 8-point Gauss–Legendre on every smooth piece between support
//! crossings, cut so that no sub-interval spans more than half a wave of the
//! shortest mode. All orders are integrated together as one block-triangular
//! system (so RK4's stage values of `y_{k−1}` feed `y_k` consistently), and
//! every output is `Σ_k o_k`, accelerations term by term from their own
//! equations. The series need not converge (it does not for the bridge
//! outputs with the paper's stiff contact): [`PerturbationFigures`] reports
//! `max_t |o_k|` per order (over every [`TERMS_EVERY`]-th output time and
//! the last) so the caller can say so.

use nalgebra::DMatrix;

use super::Method;
use super::frf::{FrfChunk, HarmonicStages, StageSource, initial_state};
use super::march;
use super::rk4::Staged;
use super::schedule::Schedule;
use super::step_map::{
    HarmonicInput, StepMaps, Tabulable, UnitStages, UnitSystem, tabulate, zeroed,
};
use crate::model::operator::RowSink;
use crate::model::operator::{BLOCK, StoreRows, lane_barrier, per_block, row, row_mut, scaled};
use crate::model::quadrature::GAUSS_8;
use crate::model::{Configuration, Excitation, Observable, System};

/// The time averages `(C̄_c, K̄_c)` of the contact part of `C(t)`, `K(t)` over `[0, end]`.
pub fn averaged_contact(sys: &System, end: f64) -> (DMatrix<f64>, DMatrix<f64>) {
    let n = sys.n_dofs();
    let mut c = DMatrix::zeros(n, n);
    let mut k = DMatrix::zeros(n, n);
    let mut nodes = vec![0.0];
    nodes.extend(sys.crossing_times(end));
    nodes.push(end);
    let shortest = sys.bridge.shortest_half_wave();
    let max_dt = if shortest.is_finite() {
        shortest / sys.speed
    } else {
        end
    };
    let mut cfg = sys.new_configuration();
    for w in nodes.windows(2) {
        let (a, b) = (w[0], w[1]);
        let side = 0.5 * (a + b);
        let pieces = ((b - a) / max_dt).ceil().max(1.0) as usize;
        let h = (b - a) / pieces as f64;
        for p in 0..pieces {
            let mid = a + (p as f64 + 0.5) * h;
            for (x, wt) in GAUSS_8 {
                let t = mid + 0.5 * h * x;
                sys.configure(t, side, &mut cfg);
                let (cc, kc) = sys.contact_matrices(&cfg);
                let weight = 0.5 * h * wt / end;
                c += cc * weight;
                k += kc * weight;
            }
        }
    }
    (c, k)
}

/// One row of a sparse operator: its DOF and `(column, c̄, k̄)` entries.
type SparseRow = (usize, Vec<(usize, f64, f64)>);

/// The averaged contact operator in sparse row form over the DOFs it
/// touches (wheels and bridge modes).
#[derive(Debug, Clone, PartialEq)]
struct AveragedContact {
    /// Coupled-system DOFs with a non-zero row or column, in order.
    dofs: Vec<usize>,
    /// Per touched row: its DOF and its entries `(column position in
    /// dofs, c̄, k̄)`.
    rows: Vec<SparseRow>,
    /// Per coupled-system DOF, its index in `rows` (if it has a row).
    row_of: Vec<Option<usize>>,
}

impl AveragedContact {
    fn new(c: &DMatrix<f64>, k: &DMatrix<f64>) -> Self {
        let n = c.nrows();
        // Entries that vanish analytically (e.g. ∫ sin nπξ · sin mπξ over a
        // whole span, n ≠ m) come out of the quadrature at rounding level;
        // dropping them below 1e-13 of the largest entry of the same matrix
        // row changes nothing but the work.
        let row_scale: Vec<(f64, f64)> =
            (0..n).map(|i| (c.row(i).amax(), k.row(i).amax())).collect();
        let nonzero = |i: usize, j: usize| {
            c[(i, j)].abs() > 1e-13 * row_scale[i].0 || k[(i, j)].abs() > 1e-13 * row_scale[i].1
        };
        let dofs: Vec<usize> = (0..n)
            .filter(|&i| (0..n).any(|j| nonzero(i, j) || nonzero(j, i)))
            .collect();
        let rows: Vec<SparseRow> = dofs
            .iter()
            .filter(|&&i| dofs.iter().any(|&j| nonzero(i, j)))
            .map(|&i| {
                let entries = dofs
                    .iter()
                    .enumerate()
                    .filter(|&(_, &j)| nonzero(i, j))
                    .map(|(p, &j)| {
                        let keep =
                            |x: f64, scale: f64| if x.abs() > 1e-13 * scale { x } else { 0.0 };
                        (
                            p,
                            keep(c[(i, j)], row_scale[i].0),
                            keep(k[(i, j)], row_scale[i].1),
                        )
                    })
                    .collect();
                (i, entries)
            })
            .collect();
        let mut row_of = vec![None; n];
        for (r, (i, _)) in rows.iter().enumerate() {
            row_of[*i] = Some(r);
        }
        AveragedContact { dofs, rows, row_of }
    }

    /// Rows (of one block) of scratch [`Self::differences_block`] and
    /// [`Self::products_block`] fill.
    fn scratch_rows(&self) -> usize {
        2 * self.dofs.len() + self.rows.len()
    }

    /// `u_prev − u`, `v_prev − v` of the touched DOFs on one block into rows
    /// `p` (position in `dofs`) and `dofs.len() + p` of `diff` (stride `W`),
    /// with `prev = None` meaning zero. Order k's right-hand side
    /// `(C̄ − C(t))ẏ_{k−1} + …` and its own `−C̄_c ẏ_k − K̄_c y_k` are one
    /// sparse product of these (the operator is linear, so the two
    /// applications merge), and each difference is formed once, not once
    /// per entry that reads it.
    #[inline(always)]
    fn differences_block<const W: usize>(
        &self,
        prev: Option<(&[f64], &[f64])>,
        u: &[f64],
        v: &[f64],
        s_in: usize,
        diff: &mut [f64],
    ) {
        let nd = self.dofs.len();
        let rows = diff.as_chunks_mut::<W>().0;
        for (p, &d) in self.dofs.iter().enumerate() {
            lane_barrier();
            let (ud, vd) = (*row::<W>(u, d, s_in), *row::<W>(v, d, s_in));
            let (mut du, mut dv) = ([0.0; W], [0.0; W]);
            match prev {
                Some((up, vp)) => {
                    let (upd, vpd) = (*row::<W>(up, d, s_in), *row::<W>(vp, d, s_in));
                    for l in 0..W {
                        du[l] = upd[l] - ud[l];
                        dv[l] = vpd[l] - vd[l];
                    }
                }
                None => {
                    for l in 0..W {
                        du[l] = -ud[l];
                        dv[l] = -vd[l];
                    }
                }
            }
            rows[p] = du;
            rows[nd + p] = dv;
        }
    }

    /// Row `r` of `C̄_c Δv + K̄_c Δu` from the differences of
    /// [`Self::differences_block`], summed in entry order from zero.
    #[inline(always)]
    fn product_row<const W: usize>(&self, r: usize, diff: &[f64]) -> [f64; W] {
        let nd = self.dofs.len();
        let diff = diff.as_chunks::<W>().0;
        let mut acc = [0.0; W];
        for &e in &self.rows[r].1 {
            lane_barrier();
            entry::<W>(e, nd, diff, &mut acc);
        }
        acc
    }

    /// Every row of `C̄_c Δv + K̄_c Δu` (the differences in the first
    /// `2·dofs` rows of `scratch`) into the rows after them, row `r` at
    /// `2·dofs + r`: each summed as [`Self::product_row`] sums it, four
    /// rows at a time. One row's sum is a chain of dependent multiply–adds;
    /// four chains side by side keep the FMA units busy (the same
    /// operations per row, so the same bits).
    #[inline(always)]
    // `j` steps through four rows' entries at once.
    #[allow(clippy::needless_range_loop)]
    fn products_block<const W: usize>(&self, scratch: &mut [f64]) {
        const G: usize = 4;
        let nd = self.dofs.len();
        let (diff, prod) = scratch.split_at_mut(2 * nd * W);
        let rows_of_diff = diff.as_chunks::<W>().0;
        let groups = self.rows.len() / G;
        for g in 0..groups {
            let rows: [&[(usize, f64, f64)]; G] =
                std::array::from_fn(|q| &self.rows[g * G + q].1[..]);
            let common = rows.iter().map(|r| r.len()).min().unwrap_or(0);
            let mut acc = [[0.0; W]; G];
            for j in 0..common {
                lane_barrier();
                for q in 0..G {
                    entry::<W>(rows[q][j], nd, rows_of_diff, &mut acc[q]);
                }
            }
            for q in 0..G {
                for &e in &rows[q][common..] {
                    lane_barrier();
                    entry::<W>(e, nd, rows_of_diff, &mut acc[q]);
                }
                *row_mut::<W>(prod, g * G + q, W) = acc[q];
            }
        }
        for r in groups * G..self.rows.len() {
            *row_mut::<W>(prod, r, W) = self.product_row::<W>(r, diff);
        }
    }

    /// Row `r` of the product [`Self::products_block`] left in `scratch`.
    #[inline(always)]
    fn product<const W: usize>(&self, r: usize, scratch: &[f64]) -> [f64; W] {
        *row::<W>(scratch, 2 * self.dofs.len() + r, W)
    }
}

/// `acc += c̄ Δv + k̄ Δu` for one entry `(p, c̄, k̄)` of a row of the
/// averaged contact operator (`Δu`, `Δv` at rows `p`, `nd + p` of `diff`,
/// rows of `W` lanes).
#[inline(always)]
fn entry<const W: usize>(
    (p, c, k): (usize, f64, f64),
    nd: usize,
    diff: &[[f64; W]],
    acc: &mut [f64; W],
) {
    let (du, dv) = (diff[p], diff[nd + p]);
    for l in 0..W {
        acc[l] = c.mul_add(dv[l], k.mul_add(du[l], acc[l]));
    }
}

/// Output steps between the output times whose order terms the
/// convergence figures take their maxima over (with the last output
/// time). Between them only each output's sum is made, which the tabulated
/// maps read from each state once instead of once per order
/// (`step_map::keeps_terms`): order 2's stepping does 1130 instead of 2640
/// multiply–adds per lane at three output times of four on the paper case
/// (BENCHMARKS.md, session 16). There every 4 output steps give band
/// ratios within 0.43 % of those over every output time (every 12: 6.8 %,
/// every 2: 0.08 %), and the same diverging flags.
pub const TERMS_EVERY: usize = 4;

/// Whether the figures read the terms at output time `n` (and at the last,
/// [`has_terms`]): what the tabulated maps keep every term at.
pub(crate) fn figures_read(n: usize) -> bool {
    n.is_multiple_of(TERMS_EVERY)
}

/// Whether output time `n` of `times` carries every order's term.
fn has_terms(n: usize, times: usize) -> bool {
    figures_read(n) || n + 1 == times
}

/// How fast the series converges: `max_t |o_k(ω_j, t)|` of every output,
/// order and frequency over the output times [`TERMS_EVERY`] steps apart
/// and the last, `term_max[(o * (order + 1) + k) * freqs + j]`.
#[derive(Debug, Clone, PartialEq)]
pub struct PerturbationFigures {
    pub order: usize,
    pub outputs: usize,
    pub freqs_hz: Vec<f64>,
    pub term_max: Vec<f64>,
}

impl PerturbationFigures {
    fn zeros(order: usize, outputs: usize, freqs_hz: &[f64]) -> Self {
        PerturbationFigures {
            order,
            outputs,
            freqs_hz: freqs_hz.to_vec(),
            term_max: vec![0.0; outputs * (order + 1) * freqs_hz.len()],
        }
    }

    /// Turns the kept `|o_k|²` into `|o_k|`.
    fn finish(&mut self) {
        for m in &mut self.term_max {
            *m = m.sqrt();
        }
    }

    pub fn term(&self, output: usize, k: usize, j: usize) -> f64 {
        self.term_max[(output * (self.order + 1) + k) * self.freqs_hz.len() + j]
    }
}

/// All orders `y_0 … y_K` as one block lower-bidiagonal system: order `k`
/// holds rows `k·n … (k+1)·n − 1` of the state.
struct Series<'a, I> {
    sys: &'a System,
    avg: AveragedContact,
    order: usize,
    stages: I,
    /// Whether its tabulated maps may use a block basis.
    block_basis: bool,
}

impl<I> Series<'_, I> {
    /// Accelerations of every order on one block, for configuration `cfg`
    /// and track input `exc` (rows of `u`, `v` with stride `s_in`), handed
    /// to `sink` row by row (order `k`'s DOF `d` is row `k·n + d`).
    ///
    /// Per order, as in [`System::accelerations_rows`]: the element forces
    /// of `y_k`, the contact forces of `y_{k−1}` (for order 0 the track
    /// input `k_c r + c_c ṙ`) and the differences `y_{k−1} − y_k` go to
    /// `scratch` first, then every row is gathered in registers: internal
    /// forces, averaged-contact product, contact or track term, `1/M`.
    /// Per lane that is the order of operations of a scatter over the same
    /// terms, term by term.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn rows_block<const W: usize>(
        &self,
        cfg: &Configuration,
        exc: Excitation<'_>,
        first: usize,
        u: &[f64],
        v: &[f64],
        s_in: usize,
        scratch: &mut [f64],
        sink: &mut impl RowSink<W>,
    ) {
        let sys = self.sys;
        let n = sys.n_dofs();
        let nv = sys.vehicle.n_dofs();
        let im = sys.inv_mass();
        let (ef, rest) = scratch.split_at_mut(sys.elements().len() * W);
        let (cf, diff) = rest.split_at_mut(sys.n_wheels() * W);
        for k in 0..=self.order {
            let (uk, vk) = (&u[k * n * s_in..], &v[k * n * s_in..]);
            let prev = (k > 0).then(|| (&u[(k - 1) * n * s_in..], &v[(k - 1) * n * s_in..]));
            sys.elements().forces_block::<W>(uk, vk, s_in, ef);
            match prev {
                None => sys.track_rows_block::<W>(exc, first, cf),
                Some((up, vp)) => {
                    sys.contact_rows_block::<W>(cfg, up, vp, s_in, Excitation::NONE, first, cf, W)
                }
            }
            self.avg.differences_block::<W>(prev, uk, vk, s_in, diff);
            self.avg.products_block::<W>(diff);
            // Order 0 is driven by the track (`+T` on the wheel, `−g·T` on
            // the modes), the others by `−C_c(t) ẏ_{k−1} − …` (`−F`, `+g·F`).
            let sign = if k == 0 { -1.0 } else { 1.0 };
            for (d, &wheel) in sys.elements().wheels_of_dofs().iter().enumerate() {
                let mut t = sys.elements().gather_block::<W>(d, ef);
                self.add_product(d, diff, &mut t);
                if let Some(i) = wheel {
                    let f = row::<W>(cf, i, W);
                    if k == 0 {
                        for l in 0..W {
                            t[l] += f[l];
                        }
                    } else {
                        for l in 0..W {
                            t[l] -= f[l];
                        }
                    }
                }
                sink.put(k * n + d, &scaled(&t, im[d]));
            }
            for (m, mode) in sys.bridge.modes.iter().enumerate() {
                lane_barrier();
                let q = nv + m;
                let (x, xd) = (*row::<W>(uk, q, s_in), *row::<W>(vk, q, s_in));
                let mut t = [0.0; W];
                for l in 0..W {
                    t[l] -= mode.stiffness.mul_add(x[l], mode.damping * xd[l]);
                }
                self.add_product(q, diff, &mut t);
                for &(i, g) in cfg.loads_on(m) {
                    lane_barrier();
                    let f = row::<W>(cf, i, W);
                    let g = sign * g;
                    for l in 0..W {
                        t[l] = g.mul_add(f[l], t[l]);
                    }
                }
                sink.put(k * n + q, &scaled(&t, im[q]));
            }
        }
    }

    /// `t += (C̄_c Δv + K̄_c Δu)_d` when DOF `d` has a row of the product
    /// ([`AveragedContact::products_block`]'s rows after the differences).
    #[inline(always)]
    fn add_product<const W: usize>(&self, d: usize, diff: &[f64], t: &mut [f64; W]) {
        if let Some(r) = self.avg.row_of[d] {
            let acc = self.avg.product::<W>(r, diff);
            for l in 0..W {
                t[l] += acc[l];
            }
        }
    }

    /// Accelerations of every order for every lane at time `t` (track
    /// input `exc`); with `forces`, also the order-k part of each dynamic
    /// contact force `F_k = k_c δ_k + c_c δ̇_k` (the track term belongs to
    /// order 0) at `forces[(k * wheels + i) * lanes + l]`.
    #[allow(clippy::too_many_arguments)]
    fn eval(
        &self,
        cfg: &mut Configuration,
        t: f64,
        side: f64,
        exc: Excitation<'_>,
        lanes: usize,
        u: &[f64],
        v: &[f64],
        a: &mut [f64],
        forces: &mut [f64],
        block_scratch: &mut [f64],
    ) {
        let sys = self.sys;
        sys.configure(t, side, cfg);
        self.accelerations_into(cfg, exc, lanes, u, v, a, block_scratch);
        let b = sys.n_dofs() * lanes;
        let nf = sys.n_wheels() * lanes;
        for k in 0..=self.order {
            let exc = if k == 0 { exc } else { Excitation::NONE };
            sys.contact_forces(
                cfg,
                &u[k * b..(k + 1) * b],
                &v[k * b..(k + 1) * b],
                exc,
                lanes,
                &mut forces[k * nf..(k + 1) * nf],
            );
        }
    }

    /// Each output's order-k term for every lane into `out[(o * (order +
    /// 1) + k) * lanes + l]`, from the state and the accelerations and
    /// contact forces of [`Self::eval`].
    #[allow(clippy::too_many_arguments)]
    fn terms(
        &self,
        observables: &[Observable],
        lanes: usize,
        u: &[f64],
        v: &[f64],
        a: &[f64],
        forces: &[f64],
        out: &mut [f64],
    ) {
        let b = self.sys.n_dofs() * lanes;
        let nf = self.sys.n_wheels() * lanes;
        let rows = out.chunks_exact_mut(lanes);
        let pairs = observables
            .iter()
            .flat_map(|obs| (0..=self.order).map(move |k| (obs, k)));
        for ((obs, k), row) in pairs.zip(rows) {
            let blk = k * b..(k + 1) * b;
            obs.evaluate(
                self.sys,
                &u[blk.clone()],
                &v[blk.clone()],
                &a[blk],
                &forces[k * nf..(k + 1) * nf],
                lanes,
                false,
                row,
            );
        }
    }

    /// Accelerations of every order for every lane into `a` (stride
    /// `lanes`), compiled for AVX-512 or AVX2 with FMA when the CPU has
    /// them ([`crate::simd::widest`]).
    #[allow(clippy::too_many_arguments)]
    fn accelerations_into(
        &self,
        cfg: &Configuration,
        exc: Excitation<'_>,
        lanes: usize,
        u: &[f64],
        v: &[f64],
        a: &mut [f64],
        scratch: &mut [f64],
    ) {
        let rows = self.block_scratch_rows();
        crate::simd::widest(
            #[inline(always)]
            || {
                per_block!(lanes, |first, W| {
                    let (u, v) = (&u[first..], &v[first..]);
                    let mut store = StoreRows::new(&mut a[first..], lanes);
                    let scratch = &mut scratch[..rows * W];
                    self.rows_block::<W>(cfg, exc, first, u, v, lanes, scratch, &mut store)
                })
            },
        )
    }
}

impl<I> Series<'_, I> {
    /// Rows (of one block) of scratch space [`Self::rows_block`] needs.
    fn block_scratch_rows(&self) -> usize {
        self.sys.scratch_rows() + self.avg.scratch_rows()
    }
}

impl<I: StageSource> Staged for Series<'_, I> {
    fn prepare(&mut self, k: usize, t: f64, side: f64) {
        self.stages.prepare(self.sys, k, t, side);
    }

    fn scratch_rows(&self) -> usize {
        self.block_scratch_rows()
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
        self.rows_block::<W>(cfg, exc, first, u, v, s_in, scratch, sink);
    }
}

/// Solves the perturbation series of order `order` for every frequency in
/// `freqs_hz` together. Returns the summed output amplitudes and the size
/// of every term.
pub fn solve_perturbation(
    sys: &System,
    schedule: &Schedule,
    freqs_hz: &[f64],
    observables: &[Observable],
    order: usize,
) -> (FrfChunk, PerturbationFigures) {
    let l = freqs_hz.len();
    let lanes = 2 * l;
    let n = sys.n_dofs();
    let b = n * lanes;
    let nf = sys.n_wheels() * lanes;
    let (cbar, kbar) = averaged_contact(sys, schedule.grid.end());
    let mut series = Series {
        sys,
        avg: AveragedContact::new(&cbar, &kbar),
        order,
        stages: HarmonicStages::new(sys, freqs_hz),
        block_basis: false,
    };
    let mut cfg = sys.new_configuration();
    let mut block_scratch = vec![0.0; series.scratch_rows() * BLOCK];
    let mut u = vec![0.0; (order + 1) * b];
    let mut v = vec![0.0; (order + 1) * b];
    let (u0, v0) = initial_state(sys, freqs_hz);
    u[..b].copy_from_slice(&u0);
    v[..b].copy_from_slice(&v0);

    let mut out = FrfChunk::zeros(freqs_hz, schedule.grid.len(), observables.len());
    let mut figures = PerturbationFigures::zeros(order, observables.len(), freqs_hz);
    let mut a = vec![0.0; (order + 1) * b];
    let mut forces = vec![0.0; (order + 1) * nf];
    let mut rows = vec![0.0; observables.len() * (order + 1) * lanes];
    let mut total = vec![0.0; lanes];
    march(
        &mut series,
        schedule,
        lanes,
        &mut u,
        &mut v,
        |step, s, u, v| {
            let t = schedule.grid.time(step);
            s.stages.harmonic.fill(t);
            let exc = s.stages.harmonic.excitation();
            let side = schedule.output_side(step);
            s.eval(
                &mut cfg,
                t,
                side,
                exc,
                lanes,
                u,
                v,
                &mut a,
                &mut forces,
                &mut block_scratch,
            );
            s.terms(observables, lanes, u, v, &a, &forces, &mut rows);
            let figures = has_terms(step, schedule.grid.len()).then_some(&mut figures);
            record(&rows, step, &mut total, &mut out, figures);
        },
    );
    figures.finish();
    (out, figures)
}

/// Sums each output's order terms (`rows`, the layout of
/// [`Series::terms`]) into `out` at output time `n` and, with `figures`,
/// keeps each term's largest `|o_k|²` there (the root is taken by
/// [`PerturbationFigures::finish`]). Rows of one sum per output (the maps'
/// output times between [`TERMS_EVERY`]) are a sum of one term. Inlined
/// into its callers, so that in the maps' dispatched stepping
/// (`StepMaps::run`) `mul_add` is the CPU's fused instruction rather than
/// a call to libm's `fma` (the same bits either way).
#[inline(always)]
fn record(
    rows: &[f64],
    n: usize,
    total: &mut [f64],
    out: &mut FrfChunk,
    figures: Option<&mut PerturbationFigures>,
) {
    let (lanes, l) = (total.len(), total.len() / 2);
    // No outputs or no frequencies: nothing to record.
    let Some(orders) = rows.len().checked_div(out.outputs * lanes) else {
        return;
    };
    let mut figures = figures.inspect(|f| assert_eq!(orders, f.order + 1, "every term"));
    for (o, terms) in rows.chunks_exact(orders * lanes).enumerate() {
        total.fill(0.0);
        for (k, term) in terms.chunks_exact(lanes).enumerate() {
            // Whole slices zipped, so that the loops are vectorised.
            let (total_re, total_im) = total.split_at_mut(l);
            let (re, im) = term.split_at(l);
            let sums = total_re.iter_mut().zip(total_im.iter_mut());
            let terms = re.iter().zip(im);
            match figures.as_deref_mut() {
                Some(f) => {
                    let row = (o * orders + k) * l;
                    let slots = &mut f.term_max[row..row + l];
                    for (((tr, ti), (&r, &i)), slot) in sums.zip(terms).zip(slots) {
                        *tr += r;
                        *ti += i;
                        *slot = slot.max(r.mul_add(r, i * i));
                    }
                }
                None => {
                    for ((tr, ti), (&r, &i)) in sums.zip(terms) {
                        *tr += r;
                        *ti += i;
                    }
                }
            }
        }
        out.store(o, n, total);
    }
}

/// The perturbation series, its order terms the outputs: what
/// [`perturbation_maps`] tabulates.
impl<'a> Tabulable for UnitSystem<'a, Series<'a, UnitStages>> {
    type System = Series<'a, UnitStages>;

    fn staged(&mut self) -> &mut Self::System {
        &mut self.system
    }

    fn dofs(&self) -> usize {
        (self.system.order + 1) * self.system.sys.n_dofs()
    }

    /// Every order `k ≥ 1` obeys order 0's homogeneous equations driven by
    /// order `k − 1` alone (order 0 by the track): block Toeplitz, as
    /// [`Tabulable::blocks`] needs.
    fn blocks(&self) -> usize {
        self.system.order + 1
    }

    /// Every order's homogeneous equations are the averaged system's.
    fn invariant_blocks(&self) -> bool {
        self.system.block_basis
    }

    fn units(&mut self) -> &mut UnitStages {
        &mut self.system.stages
    }

    fn output_rows(&self) -> usize {
        self.observables.len() * (self.system.order + 1)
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
        let s = &self.system;
        let orders = s.order + 1;
        let a = zeroed(&mut self.a, orders * s.sys.n_dofs() * lanes);
        let forces = zeroed(&mut self.forces, orders * s.sys.n_wheels() * lanes);
        let scratch = &mut self.scratch[..];
        s.eval(&mut self.cfg, t, side, exc, lanes, u, v, a, forces, scratch);
        s.terms(self.observables, lanes, u, v, a, forces, out);
    }
}

/// The step maps of the perturbation series of order `order` (see
/// [`super::step_map`]): one block lower-triangular map per stride of
/// output intervals over every order's state, for frequencies up to
/// `max_hz`; with `parallel`, tabulated on several threads.
pub fn perturbation_maps(
    sys: &System,
    schedule: &Schedule,
    observables: &[Observable],
    order: usize,
    max_hz: f64,
    parallel: bool,
) -> StepMaps {
    series_maps(sys, schedule, observables, order, max_hz, parallel, true)
}

/// [`perturbation_maps`], in a block basis of the averaged system when
/// `block_basis` and one is well conditioned, else in the natural basis.
fn series_maps(
    sys: &System,
    schedule: &Schedule,
    observables: &[Observable],
    order: usize,
    max_hz: f64,
    parallel: bool,
    block_basis: bool,
) -> StepMaps {
    let (cbar, kbar) = averaged_contact(sys, schedule.grid.end());
    let make = || {
        let series = Series {
            sys,
            avg: AveragedContact::new(&cbar, &kbar),
            order,
            stages: UnitStages::new(sys, schedule.grid.step),
            block_basis,
        };
        let scratch = vec![0.0; series.scratch_rows() * BLOCK];
        UnitSystem::new(sys, series, observables, scratch)
    };
    let method = Method::Perturbation { order };
    tabulate(sys, schedule, make, method, max_hz, parallel)
}

/// [`solve_perturbation`] through the maps of [`perturbation_maps`] (the
/// same results to rounding and the input's interpolation at the nodes);
/// every frequency at most the band's top the maps were tabulated for.
pub fn solve_perturbation_with(
    maps: &StepMaps,
    sys: &System,
    freqs_hz: &[f64],
    observables: &[Observable],
    order: usize,
    times: usize,
) -> (FrfChunk, PerturbationFigures) {
    let lanes = 2 * freqs_hz.len();
    assert_eq!(maps.times(), times, "the maps' output times");
    let mut out = FrfChunk::zeros(freqs_hz, times, observables.len());
    let mut figures = PerturbationFigures::zeros(order, observables.len(), freqs_hz);
    let mut total = vec![0.0; lanes];
    let (u, v) = initial_state(sys, freqs_hz);
    maps.run(
        &HarmonicInput::new(sys, freqs_hz),
        &u,
        &v,
        #[inline(always)]
        |n, rows| {
            let figures = has_terms(n, times).then_some(&mut figures);
            record(rows, n, &mut total, &mut out, figures)
        },
    );
    figures.finish();
    (out, figures)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::testing::paper_system;
    use crate::model::{Observable, Quantity};
    use crate::solve::schedule::TimeGrid;

    /// Over the first crossings, the tabulated maps give the lane solve's
    /// sums and term sizes to rounding: in the block basis on the paper's
    /// case and with 10 modes per span (a larger, worse conditioned basis),
    /// and in the natural basis a refused one falls back to; and at orders
    /// 1 and 0 (two blocks of terms summed between the figures' times, and
    /// one).
    #[test]
    fn maps_reproduce_the_rk4_series() {
        use crate::model::testing::paper_system_on;
        use crate::model::vehicle::{FourAxleParams, Vehicle};
        let paper = paper_system();
        let ten_modes = paper_system_on(Vehicle::four_axle(&FourAxleParams::paper()), 10);
        for (case, sys, basis, order) in [
            ("paper", &paper, true, 2),
            ("10 modes", &ten_modes, true, 2),
            ("paper, natural basis", &paper, false, 2),
            ("paper, order 1", &paper, true, 1),
            ("paper, order 0", &paper, true, 0),
        ] {
            series_matches_lanes(case, sys, basis, order);
        }
    }

    fn series_matches_lanes(case: &str, sys: &System, basis: bool, order: usize) {
        // Past the leading wheel's entry on span 2 (0.5 s): support
        // crossings inside strides, and a short last stride.
        let grid = TimeGrid::new(0.52, 0.001);
        let sch = Schedule::new(grid, 2, &sys.crossing_times(grid.end()));
        let stride = crate::solve::step_map::stride_of(Method::Perturbation { order });
        assert_ne!(grid.steps % stride, 0, "a short last stride");
        assert!(
            (0..grid.steps).any(|n| n % stride != 0 && sch.intervals[n].len() > 2),
            "a crossing inside a stride"
        );
        let obs = vec![
            Observable::Dof {
                dof: 0,
                quantity: Quantity::Acceleration,
            },
            Observable::bridge_point(sys, 0, 0.5, Quantity::Acceleration),
            Observable::ContactForce { wheel: 0 },
        ];
        let freqs: Vec<f64> = (0..5).map(|j| 1.1 + 11.3 * j as f64).collect();
        let (lane, lane_figs) = solve_perturbation(sys, &sch, &freqs, &obs, order);
        let maps = series_maps(sys, &sch, &obs, order, freqs[freqs.len() - 1], true, basis);
        assert_eq!(maps.in_block_basis(), basis, "{case}");
        let (tab, tab_figs) = solve_perturbation_with(&maps, sys, &freqs, &obs, order, grid.len());
        // Per output: the peaks differ by orders of magnitude between outputs.
        for o in 0..obs.len() {
            let rel = lane.max_diff_over_peak(&tab, o);
            assert!(rel <= 1e-10, "{case}, output {o}: {rel:e} of the peak");
        }
        for (a, b) in lane_figs.term_max.iter().zip(&tab_figs.term_max) {
            assert!((a - b).abs() <= 1e-10 * a.abs().max(1e-300), "{a} {b}");
        }
    }

    /// Both solves' figures are each term's largest `|o_k|` over the output
    /// times [`TERMS_EVERY`] steps apart and the last: against the terms
    /// at every output time as the differences of the sums of orders 0, 1
    /// and 2, whose maxima over all output times are larger somewhere (so
    /// that it is the sampling that is checked), on a window whose last
    /// output time is not a multiple of [`TERMS_EVERY`].
    #[test]
    fn figures_are_the_terms_maxima_at_the_sampled_output_times() {
        let sys = paper_system();
        let grid = TimeGrid::new(0.53, 0.001);
        let times = grid.len();
        assert_ne!((times - 1) % TERMS_EVERY, 0, "a last output time between");
        let sch = Schedule::new(grid, 2, &sys.crossing_times(grid.end()));
        let obs = vec![
            Observable::bridge_point(&sys, 0, 0.5, Quantity::Acceleration),
            Observable::ContactForce { wheel: 0 },
        ];
        let freqs: Vec<f64> = (0..4).map(|j| 0.7 + 14.9 * j as f64).collect();
        let sums: Vec<FrfChunk> = (0..=2)
            .map(|k| solve_perturbation(&sys, &sch, &freqs, &obs, k).0)
            .collect();
        let (_, lane_figs) = solve_perturbation(&sys, &sch, &freqs, &obs, 2);
        let maps = perturbation_maps(&sys, &sch, &obs, 2, freqs[3], false);
        let (_, map_figs) = solve_perturbation_with(&maps, &sys, &freqs, &obs, 2, times);
        let mut all_larger = 0;
        for o in 0..obs.len() {
            for k in 0..=2 {
                for j in 0..freqs.len() {
                    let term = |n: usize| match k {
                        0 => sums[0].amplitude(o, n, j).norm(),
                        _ => (sums[k].amplitude(o, n, j) - sums[k - 1].amplitude(o, n, j)).norm(),
                    };
                    let max_of =
                        |ns: &mut dyn Iterator<Item = usize>| ns.map(term).fold(0.0, f64::max);
                    let sampled = max_of(&mut (0..times).filter(|&n| has_terms(n, times)));
                    if max_of(&mut (0..times)) > sampled * (1.0 + 1e-6) {
                        all_larger += 1;
                    }
                    for (solve, figs) in [("lanes", &lane_figs), ("maps", &map_figs)] {
                        let got = figs.term(o, k, j);
                        assert!(
                            (got - sampled).abs() <= 1e-9 * sampled,
                            "{solve}: output {o}, order {k}, frequency {j}: {got} against {sampled}"
                        );
                    }
                }
            }
        }
        assert!(
            all_larger > 0,
            "every output time's maxima are the sampled ones"
        );
    }

    /// Four rows at a time give each row's sum with exactly
    /// [`AveragedContact::product_row`]'s bits: on the paper case's averaged
    /// contact (rows of unequal lengths, a partial last group) and at both
    /// block widths.
    #[test]
    fn interleaved_products_are_the_rows_sums() {
        let sys = paper_system();
        let (cbar, kbar) = averaged_contact(&sys, 2.0);
        let avg = AveragedContact::new(&cbar, &kbar);
        let lens: Vec<usize> = avg.rows.iter().map(|r| r.1.len()).collect();
        assert!(
            !lens.len().is_multiple_of(4),
            "a partial last group: {lens:?}"
        );
        assert!(lens.iter().any(|&l| l != lens[0]), "rows of unequal length");
        fn check<const W: usize>(avg: &AveragedContact) {
            let nd = avg.dofs.len();
            let mut scratch = vec![0.0; avg.scratch_rows() * W];
            for (i, x) in scratch[..2 * nd * W].iter_mut().enumerate() {
                *x = ((i * 7919) % 1013) as f64 / 97.0 - 5.0;
            }
            avg.products_block::<W>(&mut scratch);
            for r in 0..avg.rows.len() {
                let want = avg.product_row::<W>(r, &scratch[..2 * nd * W]);
                let got = avg.product::<W>(r, &scratch);
                for l in 0..W {
                    assert_eq!(got[l].to_bits(), want[l].to_bits(), "row {r} lane {l}");
                }
            }
        }
        check::<BLOCK>(&avg);
        check::<1>(&avg);
    }
}
