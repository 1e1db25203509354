//! Tabulating a method's step maps: RK4 itself, run on unit states and
//! unit inputs ([`Tabulable`]), gives every column of a stride's map.
//!
//! A stride is tabulated in pieces of a few output intervals (the lanes of
//! an RK4 run are one per basis state and per wheel and stage time of the
//! piece), folded onto the stride's input nodes and composed. The output
//! rows at the output times inside a piece are made as RK4 passes them.
//! [`Frame`] holds what every stride reads (the schedule cut into strides,
//! the state's shape); [`Tabulation`] adds the block basis and the output
//! maps' unit lanes. Each thread has its own [`Worker`] (system,
//! integrator, buffers and pool of tiles), and the threads claim strides
//! one at a time ([`spread`]).

use nalgebra::DMatrix;
use std::f64::consts::PI;
use std::ops::Range;

use super::block_basis::BlockBasis;
use super::compose::{
    Stacking, chain, compose_rows, drop_between_clusters, rows_to_basis, shifted_map, shifted_row,
    summed_terms, unit_states_into,
};
use super::layout::{MapLayout, offset_patterns, padded, stride_nodes, strides};
use super::maps::{StepMap, StepMaps};
use super::nodes;
use super::packed::{Interner, MAX_POOLS, Packed, Pool, Pools, components, rows_by_blocks};
use crate::lanes::{Lines, StateRows, zeroed};
use crate::model::{Excitation, System};
use crate::solve::input::UnitStages;
use crate::solve::rk4::{Rk4, Staged};
use crate::solve::schedule::{Schedule, TIME_TOL, stage_index, stage_times};

/// A harmonic-input system whose maps [`tabulate`] can tabulate: a
/// [`Staged`] system driven by [`UnitStages`], with its outputs.
pub(crate) trait Tabulable {
    type System: Staged;
    /// The system RK4 advances.
    fn staged(&mut self) -> &mut Self::System;
    /// DOFs of the (stacked) state.
    fn dofs(&self) -> usize;
    /// Equal blocks the stacked state is made of (its orders). The system
    /// must be block lower-triangular Toeplitz over them: block `k` obeys
    /// the same homogeneous equations as block 0, driven only by block
    /// `k − 1` and (block 0 only) by the track. The response to a unit
    /// state in block `b` is then that to the same unit state in block 0
    /// moved down by `b` blocks, so only block 0 is integrated; and a
    /// map's columns are tiled by block, so that blocks equal in every
    /// interval are stored once.
    fn blocks(&self) -> usize {
        1
    }
    fn units(&mut self) -> &mut UnitStages;
    /// Whether each block's homogeneous equations are time-invariant (the
    /// perturbation series' averaged system), so that one basis
    /// ([`BlockBasis`]) makes the order-to-same-order blocks of every map
    /// block diagonal.
    fn invariant_blocks(&self) -> bool {
        false
    }
    /// Rows of [`Self::outputs`]: with several [`Self::blocks`], groups of
    /// that many, row `k` of a group the same output's block-`k` term. The
    /// output rows must be block Toeplitz as the state is: row `k` reads
    /// blocks `k` and `k − 1` through the same coefficients for every `k`
    /// (and the track only at `k = 0`), so that the rows' response to
    /// block 0's states gives them all.
    fn output_rows(&self) -> usize;
    /// The outputs of every lane of `x` ([`StateRows::all`]) at output time
    /// `t` (configured at `side`) into `out[row * lanes + l]`, the track
    /// input of lane `l` being `exc`'s (`r`, `ṙ`).
    fn outputs(
        &mut self,
        t: f64,
        side: f64,
        exc: Excitation<'_>,
        x: StateRows<'_>,
        out: &mut [f64],
    );
}

/// A tabulating thread's system, integrator and buffers.
struct Worker<S> {
    system: S,
    rk: Rk4,
    u: Lines,
    v: Lines,
    m: Vec<f64>,
    /// `m` with its inputs folded onto the stride's nodes.
    folded: Vec<f64>,
    /// One row of the map to the state at an inner output time.
    row: Vec<f64>,
    /// A block's rows in the basis, before they replace the natural ones.
    basis_rows: Vec<f64>,
    /// The output rows of the output maps' unit lanes at one output time.
    out_rows: Vec<f64>,
    /// The tiles of the map being packed, before they join `interner`'s.
    local: Pool,
    interner: Interner,
}

