//! The time grid and the integrator's internal steps.
//!
//! Outputs are reported on `t_n = n·Δt`. Each output interval is cut into
//! equal substeps, and any support crossing `(X_s + e_i)/v` inside an
//! interval becomes a node of its own, so that no step straddles the jump in
//! `φ'` (docs/physics.md, "Physics in brief"): RK4 keeps its fourth order.

/// The output time grid `t_n = n·step`, `n = 0 … steps`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimeGrid {
    pub step: f64,
    /// Number of output intervals; there are `steps + 1` output times.
    pub steps: usize,
}

impl TimeGrid {
    /// The grid from `0` to `end` (s). An `end` within `1e-9` steps of a
    /// multiple of `step` is taken as that multiple; otherwise the grid stops
    /// at the last whole step before `end`.
    pub fn new(end: f64, step: f64) -> Self {
        let ratio = end / step;
        let steps = if (ratio - ratio.round()).abs() < 1e-9 {
            ratio.round()
        } else {
            ratio.floor()
        } as usize;
        TimeGrid { step, steps }
    }

    pub fn len(&self) -> usize {
        self.steps + 1
    }

    pub fn is_empty(&self) -> bool {
        false
    }

    pub fn time(&self, n: usize) -> f64 {
        n as f64 * self.step
    }

    pub fn end(&self) -> f64 {
        self.time(self.steps)
    }

    pub fn times(&self) -> Vec<f64> {
        (0..self.len()).map(|n| self.time(n)).collect()
    }
}

/// One internal integration step `[t, t + h]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Substep {
    pub t: f64,
    pub h: f64,
}

impl Substep {
    /// Where the step decides which span each wheel is on: its midpoint.
    pub fn side(&self) -> f64 {
        self.t + 0.5 * self.h
    }
}

/// Internal steps of every output interval.
#[derive(Debug, Clone, PartialEq)]
pub struct Schedule {
    pub grid: TimeGrid,
    /// Substeps per output interval when no crossing falls inside it.
    pub substeps: usize,
    /// `intervals[n]` are the substeps from `t_n` to `t_{n+1}`.
    pub intervals: Vec<Vec<Substep>>,
}

impl Schedule {
    /// Cuts every output interval into `substeps` equal steps, or, when
    /// crossings lie inside it, each piece between crossings into
    /// `ceil(substeps · piece / Δt)` equal steps.
    pub fn new(grid: TimeGrid, substeps: usize, crossings: &[f64]) -> Self {
        let substeps = substeps.max(1);
        let tol = 1e-9 * grid.step;
        let mut next = 0;
        let intervals = (0..grid.steps)
            .map(|n| {
                let (t0, t1) = (grid.time(n), grid.time(n + 1));
                let mut nodes = vec![t0];
                while next < crossings.len() && crossings[next] < t1 - tol {
                    if crossings[next] > t0 + tol {
                        nodes.push(crossings[next]);
                    }
                    next += 1;
                }
                nodes.push(t1);
                nodes
                    .windows(2)
                    .flat_map(|w| {
                        let piece = w[1] - w[0];
                        let k =
                            ((substeps as f64 * piece / grid.step - 1e-9).ceil() as usize).max(1);
                        let h = piece / k as f64;
                        (0..k).map(move |j| Substep {
                            t: w[0] + j as f64 * h,
                            h,
                        })
                    })
                    .collect()
            })
            .collect();
        Schedule {
            grid,
            substeps,
            intervals,
        }
    }

    /// Total number of internal steps.
    pub fn total_substeps(&self) -> usize {
        self.intervals.iter().map(Vec::len).sum()
    }

    /// The time just after output `n` at which outputs decide their side of a
    /// crossing: the midpoint of the first substep after `t_n` (so an output
    /// on a support reports the right limit).
    pub fn output_side(&self, n: usize) -> f64 {
        match self.intervals.get(n).and_then(|iv| iv.first()) {
            Some(s) => s.side(),
            None => self.grid.time(n) + 0.5 * self.grid.step,
        }
    }
}

/// Stage times closer than this many output steps are one input.
pub(crate) const TIME_TOL: f64 = 1e-9;

/// Where `t` is among the stage times `times` (within `tol`).
pub(crate) fn stage_index(times: &[f64], t: f64, tol: f64) -> Option<usize> {
    times.iter().position(|&s| (s - t).abs() <= tol)
}

/// The distinct stage times of a run of substeps (an interval or a
/// stride), in order.
pub(crate) fn stage_times(interval: &[Substep], tol: f64) -> Vec<f64> {
    let mut ts: Vec<f64> = Vec::with_capacity(2 * interval.len() + 1);
    for s in interval {
        for t in [s.t, s.t + 0.5 * s.h, s.t + s.h] {
            if ts.last().is_none_or(|&l| (l - t).abs() > tol) {
                ts.push(t);
            }
        }
    }
    ts
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_of_the_paper_case() {
        let g = TimeGrid::new(2.0, 0.001);
        assert_eq!(g.len(), 2001);
        assert!((g.end() - 2.0).abs() < 1e-12);
    }

    #[test]
    fn crossings_become_nodes() {
        let g = TimeGrid::new(0.01, 0.001);
        let s = Schedule::new(g, 2, &[0.0025, 0.004, 0.0071]);
        // Interval [0.002, 0.003] is cut at 0.0025: two pieces, one step each.
        assert_eq!(s.intervals[2].len(), 2);
        assert!((s.intervals[2][1].t - 0.0025).abs() < 1e-15);
        // A crossing on an output time adds nothing.
        assert_eq!(s.intervals[3].len(), 2);
        assert_eq!(s.intervals[4].len(), 2);
        // 0.0071 splits [0.007, 0.008] into 0.0001 (1 step) + 0.0009 (2 steps).
        assert_eq!(s.intervals[7].len(), 3);
        for iv in &s.intervals {
            let total: f64 = iv.iter().map(|x| x.h).sum();
            assert!((total - 0.001).abs() < 1e-15);
        }
        assert_eq!(s.total_substeps(), 10 * 2 + 1);
    }
}
