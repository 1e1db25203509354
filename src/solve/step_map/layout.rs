//! How the maps cut a schedule: a method's [`MapLayout`], strides of
//! output intervals and their input times (the stride's Chebyshev nodes,
//! or its stage times where those are fewer), lanes padded to whole blocks
//! and the stepping's row stride.

use super::nodes;
use crate::lanes::BLOCK;
use crate::solve::schedule::{Schedule, stage_times};

/// How a method's maps are laid out, which is all the generic tabulator
/// and cost model know of the method: output intervals per map
/// (`stride`), per RK4 run of the tabulation (`piece`, whose maps are
/// composed into the stride's), and the output times inside a stride whose
/// maps keep a row per block's term (every `terms_every`-th; at the others
/// each output's terms are summed into one row).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MapLayout {
    pub stride: usize,
    pub piece: usize,
    pub terms_every: usize,
}

impl MapLayout {
    /// Whether the maps give every block's term of the outputs at output
    /// time `n` (the strides' starts and the last output time have every
    /// term anyway).
    pub fn keeps_terms(&self, n: usize) -> bool {
        n.is_multiple_of(self.terms_every)
    }
}

/// The strides of `stride` intervals of `schedule` (the last may be
/// shorter), with the distinct stage times of each.
pub(super) fn strides(
    schedule: &Schedule,
    stride: usize,
    tol: f64,
) -> Vec<(std::ops::Range<usize>, Vec<f64>)> {
    let n_steps = schedule.intervals.len();
    (0..n_steps)
        .step_by(stride)
        .map(|n| {
            let r = n..(n + stride).min(n_steps);
            let times = stage_times(&schedule.intervals[r.clone()].concat(), tol);
            (r, times)
        })
        .collect()
}

/// `n` rounded up to whole blocks, so that tabulation runs full blocks only.
pub(super) fn padded(n: usize) -> usize {
    n.div_ceil(BLOCK) * BLOCK
}

/// Row stride (in lanes) of the stepping's state buffers for `lanes`
/// lanes: whole cache lines, an odd number of them. The kernel reads a
/// block of lanes from many rows at once; at a stride of a multiple of four
/// lines those rows fall into a quarter of L1's sets and evict each other.
pub(super) fn row_stride(lanes: usize) -> usize {
    const LINE: usize = 8;
    (lanes.div_ceil(LINE) | 1) * LINE
}

/// The Chebyshev nodes the stride of output intervals `ivs` (output step
/// `step`, `stage_times` distinct stage times) carries its input at for a
/// band up to `max_omega` rad/s ([`nodes::needed`]), when they are fewer
/// than its stage times; `None` when the stage times are kept.
pub(super) fn stride_nodes(
    max_omega: f64,
    ivs: &std::ops::Range<usize>,
    step: f64,
    stage_times: usize,
) -> Option<usize> {
    let k = nodes::needed(max_omega, ivs.len() as f64 * step);
    (k < stage_times).then_some(k)
}

/// The top of the band `freqs_hz` (Hz): what the maps of its solves are
/// tabulated for.
pub fn band_top(freqs_hz: &[f64]) -> f64 {
    freqs_hz.iter().fold(0.0, |m, f| f64::max(m, f.abs()))
}

/// The distinct input-time offsets of the strides, `offsets` (each
/// stride's from its start; equal within `tol`), and each stride's index
/// into them.
pub(super) fn offset_patterns(offsets: &[Vec<f64>], tol: f64) -> (Vec<Vec<f64>>, Vec<usize>) {
    let mut patterns: Vec<Vec<f64>> = Vec::new();
    let pattern_of = offsets
        .iter()
        .map(|offsets| {
            let same = |p: &Vec<f64>| {
                p.len() == offsets.len() && p.iter().zip(offsets).all(|(a, b)| (a - b).abs() <= tol)
            };
            patterns.iter().position(same).unwrap_or_else(|| {
                patterns.push(offsets.clone());
                patterns.len() - 1
            })
        })
        .collect();
    (patterns, pattern_of)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The stepping's row stride holds every lane in an odd number of
    /// whole cache lines, the least such.
    #[test]
    fn row_stride_is_an_odd_number_of_lines() {
        for lanes in 1..300 {
            let s = row_stride(lanes);
            assert!(
                s >= lanes && s.is_multiple_of(8) && (s / 8) % 2 == 1,
                "{lanes} lanes: {s}"
            );
            assert!(s < lanes + 16, "{lanes} lanes: {s} is not the least");
        }
        assert_eq!(row_stride(64), 72);
        assert_eq!(row_stride(80), 88);
    }
}