impl<S: Tabulable> Worker<S> {
    /// Thread `id`'s worker for `system` (of `dofs` DOFs).
    fn new(mut system: S, dofs: usize, id: usize) -> Self {
        let scratch_rows = system.staged().scratch_rows();
        Worker {
            system,
            rk: Rk4::new(dofs, scratch_rows),
            u: Lines::default(),
            v: Lines::default(),
            m: Vec::new(),
            folded: Vec::new(),
            row: Vec::new(),
            basis_rows: Vec::new(),
            out_rows: Vec::new(),
            local: Pool::default(),
            interner: Interner::new(id),
        }
    }

    /// `packed` (packed into [`Self::local`]) with its tiles in this
    /// thread's pool.
    fn intern(&mut self, packed: Packed) -> Packed {
        let p = self.interner.intern(packed, &self.local);
        self.local.clear();
        p
    }
}

/// Output intervals and their distinct stage times: a piece of a stride,
/// or a whole stride.
struct Piece<'a> {
    intervals: Range<usize>,
    times: &'a [f64],
}

/// One stride of output intervals and the times its map takes the input at.
struct Stride {
    intervals: Range<usize>,
    /// Its distinct stage times.
    times: Vec<f64>,
    /// `t_n` of its first output interval.
    start: f64,
    /// Its input times as offsets from `start`: its Chebyshev nodes where
    /// they are fewer than its stage times (`folded`), else those.
    offsets: Vec<f64>,
    folded: bool,
    /// Its offsets' index among the distinct patterns of offsets.
    pattern: usize,
}

impl Stride {
    /// The weights that take the stage-time columns `ts_p` of one of its
    /// pieces onto its input columns: the nodes' Lagrange weights, or
    /// (stage times kept) one onto the same stage time's column.
    fn weights(&self, ts_p: &[f64], tol: f64) -> Vec<f64> {
        let k_in = self.offsets.len();
        match self.folded {
            true => {
                let taus: Vec<f64> = ts_p.iter().map(|&t| t - self.start).collect();
                nodes::lagrange(&self.offsets, &taus)
            }
            false => {
                let mut l = vec![0.0; ts_p.len() * k_in];
                for (j, &t) in ts_p.iter().enumerate() {
                    let c = stage_index(&self.times, t, tol)
                        .expect("a piece's stage time is its stride's");
                    l[j * k_in + c] = 1.0;
                }
                l
            }
        }
    }
}

/// `rows` rows of the map `m` (`states` state columns, then a piece's
/// stage-time columns) with their input columns folded by `folding`, into
/// `m` (its old buffer left in `spare`); `m` unchanged without a folding.
fn fold_onto_nodes(
    folding: Option<&nodes::Folding>,
    m: &mut Vec<f64>,
    rows: usize,
    states: usize,
    spare: &mut Vec<f64>,
) {
    if let Some(f) = folding {
        f.apply(m, rows, states, spare);
        std::mem::swap(m, spare);
    }
}

/// What every stride's tabulation reads: the schedule cut into strides,
/// the stacked state's shape, and the column blocks the maps are tiled by.
struct Frame<'a> {
    schedule: &'a Schedule,
    layout: MapLayout,
    stacking: Stacking,
    states: usize,
    wheels: usize,
    /// Rows of the outputs at an output time that keeps every term.
    output_rows: usize,
    tol: f64,
    strides: Vec<Stride>,
    /// The distinct input-time offsets of the strides.
    patterns: Vec<Vec<f64>>,
    /// Input columns of the longest stride's map.
    max_inputs: usize,
    /// A step map's operand rows: its columns' own.
    identity: Vec<u32>,
    /// Tile blocks of a step map's columns: state `c`'s block, the inputs
    /// after all.
    block: Vec<u32>,
}

