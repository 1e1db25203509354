//! The vehicle's suspension elements in flat arrays, for the block kernel.
//!
//! [`super::vehicle::Element`] keeps its row `B` as a `Vec` of terms, which
//! is the right shape for assembly but costs the kernel a pointer chase and
//! a loop of two or three iterations per element and stage. Here the terms
//! sit in one array, elements of equal term count form runs that run
//! through a kernel with the count as a constant (fully unrolled), and the
//! scatter `−Bᵀ` is turned around into a gather per DOF, so that each DOF's
//! row is formed in registers and written once. Every lane still sees the
//! arithmetic of the element-by-element scatter in the same order (element
//! order per DOF), so the results are the same bits.

use super::vehicle::Vehicle;
use crate::lanes::{lane_barrier, row, row_mut};

/// The elements of one vehicle, flattened (built once per [`super::system::System`]).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct ElementTable {
    /// `(term count, first element, elements)` of each run, in element
    /// order; a run holds the elements of one [group](Self::groups) only.
    runs: Vec<(usize, usize, usize)>,
    /// The group of every vehicle DOF: the connected parts of the vehicle
    /// (the cars of a train), numbered in order of their first DOF.
    group_of_dof: Vec<usize>,
    /// The group of every run.
    group_of_run: Vec<usize>,
    /// `(k, c)` per element.
    constants: Vec<(f64, f64)>,
    /// Terms `(dof, coefficient)` of all elements, element after element.
    terms: Vec<(usize, f64)>,
    /// Offset of each element's first term in `terms` (and one past the end).
    term_start: Vec<usize>,
    /// Per vehicle DOF `d`, `gather[gather_start[d]..gather_start[d + 1]]`
    /// lists `(element, coefficient)` of the elements that act on it, in
    /// element order.
    gather: Vec<(usize, f64)>,
    gather_start: Vec<usize>,
    /// Per vehicle DOF, the wheelset it carries (if any): its contact force
    /// is the last term of the DOF's row.
    wheel_of: Vec<Option<usize>>,
}

/// Term counts with their own unrolled kernel; others take the generic loop.
const UNROLLED: usize = 4;

impl ElementTable {
    pub fn new(vehicle: &Vehicle) -> Self {
        let group_of_dof = groups(vehicle);
        let group_of =
            |el: &super::vehicle::Element| el.terms.first().map_or(0, |t| group_of_dof[t.0]);
        let mut runs: Vec<(usize, usize, usize)> = Vec::new();
        let mut group_of_run = Vec::new();
        let mut term_start = vec![0];
        let mut terms = Vec::new();
        for (e, el) in vehicle.elements.iter().enumerate() {
            let (len, group) = (el.terms.len(), group_of(el));
            match runs.last_mut() {
                Some((n, _, count)) if *n == len && group_of_run.last() == Some(&group) => {
                    *count += 1
                }
                _ => {
                    runs.push((len, e, 1));
                    group_of_run.push(group);
                }
            }
            terms.extend_from_slice(&el.terms);
            term_start.push(terms.len());
        }
        let mut gather_start = vec![0];
        let mut gather = Vec::new();
        for d in 0..vehicle.n_dofs() {
            for (e, el) in vehicle.elements.iter().enumerate() {
                gather.extend(el.terms.iter().filter(|t| t.0 == d).map(|t| (e, t.1)));
            }
            gather_start.push(gather.len());
        }
        let mut wheel_of = vec![None; vehicle.n_dofs()];
        for (i, w) in vehicle.wheelsets.iter().enumerate() {
            assert!(wheel_of[w.dof].is_none(), "one wheelset per DOF");
            wheel_of[w.dof] = Some(i);
        }
        ElementTable {
            wheel_of,
            runs,
            group_of_dof,
            group_of_run,
            constants: vehicle
                .elements
                .iter()
                .map(|e| (e.stiffness, e.damping))
                .collect(),
            terms,
            term_start,
            gather,
            gather_start,
        }
    }

    /// The wheelset of every vehicle DOF, in DOF order.
    pub fn wheels_of_dofs(&self) -> &[Option<usize>] {
        &self.wheel_of
    }

    /// Number of elements (rows of [`Self::forces_block`]'s output).
    pub fn len(&self) -> usize {
        self.constants.len()
    }

    /// The group of every vehicle DOF: the connected parts of the vehicle
    /// (DOFs joined through elements; the cars of a train), numbered from 0
    /// in order of their first DOF.
    pub fn groups(&self) -> &[usize] {
        &self.group_of_dof
    }

    /// The group of every run of elements ([`Self::forces_of_runs_block`]).
    pub fn run_groups(&self) -> &[usize] {
        &self.group_of_run
    }

    /// Element forces `k·Bu + c·Bu̇` of one block into rows `e` of `f`
    /// (stride `W`); `B·u` summed term by term in the element's order.
    #[inline(always)]
    pub fn forces_block<const W: usize>(&self, u: &[f64], v: &[f64], s_in: usize, f: &mut [f64]) {
        for r in 0..self.runs.len() {
            self.run_forces_block::<W>(r, u, v, s_in, f);
        }
    }

