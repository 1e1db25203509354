//! The coupled operator as dense matrices `M`, `C(t)`, `K(t)` (docs/physics.md,
//! "Physics in brief"). Used where matrices are the natural form:
//! the LTI solves (initial state, tests) and the perturbation's time averages.
//! Built from `Ψ_i` directly, independently of the lane kernel in
//! [`super::operator`], so the two check each other.

use nalgebra::{DMatrix, DVector};

use super::operator::Configuration;
use super::system::System;

impl System {
    /// `M`: vehicle masses and inertias, then modal masses `m l / 2`.
    pub fn mass_matrix(&self) -> DMatrix<f64> {
        DMatrix::from_diagonal(&DVector::from_iterator(
            self.n_dofs(),
            self.inv_mass().iter().map(|im| 1.0 / im),
        ))
    }

    /// `(C_0, K_0)`: suspension and modal damping / stiffness, no contact.
    pub fn base_matrices(&self) -> (DMatrix<f64>, DMatrix<f64>) {
        let n = self.n_dofs();
        let nv = self.vehicle.n_dofs();
        let (cv, kv) = self.vehicle.suspension_matrices();
        let mut c = DMatrix::zeros(n, n);
        let mut k = DMatrix::zeros(n, n);
        c.view_mut((0, 0), (nv, nv)).copy_from(&cv);
        k.view_mut((0, 0), (nv, nv)).copy_from(&kv);
        for (m, mode) in self.bridge.modes.iter().enumerate() {
            c[(nv + m, nv + m)] = mode.damping;
            k[(nv + m, nv + m)] = mode.stiffness;
        }
        (c, k)
    }

    /// `Ψ_i = [e_wi; −g_i]` and `Ψ̇_i = [0; −v·g'_i]` for a configuration.
    pub fn psi(&self, cfg: &Configuration, wheel: usize) -> (DVector<f64>, DVector<f64>) {
        let n = self.n_dofs();
        let mut psi = DVector::zeros(n);
        let mut psi_dot = DVector::zeros(n);
        psi[self.vehicle.wheelsets[wheel].dof] = 1.0;
        let w = &cfg.wheels[wheel];
        for k in 0..w.len {
            let d = self.mode_dof(w.first_mode + k);
            psi[d] = -w.g[k];
            psi_dot[d] = -self.speed * w.gp[k];
        }
        (psi, psi_dot)
    }

    /// The contact part of the operator: `(c_c Σ Ψ Ψᵀ, Σ Ψ (k_c Ψᵀ + c_c Ψ̇ᵀ))`.
    pub fn contact_matrices(&self, cfg: &Configuration) -> (DMatrix<f64>, DMatrix<f64>) {
        let n = self.n_dofs();
        let mut c = DMatrix::zeros(n, n);
        let mut k = DMatrix::zeros(n, n);
        for i in 0..self.n_wheels() {
            let (kc, cc) = (self.contacts[i].stiffness, self.contacts[i].damping);
            let (psi, psi_dot) = self.psi(cfg, i);
            c += cc * &psi * psi.transpose();
            k += &psi * (kc * psi.transpose() + cc * psi_dot.transpose());
        }
        (c, k)
    }

    /// `(C(t), K(t))` for a configuration.
    pub fn operator_matrices(&self, cfg: &Configuration) -> (DMatrix<f64>, DMatrix<f64>) {
        let (c0, k0) = self.base_matrices();
        let (cc, kc) = self.contact_matrices(cfg);
        (c0 + cc, k0 + kc)
    }
}

#[cfg(test)]
mod tests {
    use super::super::operator::Excitation;
    use super::super::testing::paper_system;
    use super::*;
    use crate::lanes::{BLOCK, StateRows};