impl<'a> Frame<'a> {
    fn new(
        sys: &System,
        schedule: &'a Schedule,
        layout: MapLayout,
        stacking: Stacking,
        output_rows: usize,
        max_hz: f64,
    ) -> Self {
        let states = 2 * stacking.dofs;
        let wheels = sys.n_wheels();
        let step = schedule.grid.step;
        let tol = TIME_TOL * step;
        let max_omega = 2.0 * PI * max_hz;
        // The nodes' offsets are computed as such, not as differences of
        // absolute times, so that the maps fold onto the very offsets the
        // run rotates the input by.
        let mut strides: Vec<Stride> = strides(schedule, layout.stride, tol)
            .into_iter()
            .map(|(r, ts)| {
                let start = schedule.grid.time(r.start);
                let (offsets, folded) = match stride_nodes(max_omega, &r, step, ts.len()) {
                    Some(k) => (nodes::chebyshev(k, r.len() as f64 * step), true),
                    None => (ts.iter().map(|&t| t - start).collect(), false),
                };
                Stride {
                    intervals: r,
                    times: ts,
                    start,
                    offsets,
                    folded,
                    pattern: 0,
                }
            })
            .collect();
        let offsets: Vec<Vec<f64>> = strides.iter().map(|s| s.offsets.clone()).collect();
        let (patterns, pattern_of) = offset_patterns(&offsets, tol);
        for (s, p) in strides.iter_mut().zip(pattern_of) {
            s.pattern = p;
        }
        let max_inputs = offsets.iter().map(Vec::len).max().unwrap_or(0) * wheels;
        let n_blocks = stacking.blocks();
        let block = (0..states + max_inputs)
            .map(|c| match c < states {
                true => stacking.block_of(c) as u32,
                false => n_blocks as u32,
            })
            .collect();
        Frame {
            schedule,
            layout,
            stacking,
            states,
            wheels,
            output_rows,
            tol,
            strides,
            patterns,
            max_inputs,
            identity: (0..(states + max_inputs) as u32).collect(),
            block,
        }
    }

    /// The dense map of `piece` in `basis` (the natural one without) into
    /// `w.m`; returns its columns. At each output time inside it (and with
    /// `with_end` at its end), the `k`-th, calls `at_inner(w, k, lanes)`
    /// with the map to the state there in the worker's lanes `w.u`, `w.v`
    /// (`lanes` of them, rows in the natural coordinates and columns in
    /// `basis`: [`shifted_row`]).
    fn dense_map<S: Tabulable>(
        &self,
        w: &mut Worker<S>,
        piece: &Piece<'_>,
        basis: Option<&BlockBasis>,
        with_end: bool,
        at_inner: &mut dyn FnMut(&mut Worker<S>, usize, usize),
    ) -> usize {
        let (stacking, wheels, ts) = (self.stacking, self.wheels, piece.times);
        let n_cols = self.states + ts.len() * wheels;
        let units = 2 * stacking.per;
        let lanes = padded(units + ts.len() * wheels);
        let used = units + ts.len() * wheels;
        w.system.units().reset(lanes, units, ts);
        unit_states_into(stacking, basis.map(|b| &b.v), lanes, &mut w.u, &mut w.v);
        let len = piece.intervals.len();
        for (k, n) in piece.intervals.clone().enumerate() {
            if k > 0 {
                at_inner(w, k, lanes);
            }
            for &sub in &self.schedule.intervals[n] {
                // An input lane is at rest until its stage time: the
                // substep moves the lanes of the inputs up to its end.
                let last = stage_index(ts, sub.t + sub.h, self.tol)
                    .expect("every stage time is one of the stride's");
                let active = padded(units + (last + 1) * wheels);
                w.rk.step_first(w.system.staged(), sub, active, lanes, &mut w.u, &mut w.v);
            }
        }
        if with_end {
            at_inner(w, len, lanes);
        }
        if let Some(b) = basis {
            rows_to_basis(
                b,
                stacking,
                lanes,
                used,
                &mut w.u,
                &mut w.v,
                &mut w.basis_rows,
            );
        }
        shifted_map(&w.u, &w.v, stacking, lanes, n_cols, &mut w.m);
        if let Some(b) = basis {
            drop_between_clusters(b, stacking, n_cols, &mut w.m);
        }
        n_cols
    }

