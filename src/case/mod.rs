//! A study case resolved into model objects: the bridge between the file
//! format ([`crate::study`]) and the physics ([`crate::model`],
//! [`crate::solve`]).
//!
//! It is also the program's loading step: [`load`] and [`expand`] are the
//! study loader and sweep with the rules that need a built model
//! (`check.rs`), so a study that loads here resolves without panics.
//!
//! * `vehicle.rs`, `system.rs`, `outputs.rs` — the vehicle or train, the
//!   bridge and the coupled system, the outputs' observables.
//! * `spectral.rs` — [`ResolvedCase`], a random analysis ready to solve.
//! * [`history`] — [`HistoryCase`], a deterministic time history.
//! * `check.rs`, `resolution.rs` — the model's rules and warnings.

use std::path::Path;

use crate::study::{self, Case, LoadedStudy, StudyError};

mod check;
pub mod history;
mod outputs;
mod resolution;
mod spectral;
mod system;
mod vehicle;

#[cfg(test)]
mod corpus_tests;

pub use history::{HistoryCase, resolve_history};
pub use outputs::{NamedOutput, outputs};
pub use spectral::{MonteCarlo, ResolvedCase, resolve, spectrum};
pub use system::{bridge, system};
pub use vehicle::{VehicleError, four_axle_params, vehicle};

/// Reads, parses and validates one study file with every rule, the model's
/// included; see [`study::load()`].
pub fn load(path: &Path) -> Result<LoadedStudy, StudyError> {
    study::load(path, check::rules)
}

/// [`load`] for bytes already in memory (the fuzz target's entry point).
pub fn load_bytes(path: &Path, bytes: Vec<u8>) -> Result<LoadedStudy, StudyError> {
    study::load_bytes(path, bytes, check::rules)
}

/// The cases of a study's sweep, each validated with every rule, the
/// model's included; see [`study::expand`].
pub fn expand(study: &LoadedStudy, max_cases: usize) -> Result<Vec<Case>, StudyError> {
    study::expand(study, max_cases, check::rules)
}

#[cfg(test)]
mod tests {
    use crate::study::tests_support::study;

    #[test]
    fn case_warnings_are_per_case() {
        let c = match super::expand(&study("sweep:\n  frequency.points: [1000, 100]\n"), 10_000) {
            Ok(c) => c,
            Err(e) => panic!("{e}"),
        };
        assert!(c[0].warnings.is_empty());
        assert!(c[1].warnings.iter().any(|w| w.contains("too coarse")));
    }
}