    /// Pseudo-random `u` (±5e-4), `u̇` (±5e-3), `r` (±5e-4), `ṙ` (±5e-3) of
    /// `lanes` lanes from a linear congruential sequence at `seed`.
    fn random_block(s: &System, lanes: usize, seed: &mut u64) -> [Vec<f64>; 4] {
        let mut rnd = || {
            *seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (*seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let (n, nw) = (s.n_dofs(), s.n_wheels());
        let u = (0..n * lanes).map(|_| rnd() * 1e-3).collect();
        let v = (0..n * lanes).map(|_| rnd() * 1e-2).collect();
        let r = (0..nw * lanes).map(|_| rnd() * 1e-3).collect();
        let rd = (0..nw * lanes).map(|_| rnd() * 1e-2).collect();
        [u, v, r, rd]
    }

    /// The lane kernel and the dense matrices are two independent readings of
    /// the model's equations: they must agree to rounding on random states,
    /// with every wheel somewhere different (on span 1, on span 2, off).
    #[test]
    fn kernel_matches_dense_operator() {
        let s = paper_system();
        let n = s.n_dofs();
        let lanes = BLOCK + 3; // one full block and three single lanes
        let mut cfg = s.new_configuration();
        for t in [0.0, 0.2, 0.61, 1.2, 1.7] {
            s.configure(t, t + 1e-6, &mut cfg);
            let [u, v, r, rd] = random_block(&s, lanes, &mut 7);
            let exc = Excitation {
                r: Some(&r),
                r_dot: Some(&rd),
                stride: lanes,
                static_loads: true,
            };
            let mut a = vec![0.0; n * lanes];
            let x = StateRows::all(&u, &v, lanes);
            s.accelerations(&cfg, exc, x, &mut a, None, &mut Vec::new());

            let m = s.mass_matrix();
            let (c, k) = s.operator_matrices(&cfg);
            for l in 0..lanes {
                let col = |x: &[f64]| DVector::from_iterator(n, (0..n).map(|d| x[d * lanes + l]));
                let mut f = -(&c * col(&v) + &k * col(&u));
                for i in 0..s.n_wheels() {
                    let (psi, _) = s.psi(&cfg, i);
                    let ri = r[i * lanes + l];
                    let rdi = rd[i * lanes + l];
                    f += &psi * (s.contacts[i].stiffness * ri + s.contacts[i].damping * rdi);
                    // [0; g_i P_i] = −(Ψ_i with its wheel entry removed)·P_i
                    let mut load = -psi.clone();
                    load[s.vehicle.wheelsets[i].dof] = 0.0;
                    f += load * s.static_loads[i];
                }
                let expected = m.clone().try_inverse().unwrap() * f;
                for d in 0..n {
                    let got = a[d * lanes + l];
                    let scale = expected.amax().max(1e-30);
                    assert!(
                        (got - expected[d]).abs() <= 1e-12 * scale,
                        "t={t} lane {l} dof {d}: {got} vs {}",
                        expected[d]
                    );
                }
            }
        }
    }

    /// The gathered rows of the RK4 kernel and the scattered forces of the
    /// output path are the same arithmetic in the same order: same bits.
    #[test]
    fn gathered_rows_equal_the_scatter_bit_for_bit() {
        let s = paper_system();
        let n = s.n_dofs();
        let w = BLOCK;
        let mut cfg = s.new_configuration();
        let mut seed = 11u64;
        for (t, static_loads) in [(0.0, false), (0.2, true), (0.61, false), (1.7, true)] {
            s.configure(t, t + 1e-6, &mut cfg);
            let [u, v, r, rd] = random_block(&s, w, &mut seed);
            let exc = Excitation {
                r: Some(&r),
                r_dot: Some(&rd),
                stride: w,
                static_loads,
            };
            let (mut a, mut f) = (vec![0.0; n * w], vec![0.0; s.n_wheels() * w]);
            let fs = Some((&mut f[..], w));
            let x = StateRows::all(&u, &v, w);
            s.accelerations_block::<BLOCK>(&cfg, exc, x, (&mut a, w), fs);
            let (mut b, mut g) = (vec![0.0; n * w], vec![0.0; s.n_wheels() * w]);
            let mut scratch = Vec::new();
            s.accelerations(&cfg, exc, x, &mut b, Some(&mut g), &mut scratch);
            let bits = |x: &[f64]| x.iter().map(|y| y.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&a), bits(&b), "t = {t}");
            assert_eq!(bits(&f), bits(&g), "t = {t}");
        }
    }

    #[test]
    fn stiffness_is_not_symmetric_on_the_bridge() {
        let s = paper_system();
        let mut cfg = s.new_configuration();
        s.configure(0.2, 0.2, &mut cfg);
        let (_, k) = s.operator_matrices(&cfg);
        assert!((&k - k.transpose()).amax() > 1.0);
    }
}
