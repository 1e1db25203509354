//! Validation of a parsed study: the rules of the format that a type cannot
//! express.
//!
//! Every rule runs and every failure is collected, so a user fixes the file
//! in one round instead of one error per run. Each finding carries the key
//! path it is about; the loader (`diagnose.rs`) turns paths into lines and
//! columns. Rules that need the built model (the vehicle's DOFs, a
//! continuous beam's modes, tabulated shapes, the HSLM trains, a profile's
//! coverage) are not here: this layer sits below the model, so they live in
//! `case::check` and reach the loader as [`ModelRules`].
//!
//! * `checker.rs` — [`Finding`], [`Report`], the rule order ([`check`]).
//! * `scalars.rs` — name, speed, gravity, bounds_sigma.
//! * `bridge.rs`, `vehicle.rs` — the structure's numbers.
//! * `analysis.rs` — which blocks each analysis needs; solver, EPSD, Monte Carlo.
//! * `track.rs`, `grid.rs` — the spectrum; the frequency band and time grid.
//! * `deterministic.rs` — `moving_forces` and `track.profile`.
//! * `outputs.rs`, `checks.rs` — the outputs, and the outputs each check reads.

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

pub use bridge::MAX_MODES_PER_SPAN;
pub use checker::{Finding, ModelRules, Report, check};
pub use checks::{CheckedKind, checked_outputs};

#[cfg(test)]
mod tests;