    /// The basis of block 0's map over the first plain interval (its
    /// substeps not cut by a crossing): the order-to-same-order blocks of
    /// any interval share it, and this one is the typical step.
    fn block_basis<S: Tabulable>(&self, w: &mut Worker<S>) -> Option<BlockBasis> {
        let intervals = &self.schedule.intervals;
        let n = (0..intervals.len())
            .find(|&n| intervals[n].len() == self.schedule.substeps)
            .unwrap_or(0);
        let ts = stage_times(&intervals[n], self.tol);
        let piece = Piece {
            intervals: n..n + 1,
            times: &ts,
        };
        let n_cols = self.dense_map(w, &piece, None, false, &mut |_, _, _| {});
        let s = self.stacking;
        let at = |i, j| w.m[s.coordinate_row(0, i) * n_cols + s.coordinate_row(0, j)];
        BlockBasis::new(&DMatrix::from_fn(2 * s.per, 2 * s.per, at))
    }
}

/// The output maps' unit lanes: block 0's basis states, then one unit
/// track input per wheel, the same at every output time. The output rows
/// are block Toeplitz ([`Tabulable::output_rows`]): block 0's states give
/// every block's columns.
struct OutputUnits {
    /// Unit states (lanes before the inputs).
    units: usize,
    /// Columns of an output time's rows: the states, then the wheels' inputs.
    cols: usize,
    lanes: usize,
    u: Lines,
    v: Lines,
    /// With a basis, the unit states of the natural coordinates, which the
    /// inner output times' rows meet maps in.
    natural: Option<(Lines, Lines)>,
    r: Vec<f64>,
    zero: Vec<f64>,
    /// Operand rows of the output maps' columns in the stepping's buffers:
    /// the states, then the inputs at the output time.
    op_of: Vec<u32>,
    /// Tile blocks of the output maps' columns.
    block: Vec<u32>,
}

impl OutputUnits {
    fn new(frame: &Frame<'_>, basis: Option<&BlockBasis>) -> Self {
        let (stacking, states, wheels) = (frame.stacking, frame.states, frame.wheels);
        let units = 2 * stacking.per;
        let lanes = padded(units + wheels);
        let (mut u, mut v) = (Lines::default(), Lines::default());
        unit_states_into(stacking, basis.map(|b| &b.v), lanes, &mut u, &mut v);
        let natural = basis.map(|_| {
            let (mut u, mut v) = (Lines::default(), Lines::default());
            unit_states_into(stacking, None, lanes, &mut u, &mut v);
            (u, v)
        });
        let mut r = vec![0.0; wheels * lanes];
        for i in 0..wheels {
            r[i * lanes + units + i] = 1.0;
        }
        let first_output_input = (states + frame.max_inputs) as u32;
        let op_of = (0..states as u32)
            .chain((0..wheels as u32).map(|i| first_output_input + i))
            .collect();
        let block = frame.block[..states]
            .iter()
            .copied()
            .chain(std::iter::repeat_n(stacking.blocks() as u32, wheels))
            .collect();
        OutputUnits {
            units,
            cols: states + wheels,
            lanes,
            u,
            v,
            natural,
            r,
            zero: vec![0.0; wheels * lanes],
            op_of,
            block,
        }
    }
}

/// One tabulated item: a stride's maps or an output time's rows.
enum Tabulated {
    Step(StepMap),
    Output(Packed),
}

/// What the workers share: the frame, the block basis (if any) and the
/// output maps' unit lanes.
struct Tabulation<'a> {
    frame: Frame<'a>,
    basis: Option<BlockBasis>,
    out: OutputUnits,
}

