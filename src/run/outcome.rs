//! What the reduction of one case produced, for the manifest and the
//! run's summary.

use crate::checks::CheckRow;
use crate::stats::ConvergenceBand;
use crate::store::manifest::FileInfo;

/// The files, figures and notes of a reduced case.
#[derive(Debug, Clone, Default)]
pub struct CaseOutcome {
    pub files: Vec<FileInfo>,
    /// The perturbation series' convergence figures (spectral cases).
    pub convergence: Vec<ConvergenceBand>,
    pub warnings: Vec<String>,
    /// Monte Carlo notes (samples outside the bounds).
    pub mc_notes: Vec<String>,
    /// The case's engineering checks (empty without `checks`).
    pub checks: Vec<CheckRow>,
}
