//! The perturbation series of the time-dependent FRF (paper Eqs. 15–18), in
//! the y-form of docs/physics.md's "Perturbation method":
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
//! `max_t |o_k|` per order (over every
//! [`TERMS_EVERY`](super::method::TERMS_EVERY)-th output time and the last)
//! so the caller can say so.

use super::averaged::{AveragedContact, averaged_contact};
use super::chunk::FrfChunk;
use super::input::{HarmonicInput, HarmonicStages, StageSource, UnitStages, initial_state};
use super::method::SERIES_LAYOUT;
use super::rk4::{Staged, march};
use super::schedule::Schedule;
use super::step_map::StepMaps;
use super::step_map::cost::{MapCost, StrideCost, StrideShape};
use super::step_map::tabulate::{Tabulable, tabulate};
use crate::lanes::{
    BLOCK, RowSink, StateRows, StoreRows, lane_barrier, per_block, row, scaled, zeroed,
};
use crate::model::{Configuration, Excitation, Observable, Response, System};

/// Whether output time `n` of `times` carries every order's term: the
/// output times the convergence figures read (those the maps keep every
/// term at, and the last).
fn has_terms(n: usize, times: usize) -> bool {
    SERIES_LAYOUT.keeps_terms(n) || n + 1 == times
}

/// How fast the series converges: `max_t |o_k(ω_j, t)|` of every output,
/// order and frequency over the output times
/// [`TERMS_EVERY`](super::method::TERMS_EVERY) steps apart and the last,
/// `term_max[(o * (order + 1) + k) * freqs + j]`.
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
    /// Accelerations of every order on the block `x`, for configuration
    /// `cfg` and track input `exc`, handed to `sink` row by row (order
    /// `k`'s DOF `d` is row `k·n + d`).
    ///
    /// Per order, as in [`System::accelerations_rows`]: the element forces
    /// of `y_k`, the contact forces of `y_{k−1}` (for order 0 the track
    /// input `k_c r + c_c ṙ`) and the differences `y_{k−1} − y_k` go to
    /// `scratch` first, then every row is gathered in registers: internal
    /// forces, averaged-contact product, contact or track term, `1/M`.
    /// Per lane that is the order of operations of a scatter over the same
    /// terms, term by term.
    #[inline(always)]
    fn rows_block<const W: usize>(
        &self,
        cfg: &Configuration,
        exc: Excitation<'_>,
        x: StateRows<'_>,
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
            let xk = x.from_row(k * n);
            let prev = (k > 0).then(|| x.from_row((k - 1) * n));
            sys.elements().forces_block::<W>(xk.u, xk.v, x.stride, ef);
            match prev {
                None => sys.track_rows_block::<W>(exc, x.first, cf),
                Some(p) => sys.contact_rows_block::<W>(cfg, Excitation::NONE, p, cf, W),
            }
            self.avg
                .differences_block::<W>(prev.map(|p| (p.u, p.v)), xk.u, xk.v, x.stride, diff);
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
                let (y, yd) = (xk.u_row::<W>(q), xk.v_row::<W>(q));
                let mut t = [0.0; W];
                for l in 0..W {
                    t[l] -= mode.stiffness.mul_add(y[l], mode.damping * yd[l]);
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
        if let Some(r) = self.avg.row_of(d) {
            let acc = self.avg.product::<W>(r, diff);
            for l in 0..W {
                t[l] += acc[l];
            }
        }
    }

    /// Accelerations of every order for every lane into `a` (stride
    /// `lanes`), compiled for AVX-512 or AVX2 with FMA when the CPU has
    /// them ([`crate::lanes::widest`]).
    fn accelerations_into(
        &self,
        cfg: &Configuration,
        exc: Excitation<'_>,
        x: StateRows<'_>,
        a: &mut [f64],
        scratch: &mut [f64],
    ) {
        let (rows, lanes) = (self.block_scratch_rows(), x.stride);
        crate::lanes::widest(
            #[inline(always)]
            || {
                per_block!(lanes, |first, W| {
                    let mut store = StoreRows::new(&mut a[first..], lanes);
                    let scratch = &mut scratch[..rows * W];
                    self.rows_block::<W>(cfg, exc, x.block(first), scratch, &mut store)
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
        // `rows_block` reads every wheel's contact row: a narrowed
        // configuration would leave some stale.
        assert_eq!(
            self.stages.stage(k).0.live.wheels.len(),
            self.sys.n_wheels(),
            "the series forms every row"
        );
    }

    fn scratch_rows(&self) -> usize {
        self.block_scratch_rows()
    }

    #[inline(always)]
    fn accelerations<const W: usize>(
        &self,
        k: usize,
        x: StateRows<'_>,
        scratch: &mut [f64],
        sink: &mut impl RowSink<W>,
    ) {
        let (cfg, exc) = self.stages.stage(k);
        self.rows_block::<W>(cfg, exc, x, scratch, sink);
    }
}

/// The series' outputs and their work space at an output time: the
/// configuration, every order's accelerations and contact forces, and the
/// kernel's scratch rows.
struct SeriesOutputs<'a> {
    observables: &'a [Observable],
    cfg: Configuration,
    a: Vec<f64>,
    forces: Vec<f64>,
    scratch: Vec<f64>,
}

impl<'a> SeriesOutputs<'a> {
    fn new<I>(series: &Series<'_, I>, observables: &'a [Observable]) -> Self {
        SeriesOutputs {
            observables,
            cfg: series.sys.new_configuration(),
            a: Vec::new(),
            forces: Vec::new(),
            scratch: vec![0.0; series.block_scratch_rows() * BLOCK],
        }
    }

    /// Each output's order-k term for every lane of `x` ([`StateRows::all`]
    /// over every order's rows) at time `t` (configured at `side`, track
    /// input `exc`) into `out[(o * (order + 1) + k) * lanes + l]`: from the
    /// accelerations of every order and the order-k part of each dynamic
    /// contact force `F_k = k_c δ_k + c_c δ̇_k` (the track term belongs to
    /// order 0).
    fn terms<I>(
        &mut self,
        series: &Series<'_, I>,
        t: f64,
        side: f64,
        exc: Excitation<'_>,
        x: StateRows<'_>,
        out: &mut [f64],
    ) {
        let sys = series.sys;
        let (orders, lanes) = (series.order + 1, x.stride);
        let b = sys.n_dofs() * lanes;
        let nf = sys.n_wheels() * lanes;
        sys.configure(t, side, &mut self.cfg);
        let a = zeroed(&mut self.a, orders * b);
        let forces = zeroed(&mut self.forces, orders * nf);
        series.accelerations_into(&self.cfg, exc, x, a, &mut self.scratch);
        for k in 0..orders {
            let exc = if k == 0 { exc } else { Excitation::NONE };
            let xk = StateRows::all(&x.u[k * b..(k + 1) * b], &x.v[k * b..(k + 1) * b], lanes);
            let fk = &mut forces[k * nf..(k + 1) * nf];
            sys.contact_forces(&self.cfg, exc, xk, fk);
        }
        let rows = out.chunks_exact_mut(lanes);
        let pairs = self
            .observables
            .iter()
            .flat_map(|obs| (0..orders).map(move |k| (obs, k)));
        for ((obs, k), row) in pairs.zip(rows) {
            let blk = k * b..(k + 1) * b;
            let r = Response {
                u: &x.u[blk.clone()],
                v: &x.v[blk.clone()],
                a: &a[blk],
                forces: &forces[k * nf..(k + 1) * nf],
                lanes,
                cfg: &self.cfg,
            };
            obs.evaluate(sys, r, false, row);
        }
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
    let lanes = 2 * freqs_hz.len();
    let b = sys.n_dofs() * lanes;
    let (cbar, kbar) = averaged_contact(sys, schedule.grid.end());
    let mut series = Series {
        sys,
        avg: AveragedContact::new(&cbar, &kbar),
        order,
        stages: HarmonicStages::new(sys, freqs_hz),
        block_basis: false,
    };
    let mut outputs = SeriesOutputs::new(&series, observables);
    let mut u = vec![0.0; (order + 1) * b];
    let mut v = vec![0.0; (order + 1) * b];
    let (u0, v0) = initial_state(sys, freqs_hz);
    u[..b].copy_from_slice(&u0);
    v[..b].copy_from_slice(&v0);

    let mut out = FrfChunk::zeros(freqs_hz, schedule.grid.len(), observables.len());
    let mut figures = PerturbationFigures::zeros(order, observables.len(), freqs_hz);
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
            let x = StateRows::all(u, v, lanes);
            outputs.terms(s, t, side, exc, x, &mut rows);
            let figures = has_terms(step, schedule.grid.len()).then_some(&mut figures);
            record(&rows, step, &mut total, &mut out, figures);
        },
    );
    figures.finish();
    (out, figures)
}

/// Sums each output's order terms (`rows`, the layout of
/// [`SeriesOutputs::terms`]) into `out` at output time `n` and, with `figures`,
/// keeps each term's largest `|o_k|²` there (the root is taken by
/// [`PerturbationFigures::finish`]). Rows of one sum per output (the maps'
/// output times between [`TERMS_EVERY`](super::method::TERMS_EVERY)) are a
/// sum of one term. Inlined into its callers, so that in the maps' dispatched stepping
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

/// The perturbation series on unit inputs, its order terms the outputs:
/// what [`perturbation_maps`] tabulates.
struct SeriesUnits<'a> {
    series: Series<'a, UnitStages>,
    outputs: SeriesOutputs<'a>,
}

impl<'a> Tabulable for SeriesUnits<'a> {
    type System = Series<'a, UnitStages>;

    fn staged(&mut self) -> &mut Self::System {
        &mut self.series
    }

    fn dofs(&self) -> usize {
        (self.series.order + 1) * self.series.sys.n_dofs()
    }

    /// Every order `k ≥ 1` obeys order 0's homogeneous equations driven by
    /// order `k − 1` alone (order 0 by the track): block Toeplitz, as
    /// [`Tabulable::blocks`] needs.
    fn blocks(&self) -> usize {
        self.series.order + 1
    }

    /// Every order's homogeneous equations are the averaged system's.
    fn invariant_blocks(&self) -> bool {
        self.series.block_basis
    }

    fn units(&mut self) -> &mut UnitStages {
        &mut self.series.stages
    }

    fn output_rows(&self) -> usize {
        self.outputs.observables.len() * (self.series.order + 1)
    }

    fn outputs(
        &mut self,
        t: f64,
        side: f64,
        exc: Excitation<'_>,
        x: StateRows<'_>,
        out: &mut [f64],
    ) {
        self.outputs.terms(&self.series, t, side, exc, x, out);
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
        let outputs = SeriesOutputs::new(&series, observables);
        SeriesUnits { series, outputs }
    };
    tabulate(sys, schedule, make, SERIES_LAYOUT, max_hz, parallel)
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

/// What a stride of the perturbation series' maps of order `order`
/// costs. The series of order `K` couples every state through `C̄, K̄`: its
/// maps are block lower-triangular over the `K + 1` orders, about
/// `(2n)²(K+1)(K+2)/2` multiply–adds per lane plus the inputs and the
/// inner output rows (every order's where the layout keeps them, else
/// their sums), against about `20·n` per order and RK4 stage for the lane
/// kernel. The order-to-same-order blocks are shared by the strides, so
/// they are stored once. Its tabulation runs block 0's `2n` unit states
/// (the orders' blocks are shifted copies of order 0's) and a piece's unit
/// inputs.
pub(crate) struct SeriesCost {
    pub order: usize,
}

impl MapCost for SeriesCost {
    fn stride_cost(&self, sys: &System, s: &StrideShape<'_>) -> StrideCost {
        let n = sys.n_dofs();
        let (m, k) = (2.0 * n as f64, (self.order + 1) as f64);
        let kept = (s.intervals.start + 1..s.intervals.end)
            .filter(|&n| SERIES_LAYOUT.keeps_terms(n))
            .count() as f64;
        let rows = kept * k + (s.inner - kept);
        let inner_rows = rows * s.outputs * (k * m + s.inner_inputs);
        StrideCost {
            dense: m * m * k * (k + 1.0) / 2.0 + k * m * s.inputs + inner_rows,
            stored: m * m * k * (k - 1.0) / 2.0 + k * m * s.inputs + inner_rows,
            sparse: s.stages * k * 20.0 * n as f64,
            tab_lanes: m + s.piece_inputs,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::testing::paper_system;
    use crate::model::{Observable, Quantity};
    use crate::solve::method::{Method, TERMS_EVERY};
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
        let stride = Method::Perturbation { order }.map_layout().stride;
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
}