    /// [`Self::forces_block`] of the elements of runs `runs` only (the
    /// other rows of `f` are left as they are).
    #[inline(always)]
    pub fn forces_of_runs_block<const W: usize>(
        &self,
        runs: &[usize],
        u: &[f64],
        v: &[f64],
        s_in: usize,
        f: &mut [f64],
    ) {
        for &r in runs {
            self.run_forces_block::<W>(r, u, v, s_in, f);
        }
    }

    /// The forces of run `r`'s elements.
    #[inline(always)]
    fn run_forces_block<const W: usize>(
        &self,
        r: usize,
        u: &[f64],
        v: &[f64],
        s_in: usize,
        f: &mut [f64],
    ) {
        let (n, first, count) = self.runs[r];
        match n {
            1 => self.run_block::<1, W>(first, count, u, v, s_in, f),
            2 => self.run_block::<2, W>(first, count, u, v, s_in, f),
            3 => self.run_block::<3, W>(first, count, u, v, s_in, f),
            UNROLLED => self.run_block::<UNROLLED, W>(first, count, u, v, s_in, f),
            _ => {
                for e in first..first + count {
                    let ts = &self.terms[self.term_start[e]..self.term_start[e + 1]];
                    self.force_block::<W>(e, ts, u, v, s_in, f);
                }
            }
        }
    }

    /// A run of `count` elements of `N` terms each from element `first`.
    #[inline(always)]
    fn run_block<const N: usize, const W: usize>(
        &self,
        first: usize,
        count: usize,
        u: &[f64],
        v: &[f64],
        s_in: usize,
        f: &mut [f64],
    ) {
        let start = self.term_start[first];
        let terms = &self.terms[start..start + N * count];
        for (k, ts) in terms.chunks_exact(N).enumerate() {
            let ts: &[(usize, f64); N] = ts.try_into().expect("N terms");
            self.force_block::<W>(first + k, ts, u, v, s_in, f);
        }
    }

    /// One element's force on one block into row `e` of `f`.
    #[inline(always)]
    fn force_block<const W: usize>(
        &self,
        e: usize,
        ts: &[(usize, f64)],
        u: &[f64],
        v: &[f64],
        s_in: usize,
        f: &mut [f64],
    ) {
        lane_barrier();
        let Some((&(d0, b0), rest)) = ts.split_first() else {
            *row_mut::<W>(f, e, W) = [0.0; W];
            return;
        };
        let (x, xd) = (*row::<W>(u, d0, s_in), *row::<W>(v, d0, s_in));
        let mut stretch = [0.0; W];
        let mut rate = [0.0; W];
        for l in 0..W {
            stretch[l] = b0 * x[l];
            rate[l] = b0 * xd[l];
        }
        for &(d, b) in rest {
            lane_barrier();
            let (x, xd) = (*row::<W>(u, d, s_in), *row::<W>(v, d, s_in));
            for l in 0..W {
                stretch[l] = b.mul_add(x[l], stretch[l]);
                rate[l] = b.mul_add(xd[l], rate[l]);
            }
        }
        let (k, c) = self.constants[e];
        let out = row_mut::<W>(f, e, W);
        for l in 0..W {
            out[l] = k.mul_add(stretch[l], c * rate[l]);
        }
    }

    /// `0 − Σ_e b_e·f_e` over the elements acting on vehicle DOF `d`, in
    /// element order: the DOF's share of `−Bᵀ f` (`f` from [`Self::forces_block`]).
    #[inline(always)]
    pub fn gather_block<const W: usize>(&self, d: usize, f: &[f64]) -> [f64; W] {
        let mut t = [0.0; W];
        for &(e, b) in &self.gather[self.gather_start[d]..self.gather_start[d + 1]] {
            lane_barrier();
            let fe = *row::<W>(f, e, W);
            for l in 0..W {
                t[l] = (-b).mul_add(fe[l], t[l]);
            }
        }
        t
    }
}

/// The group of every DOF of `vehicle`: DOFs joined by an element share a
/// group (union–find over the elements' terms); groups are numbered in
/// order of their first DOF.
fn groups(vehicle: &Vehicle) -> Vec<usize> {
    let n = vehicle.n_dofs();
    let mut parent: Vec<usize> = (0..n).collect();
    fn root(parent: &mut [usize], mut d: usize) -> usize {
        while parent[d] != d {
            parent[d] = parent[parent[d]];
            d = parent[d];
        }
        d
    }
    for el in &vehicle.elements {
        for w in el.terms.windows(2) {
            let (a, b) = (root(&mut parent, w[0].0), root(&mut parent, w[1].0));
            parent[a.max(b)] = a.min(b);
        }
    }
    let mut number = vec![usize::MAX; n];
    let mut next = 0;
    (0..n)
        .map(|d| {
            let r = root(&mut parent, d);
            if number[r] == usize::MAX {
                number[r] = next;
                next += 1;
            }
            number[r]
        })
        .collect()
}