impl Tabulation<'_> {
    /// Output time `n`'s rows, dense: the state's columns (in the basis, or
    /// with `natural` in the natural coordinates), then the track input at
    /// `t_n` of each wheel. Row `r`, its output's block-`k` term, takes
    /// block `j ≤ k`'s columns from the row `j` above it on block 0's
    /// states.
    fn output_dense<S: Tabulable>(&self, w: &mut Worker<S>, n: usize, natural: bool) -> Vec<f64> {
        let (f, o) = (&self.frame, &self.out);
        let (n_cols, lanes, output_rows) = (o.cols, o.lanes, f.output_rows);
        let exc = Excitation {
            r: Some(&o.r),
            r_dot: Some(&o.zero),
            stride: lanes,
            static_loads: false,
        };
        let out = zeroed(&mut w.out_rows, output_rows * lanes);
        let t = f.schedule.grid.time(n);
        let (u, v) = match (natural, &o.natural) {
            (true, Some((u, v))) => (u, v),
            _ => (&o.u, &o.v),
        };
        let x = StateRows::all(u, v, lanes);
        w.system.outputs(t, f.schedule.output_side(n), exc, x, out);
        let n_blocks = f.stacking.blocks();
        let mut m = vec![0.0; output_rows * n_cols];
        for (r, row) in m.chunks_exact_mut(n_cols).enumerate() {
            for j in 0..=r % n_blocks {
                let src = &out[(r - j) * lanes..][..o.units];
                for (c, &x) in src.iter().enumerate() {
                    row[f.stacking.coordinate_row(j, c)] = x;
                }
            }
            row[f.states..].copy_from_slice(&out[r * lanes + o.units..][..f.wheels]);
        }
        m
    }

    /// Output time `n` inside a stride, from the state at the start of the
    /// piece of stage times `ts` it falls in and that piece's inputs: its
    /// rows times the map to the state at `t_n` (in the worker's `lanes`
    /// lanes, [`shifted_row`]'s rows), and its track input the piece's
    /// input at `t_n`. Rows in the natural coordinates, whatever the
    /// basis: the output rows read only a few of them. The rows are every
    /// block's terms where the layout keeps them, else each output's sum
    /// over the blocks, summed before the composition so that its map
    /// reads each state once per output instead of once per term.
    fn inner_dense<S: Tabulable>(
        &self,
        w: &mut Worker<S>,
        n: usize,
        ts: &[f64],
        lanes: usize,
    ) -> (Vec<f64>, usize) {
        let f = &self.frame;
        let (states, wheels, out_cols) = (f.states, f.wheels, self.out.cols);
        let n_blocks = f.stacking.blocks();
        let mut o = self.output_dense(w, n, true);
        let rows = match n_blocks > 1 && !f.layout.keeps_terms(n) {
            true => {
                o = summed_terms(&o, n_blocks, out_cols);
                f.output_rows / n_blocks
            }
            false => f.output_rows,
        };
        let j = stage_index(ts, f.schedule.grid.time(n), f.tol)
            .expect("an inner output time is a stage time of its stride");
        let cols = states + ts.len() * wheels;
        let mut m = vec![0.0; rows * cols];
        let (u, v, stacking) = (&w.u, &w.v, f.stacking);
        let to_n = |s: usize, dst: &mut [f64]| shifted_row(u, v, stacking, lanes, s, dst);
        let row_buf = zeroed(&mut w.row, cols);
        compose_rows(&o, rows, out_cols, states, to_n, row_buf, &mut m);
        for r in 0..rows {
            let row = &mut m[r * cols..(r + 1) * cols];
            for k in 0..wheels {
                row[states + j * wheels + k] += o[r * out_cols + states + k];
            }
        }
        (m, rows)
    }

    /// Stride `i`'s map and the output rows inside it, composed from its
    /// pieces' maps folded onto its input columns.
    fn stride_map<S: Tabulable>(&self, w: &mut Worker<S>, i: usize) -> StepMap {
        let f = &self.frame;
        let (states, wheels, stacking, tol) = (f.states, f.wheels, f.stacking, f.tol);
        let stride = &f.strides[i];
        let (ivs, ts) = (stride.intervals.clone(), &stride.times[..]);
        let k_in = stride.offsets.len();
        let n_cols = states + k_in * wheels;
        let piece_len = f.layout.piece;
        let pieces: Vec<Range<usize>> = ivs
            .clone()
            .step_by(piece_len)
            .map(|n| n..(n + piece_len).min(ivs.end))
            .collect();
        let mut acc: Option<Vec<f64>> = None;
        let mut inner_rows: Vec<(Vec<f64>, usize)> = Vec::new();
        for (p, piece) in pieces.iter().enumerate() {
            let last = p + 1 == pieces.len();
            // A lone piece is the stride: its own stage times, its fold.
            let own;
            let ts_p: &[f64] = match pieces.len() {
                1 => ts,
                _ => {
                    own = stage_times(&f.schedule.intervals[piece.clone()].concat(), tol);
                    &own
                }
            };
            // A lone piece keeps its stage times unless the nodes are fewer.
            let folding = (pieces.len() > 1 || stride.folded)
                .then(|| nodes::Folding::new(&stride.weights(ts_p, tol), k_in, wheels));
            let fold = |m: &mut Vec<f64>, rows: usize, spare: &mut Vec<f64>| {
                fold_onto_nodes(folding.as_ref(), m, rows, states, spare)
            };
            // The output rows at the piece's inner times (and at its end
            // unless it is the last), made as the tabulation passes them.
            let mut at_inner = |w: &mut Worker<S>, k: usize, lanes: usize| {
                let (mut m, rows) = self.inner_dense(w, piece.start + k, ts_p, lanes);
                fold(&mut m, rows, &mut w.folded);
                if let Some(a) = &acc {
                    chain(&m, a, rows, n_cols, stacking, false, &mut w.folded);
                    std::mem::swap(&mut m, &mut w.folded);
                }
                inner_rows.push((m, rows));
            };
            let piece = Piece {
                intervals: piece.clone(),
                times: ts_p,
            };
            f.dense_map(w, &piece, self.basis.as_ref(), !last, &mut at_inner);
            let mut m = std::mem::take(&mut w.m);
            fold(&mut m, states, &mut w.folded);
            acc = Some(match acc.take() {
                Some(a) => {
                    chain(&m, &a, states, n_cols, stacking, true, &mut w.folded);
                    w.m = m;
                    std::mem::replace(&mut w.folded, a)
                }
                None => m,
            });
        }
        w.m = acc.expect("a stride has a piece");
        let groups = components(&w.m, states, n_cols);
        let packed = Packed::new(&w.m, n_cols, &f.identity, &groups, &f.block, &mut w.local);
        let map = w.intern(packed);
        let inner = inner_rows
            .iter()
            .map(|(m, rows)| {
                let groups = rows_by_blocks(m, *rows, n_cols, &f.block);
                let packed = Packed::new(m, n_cols, &f.identity, &groups, &f.block, &mut w.local);
                w.intern(packed)
            })
            .collect();
        StepMap {
            pattern: stride.pattern,
            map,
            inner,
        }
    }

    /// The output rows at output time `n`, packed.
    fn output_map<S: Tabulable>(&self, w: &mut Worker<S>, n: usize) -> Packed {
        let o = &self.out;
        let m = self.output_dense(w, n, false);
        let groups = rows_by_blocks(&m, self.frame.output_rows, o.cols, &o.block);
        let packed = Packed::new(&m, o.cols, &o.op_of, &groups, &o.block, &mut w.local);
        w.intern(packed)
    }
}

