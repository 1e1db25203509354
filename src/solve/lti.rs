//! The stationary state of the vehicle on rigid track: the initial condition
//! of every FRF solve (docs/physics.md, "Physics in brief").

use nalgebra::{DMatrix, DVector};
use num_complex::Complex64;

use crate::model::System;

/// `Y_v(ω)` solving `(−ω² m_v + jω c_v' + k_v') Y_v = Σ_i e_wi (k_c + jω c_c) e^{−jω e_i/v}`,
/// `c_v'`, `k_v'` with the contact terms on the wheel diagonal: the response
/// of the vehicle running on rigid track over the track wave `e^{jΩx}`.
pub fn vehicle_on_rigid_track(sys: &System, omega: f64) -> Vec<Complex64> {
    let veh = &sys.vehicle;
    let n = veh.n_dofs();
    let (c, k) = veh.suspension_matrices();
    let m = veh.mass_diagonal();
    let jw = Complex64::new(0.0, omega);
    let mut a =
        DMatrix::<Complex64>::from_fn(n, n, |i, j| Complex64::from(k[(i, j)]) + jw * c[(i, j)]);
    for (i, mi) in m.iter().enumerate() {
        a[(i, i)] -= omega * omega * mi;
    }
    let mut rhs = DVector::<Complex64>::zeros(n);
    for (w, contact) in veh.wheelsets.iter().zip(&sys.contacts) {
        let input = Complex64::from(contact.stiffness) + jw * contact.damping;
        a[(w.dof, w.dof)] += input;
        rhs[w.dof] += input * Complex64::from_polar(1.0, -omega * w.offset / sys.speed);
    }
    a.lu()
        .solve(&rhs)
        .expect("a damped vehicle on contact springs has a regular dynamic stiffness")
        .iter()
        .copied()
        .collect()
}
