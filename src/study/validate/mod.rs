//! Physics validation of a parsed study: the rules a type cannot express.
//!
//! Every rule runs and every failure is collected, so a user fixes the file
//! in one round instead of one error per run. Each finding carries the key
//! path it is about; the loader (`diagnose.rs`) turns paths into lines and
//! columns.
//!
//! * `checker.rs` — [`Finding`], [`Report`], the rule order ([`check`]).
//! * `scalars.rs` — name, speed, gravity, bounds_sigma.
//! * `bridge.rs`, `vehicle.rs` — the bridge; the vehicle or train.
//! * `analysis.rs` — which blocks each analysis needs; solver, EPSD, Monte Carlo.
//! * `track.rs`, `grid.rs` — the spectrum; the frequency band and time grid.
//! * `deterministic.rs` — `moving_forces` and `track.profile`.
//! * `outputs.rs`, `checks.rs` — the outputs, and the outputs each check reads.
//! * `warnings.rs` — whether the frequency grid resolves the bridge's modes.

mod analysis;
mod bridge;
mod checker;
mod checks;
mod deterministic;
mod grid;
mod outputs;
mod scalars;
mod track;
mod vehicle;
mod warnings;

pub use checker::{Finding, Report, check};
pub use checks::{CheckedKind, checked_outputs};

#[cfg(test)]
mod tests;
