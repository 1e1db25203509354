//! The coupled train–bridge model (physics contract, "Coupled equations"):
//!
//! ```text
//! M ü + C(t) u̇ + K(t) u = Σ_i Ψ_i (k_c r_i + c_c ṙ_i) + Σ_i [0 ; g_i P_i]
//! C(t) = C_0 + c_c Σ Ψ_i Ψ_iᵀ,   K(t) = K_0 + Σ Ψ_i (k_c Ψ_iᵀ + c_c Ψ̇_iᵀ)
//! ```
//!
//! with `u = [vehicle DOFs; bridge modal coordinates q]`, `Ψ_i = [e_wi; −g_i]`,
//! `g_i = φ(x_i(t))` over all modes. Pure data and arithmetic: no I/O.
//!
//! [`operator`] evaluates the right-hand side for many independent
//! right-hand sides ("lanes") at once — frequencies of the FRF, or Monte
//! Carlo samples — sharing one real time-varying operator; [`dense`] builds
//! the same operator as matrices, for the LTI solves, the perturbation's
//! time averages and the tests.

pub mod bridge;
pub mod dense;
pub(crate) mod elements;
pub mod hslm;
pub mod library;
pub mod observable;
pub mod operator;
pub mod quadrature;
pub mod vehicle;

pub use bridge::{Bridge, Mode, Span};
use elements::ElementTable;
pub use observable::{Observable, Quantity};
pub use operator::{BLOCK, Configuration, Excitation, blocks};
pub use vehicle::{ArticulatedParams, FourAxleParams, TwoAxleParams, Vehicle};

/// Linear wheel–rail contact spring and dashpot (paper Eq. 30).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Contact {
    /// `k_c` (N/m).
    pub stiffness: f64,
    /// `c_c` (N·s/m).
    pub damping: f64,
}

/// The coupled system of one case: a vehicle at constant speed over a bridge.
#[derive(Debug, Clone, PartialEq)]
pub struct System {
    pub vehicle: Vehicle,
    pub bridge: Bridge,
    /// Contact spring and dashpot of every wheelset, front to back.
    pub contacts: Vec<Contact>,
    /// `v` (m/s).
    pub speed: f64,
    /// Static wheel loads `P_i` (N), front to back.
    pub static_loads: Vec<f64>,
    /// Diagonal of `M⁻¹` over all DOFs (vehicle, then bridge modes).
    inv_mass: Vec<f64>,
    /// The vehicle's elements flattened for the block kernel (boxed: a
    /// `System` is moved around by value in case descriptions).
    elements: Box<ElementTable>,
}

impl System {
    /// Couples a vehicle and a bridge with the same contact under every
    /// wheelset; `gravity` (m/s²) sets the static loads.
    pub fn new(
        vehicle: Vehicle,
        bridge: Bridge,
        contact: Contact,
        speed: f64,
        gravity: f64,
    ) -> Self {
        let contacts = vec![contact; vehicle.wheelsets.len()];
        Self::with_contacts(vehicle, bridge, contacts, speed, gravity)
    }

    /// Couples a vehicle (or train) and a bridge with one contact per
    /// wheelset (`contacts[i]` under wheelset `i`, front to back).
    pub fn with_contacts(
        vehicle: Vehicle,
        bridge: Bridge,
        contacts: Vec<Contact>,
        speed: f64,
        gravity: f64,
    ) -> Self {
        assert_eq!(
            contacts.len(),
            vehicle.wheelsets.len(),
            "one contact per wheelset"
        );
        let stiffness: Vec<f64> = contacts.iter().map(|c| c.stiffness).collect();
        let static_loads = vehicle.static_wheel_loads(&stiffness, gravity);
        let inv_mass = vehicle
            .mass_diagonal()
            .into_iter()
            .chain(bridge.modes.iter().map(|m| m.mass))
            .map(|m| 1.0 / m)
            .collect();
        System {
            elements: Box::new(ElementTable::new(&vehicle)),
            vehicle,
            bridge,
            contacts,
            speed,
            static_loads,
            inv_mass,
        }
    }

    /// Vehicle DOFs plus bridge modes.
    pub fn n_dofs(&self) -> usize {
        self.vehicle.n_dofs() + self.bridge.n_modes()
    }

    pub fn n_wheels(&self) -> usize {
        self.vehicle.wheelsets.len()
    }

    /// Index of bridge mode `m` in the coupled DOF vector.
    pub fn mode_dof(&self, m: usize) -> usize {
        self.vehicle.n_dofs() + m
    }

    pub fn inv_mass(&self) -> &[f64] {
        &self.inv_mass
    }

    /// `x_i(t) = v·t − e_i` (m).
    pub fn wheel_position(&self, wheel: usize, t: f64) -> f64 {
        self.speed * t - self.vehicle.wheelsets[wheel].offset
    }

    /// Times in the open interval `(0, end)` at which some wheel crosses a
    /// support, sorted and de-duplicated: `(X_s + e_i)/v`.
    pub fn crossing_times(&self, end: f64) -> Vec<f64> {
        let mut ts: Vec<f64> = self
            .bridge
            .supports()
            .iter()
            .flat_map(|x| {
                self.vehicle
                    .wheelsets
                    .iter()
                    .map(move |w| (x + w.offset) / self.speed)
            })
            .filter(|&t| t > 0.0 && t < end)
            .collect();
        ts.sort_by(f64::total_cmp);
        ts.dedup_by(|a, b| (*a - *b).abs() <= 1e-12 * end);
        ts
    }
}

#[cfg(test)]
pub(crate) mod testing {
    //! Small systems shared by the unit tests of several modules.
    use super::*;

    /// The paper's case (Tables 1–2) at 60 m/s, g = 9.8.
    pub fn paper_system() -> System {
        paper_system_with(Vehicle::four_axle(&FourAxleParams::paper()))
    }

    /// `vehicle` (or a train) on the paper's bridge and contact, 60 m/s.
    pub fn paper_system_with(vehicle: Vehicle) -> System {
        paper_system_on(vehicle, 5)
    }

    /// `vehicle` on the paper's bridge with `modes` modes per span.
    pub fn paper_system_on(vehicle: Vehicle, modes: usize) -> System {
        System::new(
            vehicle,
            Bridge::simply_supported(&[(30.0, 2.459e11, 3.14e4, 0.01); 3], modes),
            Contact {
                stiffness: 1.5e8,
                damping: 1.8e5,
            },
            60.0,
            9.8,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crossing_times_of_the_paper_case() {
        let s = testing::paper_system();
        let ts = s.crossing_times(2.0);
        // 4 supports × 4 wheels, minus wheel 1 entering at t = 0.
        assert_eq!(ts.len(), 15);
        for t in [0.5, 1.0, 1.5, 17.5 / 60.0, 50.0 / 60.0] {
            assert!(ts.iter().any(|&x| (x - t).abs() < 1e-12), "{t}");
        }
    }
}
