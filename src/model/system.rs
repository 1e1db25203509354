//! The coupled system of one case: a vehicle (or train) at constant speed
//! over a bridge, coupled by a linear contact under every wheelset, with
//! the static wheel loads and the diagonal mass its kernels read.

use super::bridge::Bridge;
use super::elements::ElementTable;
use super::vehicle::Vehicle;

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

    /// The vehicle's elements in the kernel's flat form.
    pub(crate) fn elements(&self) -> &ElementTable {
        &self.elements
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
mod tests {
    #[test]
    fn crossing_times_of_the_paper_case() {
        let s = super::super::testing::paper_system();
        let ts = s.crossing_times(2.0);
        // 4 supports × 4 wheels, minus wheel 1 entering at t = 0.
        assert_eq!(ts.len(), 15);
        for t in [0.5, 1.0, 1.5, 17.5 / 60.0, 50.0 / 60.0] {
            assert!(ts.iter().any(|&x| (x - t).abs() < 1e-12), "{t}");
        }
    }
}