/// `[work(w, 0), …, work(w, n − 1)]` on `threads` scoped threads, each with
/// its own state `init(k)` (`k` the thread's number, from 0), items claimed
/// one at a time from a shared counter: an item is a whole stride's maps,
/// so a batch of them would leave the other threads idle at the end.
/// Returns the items' results and `finish` of every thread's state, in
/// thread order.
///
/// Plain threads, not rayon: a caller may tabulate inside a rayon job while
/// other jobs of the same pool wait for the result, and a rayon join here
/// could run one of those waiting jobs on this thread (a deadlock).
fn spread<W, T: Send, F: Send>(
    threads: usize,
    n: usize,
    init: impl Fn(usize) -> W + Sync,
    work: impl Fn(&mut W, usize) -> T + Sync,
    finish: impl Fn(W) -> F + Sync,
) -> (Vec<T>, Vec<F>) {
    use std::sync::atomic::{AtomicUsize, Ordering};
    let next = AtomicUsize::new(0);
    let run = |k: usize| {
        let mut w = init(k);
        let mut done = Vec::new();
        loop {
            let i = next.fetch_add(1, Ordering::Relaxed);
            if i >= n {
                break (done, finish(w));
            }
            done.push((i, work(&mut w, i)));
        }
    };
    let parts: Vec<(Vec<(usize, T)>, F)> = if threads <= 1 {
        vec![run(0)]
    } else {
        std::thread::scope(|s| {
            let helpers: Vec<_> = (1..threads).map(|k| s.spawn(move || run(k))).collect();
            let mut parts = vec![run(0)];
            for h in helpers {
                parts.push(h.join().expect("a tabulating thread does not panic"));
            }
            parts
        })
    };
    let (done, finished): (Vec<_>, Vec<F>) = parts.into_iter().unzip();
    let mut all: Vec<(usize, T)> = done.into_iter().flatten().collect();
    all.sort_by_key(|(i, _)| *i);
    (all.into_iter().map(|(_, t)| t).collect(), finished)
}

