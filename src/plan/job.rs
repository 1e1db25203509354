//! One job of the graph: what it computes and the content key it is stored under.

use serde_json::Value;
use std::fmt;
use std::ops::Range;

/// What a job computes.
#[derive(Debug, Clone, PartialEq)]
pub enum JobKind {
    Mean,
    Frf {
        chunk: usize,
        range: Range<usize>,
    },
    /// A batch of Monte Carlo samples; runs after its case's spectral
    /// results exist (it counts samples outside their bounds).
    MonteCarlo {
        batch: usize,
        samples: Range<u64>,
    },
    /// The whole deterministic history of a `moving_forces` or `track.profile` case.
    History,
}

impl JobKind {
    /// The kind's name in job records and the manifest.
    pub fn name(&self) -> &'static str {
        match self {
            JobKind::Mean => "mean",
            JobKind::Frf { .. } => "frf",
            JobKind::MonteCarlo { .. } => "mc",
            JobKind::History => "history",
        }
    }

    /// The number of an FRF chunk or a Monte Carlo batch in its case.
    pub fn chunk(&self) -> Option<usize> {
        match self {
            JobKind::Frf { chunk, .. } => Some(*chunk),
            JobKind::MonteCarlo { batch, .. } => Some(*batch),
            JobKind::Mean | JobKind::History => None,
        }
    }

    /// Whether the job needs its case's spectral results (a Monte Carlo
    /// batch), so runs in the second stage.
    pub fn is_monte_carlo(&self) -> bool {
        matches!(self, JobKind::MonteCarlo { .. })
    }
}

/// `mean`, `frf chunk 3`, `mc batch 0`, `history`: how messages name a job.
impl fmt::Display for JobKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            JobKind::Frf { chunk, .. } => write!(f, "frf chunk {chunk}"),
            JobKind::MonteCarlo { batch, .. } => write!(f, "mc batch {batch}"),
            JobKind::Mean | JobKind::History => f.write_str(self.name()),
        }
    }
}

/// One job of the graph.
#[derive(Debug, Clone)]
pub struct Job {
    pub key: String,
    pub parts: Value,
    pub kind: JobKind,
    /// The first case that needs the job: `(study, case)` indices.
    pub owner: (usize, usize),
    /// Human-readable origin, stored in the record.
    pub labels: Value,
    /// Estimated cost (arbitrary units, proportional to flops).
    pub cost: f64,
}
