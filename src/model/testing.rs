//! Small systems shared by the unit tests of several modules.

use super::bridge::Bridge;
use super::system::{Contact, System};
use super::vehicle::{FourAxleParams, Vehicle};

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
