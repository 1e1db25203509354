//! How many RK4 substeps an output step needs.
//!
//! The fastest motion in a solve is the larger of the highest forcing
//! frequency `2π f_max` and the largest eigenvalue modulus `|λ|` of the
//! first-order system matrix `[[0, I], [−M⁻¹K(t), −M⁻¹C(t)]]` over the
//! window. The internal step `h` keeps `ω_max·h ≤ θ`; `θ = 0.5` gives about
//! 30 RK4 steps per period of the fastest mode, where RK4's relative phase
//! and amplitude errors per period are below `1e-4`, and halving `h` changes
//! σ by far less than 0.1 % (tested in `tests` and reported in docs/validation.md).
//!
//! `|λ|` is not computed but bounded from above, which keeps RK4 at least as
//! accurate as the rule asks and costs a pass over the operator's entries
//! instead of an eigenvalue decomposition of the whole coupled system. Every
//! eigenvalue of the first-order matrix solves `(λ²M + λC + K)x = 0` for
//! some `x ≠ 0`; with `y = M^{1/2}x`, `|y| = 1`, it solves `λ² + cλ + k = 0`
//! for `c = y*C̃y`, `k = y*K̃y`, `C̃ = M^{−1/2}CM^{−1/2}` (and `K̃` likewise), so
//! `|λ|² ≤ |c||λ| + |k|` and
//!
//! ```text
//! |λ| ≤ (γ + sqrt(γ² + 4κ)) / 2,   γ ≥ ‖C̃‖₂ ≥ |c|,  κ ≥ ‖K̃‖₂ ≥ |k|,
//! ```
//!
//! with `‖X‖₂ ≤ sqrt(‖X‖₁‖X‖∞)` (the largest column and row sums of `|X|`).
//! The bound holds at each time it is taken. Like the eigenvalue rule it
//! replaced, it is sampled at the midpoint of every interval between
//! support crossings and on rigid track: between crossings only the mode
//! shapes under the wheels change, smoothly, so the samples stand for their
//! intervals, and the rule keeps a wide margin to RK4's stability limit
//! (`θ = 0.5` against 2.8).

use std::f64::consts::PI;

use super::schedule::TimeGrid;
use crate::model::{Configuration, System};

/// Accuracy bound `ω_max·h` of the automatic rule.
pub const THETA: f64 = 0.5;

/// An upper bound of the largest `|λ|` (rad/s) of the first-order system,
/// sampled over the window (see the module doc).
pub fn fastest_rate(sys: &System, grid: &TimeGrid) -> f64 {
    let mut op = SparseOperator::new(sys);
    let mut cfg = sys.new_configuration();
    probe_times(sys, grid)
        .into_iter()
        .map(|t| {
            sys.configure(t, t, &mut cfg);
            op.rate_bound(sys, &cfg)
        })
        .fold(0.0, f64::max)
}

/// The times the operator is sampled at: the midpoint of every interval
/// between support crossings in the window, and one on rigid track.
fn probe_times(sys: &System, grid: &TimeGrid) -> Vec<f64> {
    let end = grid.end();
    let mut nodes = vec![0.0];
    nodes.extend(sys.crossing_times(end));
    nodes.push(end);
    let mut probes: Vec<f64> = nodes.windows(2).map(|w| 0.5 * (w[0] + w[1])).collect();
    probes.push(-1.0); // rigid track, before the bridge
    probes
}

/// An entry `(row, column, c, k)` of `C(t)` and `K(t)`.
type Entry = (usize, usize, f64, f64);

/// `C(t)`, `K(t)` as sparse entries, for their scaled row and column sums:
/// the time-invariant part's entries once, the contact part's at each
/// configuration (a few per wheel), so that a bound costs a pass over the
/// nonzeros instead of the square of the DOFs.
struct SparseOperator {
    /// `C_0`, `K_0`'s nonzero entries, sorted by row and column.
    base: Vec<Entry>,
    /// The contact part's entries at the current configuration.
    contact: Vec<Entry>,
    /// `M^{−1/2}`'s diagonal.
    scale: Vec<f64>,
    /// Scaled absolute row and column sums of `C` and `K`.
    sums: [Vec<f64>; 4],
}

