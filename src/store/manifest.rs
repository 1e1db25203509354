//! `manifest.json`: the provenance of a study's results (study-format
//! contract): the study file and its SHA-256, every case's resolved
//! parameters, the program version and build commit, the solver with its
//! convergence figures, thread count, start and end times, per-job timings,
//! and every file written with its SHA-256 and row count.

use serde::Serialize;
use serde_json::Value;

/// Program identity.
#[derive(Debug, Clone, Serialize)]
pub struct Program {
    pub name: &'static str,
    pub version: &'static str,
    pub commit: &'static str,
}

impl Program {
    pub fn this() -> Self {
        Program {
            name: env!("CARGO_PKG_NAME"),
            version: env!("CARGO_PKG_VERSION"),
            commit: env!("VBI_BUILD_COMMIT"),
        }
    }
}

#[derive(Debug, Clone, Serialize)]
pub struct StudyInfo {
    pub name: String,
    pub path: String,
    pub sha256: String,
}

#[derive(Debug, Clone, Serialize)]
pub struct RunInfo {
    pub threads: usize,
    pub started: String,
    pub finished: String,
    pub jobs_computed: usize,
    pub jobs_reused: usize,
}

#[derive(Debug, Clone, Serialize)]
pub struct FileInfo {
    pub path: String,
    pub sha256: String,
    pub rows: usize,
    pub bytes: usize,
}

#[derive(Debug, Clone, Serialize)]
pub struct BandInfo {
    pub output: String,
    pub lo_hz: f64,
    pub hi_hz: f64,
    /// `max|o_k| / max|o_0|`, k = 1 … order, maxima over the band's
    /// frequencies and the output times `convergence_every_s` apart.
    pub ratios: Vec<f64>,
    pub diverging: bool,
}

#[derive(Debug, Clone, Serialize)]
pub struct SolverInfo {
    pub method: String,
    pub order: Option<usize>,
    pub strict: bool,
    pub substeps: usize,
    pub internal_step_s: f64,
    pub integrator: &'static str,
    /// Spacing (s) of the output times the convergence figures take their
    /// maxima over (and the last); perturbation solves only.
    pub convergence_every_s: Option<f64>,
    pub convergence: Vec<BandInfo>,
}

#[derive(Debug, Clone, Serialize)]
pub struct JobInfo {
    pub kind: String,
    pub chunk: Option<usize>,
    pub key: String,
    pub seconds: f64,
    /// `computed` in this run, or `reused` from an earlier run or a sibling case.
    pub status: &'static str,
}

#[derive(Debug, Clone, Serialize)]
pub struct CaseInfo {
    pub id: String,
    pub sweep: serde_json::Map<String, Value>,
    pub parameters: Value,
    pub solver: SolverInfo,
    /// Engineering checks (study key `checks`), as in `checks.parquet`.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub checks: Vec<crate::checks::CheckRow>,
    pub warnings: Vec<String>,
    pub files: Vec<FileInfo>,
    pub jobs: Vec<JobInfo>,
}

#[derive(Debug, Clone, Serialize)]
pub struct Manifest {
    pub manifest_format: u32,
    pub study: StudyInfo,
    pub program: Program,
    pub run: RunInfo,
    pub warnings: Vec<String>,
    pub cases: Vec<CaseInfo>,
}
