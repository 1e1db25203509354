//! A study case resolved into model objects: the bridge between the file
//! format ([`crate::study`]) and the physics ([`crate::model`],
//! [`crate::solve`]). Pure: no I/O.
//!
//! * `vehicle.rs`, `system.rs`, `outputs.rs` — the vehicle or train, the
//!   bridge and the coupled system, the outputs' observables.
//! * `spectral.rs` — [`ResolvedCase`], a random analysis ready to solve.
//! * [`history`] — [`HistoryCase`], a deterministic time history.

pub mod history;
mod outputs;
mod spectral;
mod system;
mod vehicle;

pub use history::{HistoryCase, resolve_history};
pub use outputs::{NamedOutput, outputs};
pub use spectral::{MonteCarlo, ResolvedCase, resolve, spectrum};
pub use system::{bridge, system};
pub use vehicle::{VehicleError, four_axle_params, vehicle};