impl SparseOperator {
    fn new(sys: &System) -> Self {
        let (c0, k0) = sys.base_matrices();
        let n = sys.n_dofs();
        let base = (0..n)
            .flat_map(|i| (0..n).map(move |j| (i, j)))
            .filter(|&(i, j)| c0[(i, j)] != 0.0 || k0[(i, j)] != 0.0)
            .map(|(i, j)| (i, j, c0[(i, j)], k0[(i, j)]))
            .collect();
        SparseOperator {
            base,
            contact: Vec::new(),
            scale: sys.inv_mass().iter().map(|im| im.sqrt()).collect(),
            sums: std::array::from_fn(|_| vec![0.0; n]),
        }
    }

    /// [`rate_bound`] of the operator in configuration `cfg`.
    fn rate_bound(&mut self, sys: &System, cfg: &Configuration) -> f64 {
        self.contact.clear();
        for (i, w) in cfg.wheels.iter().enumerate() {
            let (kc, cc) = (sys.contacts[i].stiffness, sys.contacts[i].damping);
            // (DOF, ψ, ψ̇) of the wheel's support: Ψ_i = [e_wi; −g_i],
            // Ψ̇_i = [0; −v·g'_i] over the modes under it.
            let wheel = (sys.vehicle.wheelsets[i].dof, 1.0, 0.0);
            let modes = (0..w.len).map(|m| {
                let d = sys.mode_dof(w.first_mode + m);
                (d, -w.g[m], -sys.speed * w.gp[m])
            });
            let support: Vec<(usize, f64, f64)> = std::iter::once(wheel).chain(modes).collect();
            for &(a, pa, _) in &support {
                for &(b, pb, pdb) in &support {
                    self.contact
                        .push((a, b, cc * pa * pb, pa * (kc * pb + cc * pdb)));
                }
            }
        }
        self.contact.sort_unstable_by_key(|e| (e.0, e.1));
        self.sums.iter_mut().for_each(|s| s.fill(0.0));
        let [c_rows, c_cols, k_rows, k_cols] = &mut self.sums;
        let scale = &self.scale;
        let mut add = |(i, j, c, k): Entry| {
            let s = scale[i] * scale[j];
            c_rows[i] += (s * c).abs();
            c_cols[j] += (s * c).abs();
            k_rows[i] += (s * k).abs();
            k_cols[j] += (s * k).abs();
        };
        // Merge the two sorted lists, summing the entries of one position.
        let (mut b, mut e) = (self.base.iter().peekable(), self.contact.iter().peekable());
        loop {
            let at = match (b.peek(), e.peek()) {
                (None, None) => break,
                (Some(x), None) => (x.0, x.1),
                (None, Some(y)) => (y.0, y.1),
                (Some(x), Some(y)) => (x.0, x.1).min((y.0, y.1)),
            };
            let mut entry = (at.0, at.1, 0.0, 0.0);
            while let Some(y) = e.next_if(|y| (y.0, y.1) == at) {
                entry.2 += y.2;
                entry.3 += y.3;
            }
            if let Some(x) = b.next_if(|x| (x.0, x.1) == at) {
                entry.2 += x.2;
                entry.3 += x.3;
            }
            add(entry);
        }
        let max = |v: &[f64]| v.iter().fold(0.0, |m: f64, &x| m.max(x));
        let gamma = (max(c_rows) * max(c_cols)).sqrt();
        let kappa = (max(k_rows) * max(k_cols)).sqrt();
        rate_bound(gamma, kappa)
    }
}