/// Tabulates the step and output maps of the system `make` makes (one per
/// worker) over `schedule`, laid out as `layout`, for frequencies up to
/// `max_hz`; with `parallel`, on as many threads as the current rayon pool
/// has (at most [`MAX_POOLS`]).
pub(crate) fn tabulate<S: Tabulable>(
    sys: &System,
    schedule: &Schedule,
    make: impl Fn() -> S + Sync,
    layout: MapLayout,
    max_hz: f64,
    parallel: bool,
) -> StepMaps {
    let probe = make();
    let (dofs, output_rows) = (probe.dofs(), probe.output_rows());
    let stacking = Stacking {
        dofs,
        per: dofs / probe.blocks(),
    };
    let invariant = probe.invariant_blocks();
    drop(probe);
    let frame = Frame::new(sys, schedule, layout, stacking, output_rows, max_hz);
    let n_steps = schedule.intervals.len();
    let basis = match invariant && n_steps > 0 {
        true => frame.block_basis(&mut Worker::new(make(), dofs, 0)),
        false => None,
    };
    let out = OutputUnits::new(&frame, basis.as_ref());
    let tab = Tabulation { frame, basis, out };
    let n_strides = tab.frame.strides.len();
    let threads = if parallel {
        rayon::current_num_threads().min(MAX_POOLS)
    } else {
        1
    };
    // The output times at the strides' starts and the last.
    let outer: Vec<usize> = tab
        .frame
        .strides
        .iter()
        .map(|s| s.intervals.start)
        .chain(std::iter::once(n_steps))
        .collect();
    let init = |id: usize| Worker::new(make(), dofs, id);
    let work = |w: &mut Worker<S>, i: usize| match i < n_strides {
        true => Tabulated::Step(tab.stride_map(w, i)),
        false => Tabulated::Output(tab.output_map(w, outer[i - n_strides])),
    };
    let (tabulated, pools) = spread(threads, n_strides + outer.len(), init, work, |w| {
        w.interner.pool
    });
    let (mut steps, mut outputs) = (Vec::new(), Vec::new());
    for t in tabulated {
        match t {
            Tabulated::Step(s) => steps.push(s),
            Tabulated::Output(o) => outputs.push(o),
        }
    }
    let Tabulation { frame, basis, .. } = tab;
    StepMaps {
        stacking,
        v_inv: basis.map(|b| b.v_inv),
        wheels: frame.wheels,
        max_inputs: frame.max_inputs,
        output_rows,
        patterns: frame.patterns,
        steps,
        outputs,
        pool: Pools(pools),
        step: schedule.grid.step,
        max_omega: 2.0 * PI * max_hz,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `spread` returns every item's result in item order and every
    /// thread's final state in thread order, whichever thread ran which
    /// items (the tile pools' numbering relies on it).
    #[test]
    fn spread_returns_items_and_threads_in_order() {
        for threads in [1, 3] {
            let (items, states) = spread(
                threads,
                10,
                |k| (k, 0usize),
                |w, i| {
                    w.1 += 1;
                    i * i
                },
                |w| w,
            );
            assert_eq!(items, (0..10).map(|i| i * i).collect::<Vec<_>>());
            let ids: Vec<usize> = states.iter().map(|w| w.0).collect();
            assert_eq!(ids, (0..threads).collect::<Vec<_>>());
            assert_eq!(
                states.iter().map(|w| w.1).sum::<usize>(),
                10,
                "each item once"
            );
        }
    }
}
