//! A case's tabulated step maps ([`StepMaps`]) and running every lane of a
//! chunk of frequencies through them.

use nalgebra::{DMatrix, DVector};

use super::compose::Stacking;
use super::layout::row_stride;
use super::packed::{Packed, Pools};
use crate::lanes::{Lines, per_block};
use crate::solve::input::{GRID_ROTATIONS, HarmonicInput, Phase};

/// Whether the stepping runs blocks of [`WIDE_BLOCK`](crate::lanes::WIDE_BLOCK)
/// lanes: on AVX-512 a panel's six rows of 32 lanes are 24 of its 32
/// registers, and every coefficient loaded serves four multiply–adds
/// instead of two. With AVX2's 16 registers the accumulators would spill,
/// so there it stays at [`BLOCK`](crate::lanes::BLOCK).
fn wide_blocks() -> bool {
    crate::lanes::has_avx512()
}

/// The map of one stride of output intervals (the layout's stride, fewer
/// at the end), and the output rows at the output times inside it.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct StepMap {
    /// Index of the stride's input-time offsets in [`StepMaps::patterns`].
    pub(super) pattern: usize,
    pub(super) map: Packed,
    /// Per output time inside the stride, its output rows from the state
    /// at the stride's start and the stride's inputs.
    pub(super) inner: Vec<Packed>,
}

impl StepMap {
    /// Output intervals it covers: one more than its inner output times.
    fn intervals(&self) -> usize {
        self.inner.len() + 1
    }
}

/// The tabulated maps of one case: per stride of output intervals the state
/// map and the rows of the output times inside it, and the output rows at
/// `t_0` and at each stride's end.
///
/// Operand rows of the lane buffers: the states `0 .. states` (`u` rows,
/// then `v` rows, of the possibly stacked system), then the stride's
/// inputs (`states + j·wheels + i`: wheel `i` at the stride's input time
/// `j`, a Chebyshev node or, where those are fewer, a stage time), then the
/// inputs at the output time (`states + max_inputs + i`).
#[derive(Debug, Clone, PartialEq)]
pub struct StepMaps {
    /// How the (stacked) state is made of blocks.
    pub(super) stacking: Stacking,
    /// With a [`block_basis::BlockBasis`], its `V⁻¹`: the state rows hold
    /// each block's coordinates in that basis ([`Stacking::coordinate_row`]).
    pub(super) v_inv: Option<DMatrix<f64>>,
    pub(super) wheels: usize,
    pub(super) max_inputs: usize,
    pub(super) output_rows: usize,
    /// Distinct input-time offsets `τ_j − t_n` of the strides (`t_n` the
    /// stride's start): their nodes, or their stage times.
    pub(super) patterns: Vec<Vec<f64>>,
    pub(super) steps: Vec<StepMap>,
    /// The output rows at each stride's start, then at the last time.
    pub(super) outputs: Vec<Packed>,
    /// The tiles of every map, a pool per tabulating thread.
    pub(super) pool: Pools,
    pub(super) step: f64,
    /// The highest angular frequency the strides' input nodes carry
    /// ([`super::nodes`]).
    pub(super) max_omega: f64,
}

impl StepMaps {
    /// Multiply–adds per lane of the whole solve (steps and outputs).
    pub fn work(&self) -> usize {
        let inner = |s: &StepMap| s.inner.iter().map(|o| o.work).sum::<usize>();
        self.steps
            .iter()
            .map(|s| s.map.work + inner(s))
            .sum::<usize>()
            + self.outputs.iter().map(|o| o.work).sum::<usize>()
    }

    /// Memory the maps hold (bytes).
    pub fn bytes(&self) -> usize {
        let inner = |s: &StepMap| s.inner.iter().map(Packed::bytes).sum::<usize>();
        self.steps
            .iter()
            .map(|s| s.map.bytes() + inner(s))
            .sum::<usize>()
            + self.outputs.iter().map(Packed::bytes).sum::<usize>()
            + self.pool.bytes()
    }

    /// Output times the maps run through (the intervals' and one).
    pub fn times(&self) -> usize {
        self.steps.iter().map(StepMap::intervals).sum::<usize>() + 1
    }

    /// Whether the state is held in a block basis (`block_basis::BlockBasis`).
    pub fn in_block_basis(&self) -> bool {
        self.v_inv.is_some()
    }

    /// Output rows per output time where every term is kept (elsewhere one sum per output).
    pub fn output_rows(&self) -> usize {
        self.output_rows
    }