/// `(γ + sqrt(γ² + 4κ)) / 2`: at least the largest `|λ|` of a first-order
/// matrix whose scaled damping and stiffness have 2-norms at most `γ`, `κ`
/// (module doc).
fn rate_bound(gamma: f64, kappa: f64) -> f64 {
    0.5 * (gamma + (gamma * gamma + 4.0 * kappa).sqrt())
}

/// `ω_max` (rad/s) of a solve up to `max_hz`: the faster of the system and the forcing.
pub fn fastest_motion(sys: &System, grid: &TimeGrid, max_hz: f64) -> f64 {
    fastest_rate(sys, grid).max(2.0 * PI * max_hz)
}

/// Substeps per output step `step` for motions up to `omega`: `ceil(ω_max·Δt/θ)`.
pub fn substeps_for(omega: f64, step: f64) -> usize {
    ((omega * step / THETA).ceil() as usize).max(1)
}

/// Substeps per output step for a solve up to `max_hz`.
pub fn auto_substeps(sys: &System, grid: &TimeGrid, max_hz: f64) -> usize {
    substeps_for(fastest_motion(sys, grid, max_hz), grid.step)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::testing::{paper_system, paper_system_on};
    use crate::model::{Bridge, Contact, FourAxleParams, Vehicle};
    use nalgebra::DMatrix;

    /// The largest of `rate(C(t), K(t))` over the probe times, the
    /// matrices built whole.
    fn over_probes(
        sys: &System,
        grid: &TimeGrid,
        rate: impl Fn(&DMatrix<f64>, &DMatrix<f64>) -> f64,
    ) -> f64 {
        let mut cfg = sys.new_configuration();
        probe_times(sys, grid)
            .into_iter()
            .map(|t| {
                sys.configure(t, t, &mut cfg);
                let (c, k) = sys.operator_matrices(&cfg);
                rate(&c, &k)
            })
            .fold(0.0, f64::max)
    }

    /// The largest `|λ|` of the first-order matrix at the probe times, from
    /// its eigenvalues (the dense decomposition the bound replaces).
    fn dense_rate(sys: &System, grid: &TimeGrid) -> f64 {
        let n = sys.n_dofs();
        let m_inv = sys.inv_mass();
        over_probes(sys, grid, |c, k| {
            let mut a = DMatrix::<f64>::zeros(2 * n, 2 * n);
            for i in 0..n {
                a[(i, n + i)] = 1.0;
                for j in 0..n {
                    a[(n + i, j)] = -m_inv[i] * k[(i, j)];
                    a[(n + i, n + j)] = -m_inv[i] * c[(i, j)];
                }
            }
            a.complex_eigenvalues()
                .iter()
                .map(|l| l.norm())
                .fold(0.0, f64::max)
        })
    }

    /// [`fastest_rate`] from `C(t)`, `K(t)` built as whole matrices.
    fn dense_bound(sys: &System, grid: &TimeGrid) -> f64 {
        let n = sys.n_dofs();
        let s: Vec<f64> = sys.inv_mass().iter().map(|im| im.sqrt()).collect();
        let norm = |x: &DMatrix<f64>| {
            let scaled = DMatrix::from_fn(n, n, |i, j| (s[i] * x[(i, j)] * s[j]).abs());
            let rows = (0..n).map(|i| scaled.row(i).sum()).fold(0.0, f64::max);
            let cols = (0..n).map(|j| scaled.column(j).sum()).fold(0.0, f64::max);
            (rows * cols).sqrt()
        };
        over_probes(sys, grid, |c, k| rate_bound(norm(c), norm(k)))
    }

    /// The bound is at least the eigenvalues' rate, and not far above it
    /// (so that it asks for few more substeps), and the sparse sums give the
    /// whole matrices' bound, on the paper case, with 10 modes per span,
    /// and on pseudo-random valid models: vehicles of
    /// varied masses and suspensions, trains of one to three of them,
    /// spans of varied lengths and sections, stiff and soft contacts, and
    /// speeds from 20 to 110 m/s.
    #[test]
    fn the_bound_is_never_below_the_eigenvalues() {
        let g = TimeGrid::new(2.0, 0.001);
        let paper = paper_system();
        let ten = paper_system_on(Vehicle::four_axle(&FourAxleParams::paper()), 10);
        for sys in [&paper, &ten] {
            let (bound, dense) = (fastest_rate(sys, &g), dense_rate(sys, &g));
            assert!(bound >= dense, "{bound} < {dense}");
            let whole = dense_bound(sys, &g);
            assert!(
                (bound - whole).abs() <= 1e-12 * whole,
                "{bound} against {whole}"
            );
            assert!(bound <= 1.2 * dense, "{bound} against {dense}");
        }
        let mut seed = 3u64;
        let mut rnd = |lo: f64, hi: f64| {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            lo + (hi - lo) * ((seed >> 11) as f64 / (1u64 << 53) as f64)
        };
        for case in 0..24 {
            let p = FourAxleParams::paper();
            let coach = |rnd: &mut dyn FnMut(f64, f64) -> f64| {
                Vehicle::four_axle(&FourAxleParams {
                    body_mass: p.body_mass * rnd(0.5, 1.5),
                    body_pitch_inertia: p.body_pitch_inertia * rnd(0.5, 1.5),
                    bogie_mass: p.bogie_mass * rnd(0.5, 1.5),
                    bogie_pitch_inertia: p.bogie_pitch_inertia * rnd(0.5, 1.5),
                    wheelset_mass: p.wheelset_mass * rnd(0.5, 1.5),
                    primary_stiffness: p.primary_stiffness * rnd(0.2, 5.0),
                    primary_damping: p.primary_damping * rnd(0.2, 5.0),
                    secondary_stiffness: p.secondary_stiffness * rnd(0.2, 5.0),
                    secondary_damping: p.secondary_damping * rnd(0.2, 5.0),
                    half_bogie_distance: p.half_bogie_distance * rnd(0.7, 1.3),
                    half_axle_distance: p.half_axle_distance * rnd(0.8, 1.2),
                })
            };
            let coaches = 1 + case % 3;
            let vehicles: Vec<Vehicle> = (0..coaches).map(|_| coach(&mut rnd)).collect();
            let vehicle = Vehicle::train(&vehicles, &vec![rnd(2.0, 10.0); coaches]);
            let spans: Vec<(f64, f64, f64, f64)> = (0..1 + case % 4)
                .map(|_| {
                    let l = rnd(10.0, 40.0);
                    (
                        l,
                        2.459e11 * rnd(0.2, 3.0),
                        3.14e4 * rnd(0.5, 2.0),
                        rnd(0.005, 0.05),
                    )
                })
                .collect();
            let modes = 1 + case % 6;
            let contact = Contact {
                stiffness: 1.5e8 * rnd(0.01, 10.0),
                damping: 1.8e5 * rnd(0.1, 10.0),
            };
            let bridge = Bridge::simply_supported(&spans, modes);
            let sys = System::new(vehicle, bridge, contact, rnd(20.0, 110.0), 9.81);
            let g = TimeGrid::new(rnd(0.5, 3.0), 0.001);
            let (bound, dense) = (fastest_rate(&sys, &g), dense_rate(&sys, &g));
            assert!(bound >= dense, "case {case}: {bound} < {dense}");
            let whole = dense_bound(&sys, &g);
            assert!(
                (bound - whole).abs() <= 1e-12 * whole,
                "case {case}: {bound} against {whole}"
            );
        }
    }

    #[test]
    fn paper_case_needs_two_substeps_per_millisecond() {
        let s = paper_system();
        let g = TimeGrid::new(2.0, 0.001);
        let rate = fastest_rate(&s, &g);
        // The 5th mode of a span (122 Hz = 767 rad/s), stiffened by the wheels.
        assert!(rate > 760.0 && rate < 1000.0, "{rate}");
        assert_eq!(auto_substeps(&s, &g, 60.0), 2);
    }
}