    /// Runs every lane from the initial state `(u, v)` (rows of stride
    /// `2·input.freqs()`, [`crate::solve::input::initial_state`]'s layout, the
    /// first `u.len()` DOFs of the state; the rest start at rest) and calls
    /// `observe(n, rows)` with the output rows at every output time `t_n`
    /// (`rows[row * lanes + l]`): all [`Self::output_rows`] at the strides'
    /// starts, the last output time and where the layout keeps them, else one
    /// sum per output (in the order of the outputs).
    pub(crate) fn run(
        &self,
        input: &HarmonicInput,
        u: &[f64],
        v: &[f64],
        observe: impl FnMut(usize, &[f64]),
    ) {
        self.run_blocks(input, u, v, observe, wide_blocks());
    }

    /// [`Self::run`], in blocks of `WIDE_BLOCK` lanes where they fit if
    /// `wide`.
    fn run_blocks(
        &self,
        input: &HarmonicInput,
        u: &[f64],
        v: &[f64],
        mut observe: impl FnMut(usize, &[f64]),
        wide: bool,
    ) {
        let lanes = 2 * input.freqs();
        assert!(
            input.omega.iter().all(|&om| om.abs() <= self.max_omega),
            "every frequency within the band the maps were tabulated for"
        );
        let (dofs, states) = (self.stacking.dofs, 2 * self.stacking.dofs);
        let rows = states + self.max_inputs + self.wheels;
        let ls = row_stride(lanes);
        let mut x = Lines::zeros(rows * ls);
        let mut y = Lines::zeros(rows * ls);
        let given = u.len() / lanes.max(1);
        match &self.v_inv {
            None => {
                for d in 0..given {
                    x[d * ls..][..lanes].copy_from_slice(&u[d * lanes..][..lanes]);
                    x[(dofs + d) * ls..][..lanes].copy_from_slice(&v[d * lanes..][..lanes]);
                }
            }
            Some(v_inv) => {
                let per = self.stacking.per;
                assert!(given <= per, "the initial state is block 0's");
                let mut s = DVector::zeros(2 * per);
                for l in 0..lanes {
                    for d in 0..given {
                        s[d] = u[d * lanes + l];
                        s[per + d] = v[d * lanes + l];
                    }
                    let z = v_inv * &s;
                    for (j, z) in z.iter().enumerate() {
                        x[self.stacking.coordinate_row(0, j) * ls + l] = *z;
                    }
                }
            }
        }
        let mut out = Lines::zeros(self.output_rows * lanes);
        let rho = input.rotations(&self.patterns);
        let mut phase = Phase::new(&input.omega, GRID_ROTATIONS);
        phase.move_to(0.0, f64::NAN);
        let out_inputs = states + self.max_inputs;
        crate::lanes::widest(
            #[inline(always)]
            || {
                let mut n = 0;
                for (i, out_map) in self.outputs.iter().enumerate() {
                    input.write(&phase, None, &mut x[out_inputs * ls..], ls);
                    per_block!(lanes, wide: wide, |first, W| out_map
                        .apply::<W>(&self.pool, &x, ls, &mut out, lanes, first));
                    observe(n, &out);
                    let Some(s) = self.steps.get(i) else { break };
                    let inputs = &mut x[states * ls..];
                    input.write(&phase, Some(&rho[s.pattern]), inputs, ls);
                    for (k, inner) in s.inner.iter().enumerate() {
                        per_block!(lanes, wide: wide, |first, W| inner
                            .apply::<W>(&self.pool, &x, ls, &mut out, lanes, first));
                        observe(n + k + 1, &out[..inner.n_rows() * lanes]);
                    }
                    per_block!(lanes, wide: wide, |first, W| s
                        .map
                        .apply::<W>(&self.pool, &x, ls, &mut y, ls, first));
                    // The inputs are rewritten before every use, so only the
                    // state rows need to move to the next step's buffer.
                    std::mem::swap(&mut x, &mut y);
                    for _ in 0..s.intervals() {
                        n += 1;
                        phase.move_to(n as f64 * self.step, self.step);
                    }
                }
            },
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::testing::paper_system;
    use crate::model::{ForceKind, InternalForce, Observable, Quantity, System};
    use crate::solve::frf::{exact_maps, solve_exact, solve_exact_with};
    use crate::solve::input::{HarmonicInput, initial_state};
    use crate::solve::method::Method;
    use crate::solve::schedule::{Schedule, TimeGrid};

    fn outputs(sys: &System) -> Vec<Observable> {
        vec![
            Observable::Dof {
                dof: 0,
                quantity: Quantity::Acceleration,
            },
            Observable::bridge_point(sys, 0, 0.5, Quantity::Displacement),
            Observable::bridge_point(sys, 1, 0.5, Quantity::Acceleration),
            Observable::ContactForce { wheel: 3 },
            Observable::Internal(Box::new(
                InternalForce::section(
                    &sys.bridge,
                    sys.mode_dof(0),
                    0,
                    0.5,
                    ForceKind::BendingMoment,
                )
                .unwrap(),
            )),
            Observable::Internal(Box::new(
                InternalForce::reaction(&sys.bridge, sys.mode_dof(0), 1).unwrap(),
            )),
        ]
    }

    /// Over the first span's crossings (wheels entering spans 1 and 2, off
    /// the bridge in front), the tabulated maps give the RK4 lane solve's
    /// amplitudes to rounding at every output time, with a block remainder
    /// of lanes, crossings inside strides and a last stride cut short.
    #[test]
    fn maps_reproduce_the_rk4_solve() {
        let sys = paper_system();
        let layout = Method::Exact.map_layout();
        let grid = TimeGrid::new(0.594, 0.001);
        let sch = Schedule::new(grid, 2, &sys.crossing_times(grid.end()));
        // The last stride is one piece: the single-piece paths too.
        assert!(
            (1..=layout.piece).contains(&(grid.steps % layout.stride)),
            "a short last stride"
        );
        let inside =
            (0..grid.steps).filter(|n| n % layout.stride != 0 && sch.intervals[*n].len() > 2);
        assert!(inside.count() >= 2, "crossings inside strides");
        let obs = outputs(&sys);
        let freqs: Vec<f64> = (0..9).map(|j| 0.7 + 7.3 * j as f64).collect();
        let rk4 = solve_exact(&sys, &sch, &freqs, &obs);
        let stage_inputs = (4 * layout.stride + 1) * sys.n_wheels();
        assert!(layout.stride > layout.piece, "strides composed of pieces");
        // The band's top as tabulated: the frequencies' own (inputs on
        // nodes), and one so high that the stage times are fewer.
        for (top, parallel) in [(freqs[8], false), (freqs[8], true), (3000.0, true)] {
            let maps = exact_maps(&sys, &sch, &obs, top, parallel);
            assert_eq!(maps.max_inputs < stage_inputs, top < 100.0, "{top} Hz");
            let tab = solve_exact_with(&maps, &sys, &sch, &freqs, &obs);
            for o in 0..obs.len() {
                let rel = rk4.max_diff_over_peak(&tab, o);
                assert!(rel <= 1e-11, "{top} Hz, output {o}: {rel:e} of the peak");
            }
        }
    }

    /// Maps tabulated for a band refuse a frequency above it: their input
    /// nodes would not carry it to the tolerance.
    #[test]
    #[should_panic(expected = "within the band")]
    fn maps_refuse_a_frequency_above_their_band() {
        let sys = paper_system();
        let grid = TimeGrid::new(0.02, 0.001);
        let sch = Schedule::new(grid, 2, &sys.crossing_times(grid.end()));
        let obs = outputs(&sys);
        let maps = exact_maps(&sys, &sch, &obs, 30.0, false);
        solve_exact_with(&maps, &sys, &sch, &[10.0, 30.5], &obs);
    }

    /// Every output time's rows from `maps` stepping `freqs` from rest, in
    /// blocks of `WIDE_BLOCK` lanes where they fit if `wide`.
    fn stepped(maps: &StepMaps, sys: &System, freqs: &[f64], wide: bool) -> Vec<(usize, Vec<f64>)> {
        let input = HarmonicInput::new(sys, freqs);
        let (u, v) = initial_state(sys, freqs);
        let mut seen = Vec::new();
        maps.run_blocks(
            &input,
            &u,
            &v,
            |n, rows| seen.push((n, rows.to_vec())),
            wide,
        );
        seen
    }

    /// The bits of [`stepped`]'s rows, time by time.
    fn bits(seen: &[(usize, Vec<f64>)]) -> Vec<(usize, Vec<u64>)> {
        let row_bits = |rows: &[f64]| rows.iter().map(|x| x.to_bits()).collect();
        seen.iter().map(|(n, rows)| (*n, row_bits(rows))).collect()
    }

    /// The series' maps give every order's term at the output times
    /// `TERMS_EVERY` apart (the strides' starts among them) and the last,
    /// and one sum per output between; the exact solve's every output at
    /// every time.
    #[test]
    fn terms_only_where_the_figures_read_them() {
        let sys = paper_system();
        let grid = TimeGrid::new(0.13, 0.001);
        let sch = Schedule::new(grid, 2, &sys.crossing_times(grid.end()));
        let obs = outputs(&sys);
        let freqs = [1.5, 20.5];
        let every = crate::solve::method::TERMS_EVERY;
        let stride = Method::Perturbation { order: 2 }.map_layout().stride;
        assert!(every > 1 && stride > every && stride.is_multiple_of(every));
        let series = crate::solve::perturbation_maps(&sys, &sch, &obs, 2, 20.5, false);
        let exact = exact_maps(&sys, &sch, &obs, 20.5, false);
        let last = grid.len() - 1;
        assert_ne!(last % every, 0, "a last output time between");
        for (maps, terms) in [(&series, 3), (&exact, 1)] {
            let seen = stepped(maps, &sys, &freqs, false);
            assert_eq!(seen.len(), grid.len());
            for (n, rows) in seen {
                let all = n % every == 0 || n == last;
                let want = if all { terms } else { 1 } * obs.len() * 2 * freqs.len();
                assert_eq!(rows.len(), want, "output time {n}, {terms} terms");
            }
        }
    }

    /// Maps tabulated on three threads (three pools of tiles) step to the
    /// bits of the maps tabulated on one, for the exact solve and the
    /// perturbation series (whose order-to-same-order tiles are shared
    /// within each pool).
    #[test]
    fn tile_pools_of_several_threads_give_the_same_bits() {
        let sys = paper_system();
        let grid = TimeGrid::new(0.2, 0.001);
        let sch = Schedule::new(grid, 2, &sys.crossing_times(grid.end()));
        let obs = outputs(&sys);
        let freqs: Vec<f64> = (0..5).map(|j| 0.5 + 9.7 * j as f64).collect();
        let three = rayon::ThreadPoolBuilder::new()
            .num_threads(3)
            .build()
            .expect("a pool of three threads");
        let run = |maps: &StepMaps| bits(&stepped(maps, &sys, &freqs, wide_blocks()));
        let top = freqs[4];
        let exact = |parallel| exact_maps(&sys, &sch, &obs, top, parallel);
        let series = |parallel| crate::solve::perturbation_maps(&sys, &sch, &obs, 2, top, parallel);
        for (name, serial, parallel) in [
            ("exact", exact(false), three.install(|| exact(true))),
            ("series", series(false), three.install(|| series(true))),
        ] {
            assert_eq!(serial.pool.0.len(), 1, "{name}");
            assert_eq!(parallel.pool.0.len(), 3, "{name}");
            assert!(run(&serial) == run(&parallel), "{name}: the same bits");
        }
    }

    /// The stepping gives the same bits in blocks of 32, 16 and single
    /// lanes: 27 frequencies are one block of 32 lanes, one of 16 and 6
    /// single lanes, or three of 16 and 6.
    #[test]
    fn block_width_does_not_change_the_bits() {
        let sys = paper_system();
        let grid = TimeGrid::new(0.1, 0.001);
        let sch = Schedule::new(grid, 2, &sys.crossing_times(grid.end()));
        let obs = outputs(&sys);
        let freqs: Vec<f64> = (0..27).map(|j| 0.5 + 2.1 * j as f64).collect();
        let maps = exact_maps(&sys, &sch, &obs, freqs[26], false);
        let run = |wide| stepped(&maps, &sys, &freqs, wide);
        let (narrow, wide) = (run(false), run(true));
        assert_eq!(narrow.len(), grid.len());
        for ((n, a), (m, b)) in narrow.iter().zip(&wide) {
            assert_eq!(n, m);
            let same = a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits());
            assert!(same, "output time {n}");
        }
    }

    /// Free bridge modes are found as their own two-state components, and
    /// the maps' work per lane is a fraction of a dense step.
    #[test]
    fn unloaded_spans_stay_separate() {
        let sys = paper_system();
        let grid = TimeGrid::new(0.01, 0.001);
        let sch = Schedule::new(grid, 2, &sys.crossing_times(grid.end()));
        let maps = exact_maps(&sys, &sch, &outputs(&sys), 60.0, false);
        // Wheel 1 on span 1 only: vehicle (20 states) + span 1 (10) coupled,
        // spans 2 and 3 are ten free oscillators of two states.
        let stride = maps.steps.last().expect("steps");
        let last = &stride.map;
        let sizes: Vec<u32> = last.panels.iter().map(|p| p.n_rows).collect();
        assert_eq!(sizes.iter().sum::<u32>(), 50);
        assert_eq!(sizes.iter().filter(|&&r| r == 2).count(), 10, "{sizes:?}");
        let dense = 50 * (50 + maps.patterns[stride.pattern].len() * 4);
        assert!(last.work < dense * 2 / 3, "{} of {dense}", last.work);
    }
}
