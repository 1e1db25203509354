//! `manifest.json`: the provenance of a study's results (docs/outputs.md,
//! "`manifest.json`"): the study file and its SHA-256, every case's resolved
//! parameters, the program version and build commit, the solver with its
//! convergence figures, thread count, start and end times, per-job timings,
//! and every file written with its SHA-256 and row count.
//!
//! The run writes it and `status`, `report`, `plot` and `compare` read it
//! through these types, so writer and readers agree on one definition.
//! Fields added since the first manifests read as empty when absent, and
//! non-finite numbers (written as `null`) read back as NaN.

use serde::{Deserialize, Serialize};
use serde_json::Value;
use std::path::{Path, PathBuf};

use super::float::{f64_or_nan, vec_or_nan};
use super::layout;
use crate::checks::CheckRow;
use crate::error::{Error, Result};

/// Program identity.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Program {
    pub name: String,
    pub version: String,
    pub commit: String,
}

impl Program {
    /// This build of the program.
    pub fn this() -> Self {
        Program {
            name: env!("CARGO_PKG_NAME").into(),
            version: env!("CARGO_PKG_VERSION").into(),
            commit: env!("VBI_BUILD_COMMIT").into(),
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StudyInfo {
    pub name: String,
    pub path: String,
    pub sha256: String,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunInfo {
    pub threads: usize,
    pub started: String,
    pub finished: String,
    pub jobs_computed: usize,
    pub jobs_reused: usize,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FileInfo {
    /// Relative to the study folder.
    pub path: String,
    pub sha256: String,
    pub rows: usize,
    pub bytes: usize,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BandInfo {
    pub output: String,
    #[serde(deserialize_with = "f64_or_nan")]
    pub lo_hz: f64,
    #[serde(deserialize_with = "f64_or_nan")]
    pub hi_hz: f64,
    /// `max|o_k| / max|o_0|`, k = 1 … order, maxima over the band's
    /// frequencies and the output times `convergence_every_s` apart.
    #[serde(deserialize_with = "vec_or_nan")]
    pub ratios: Vec<f64>,
    pub diverging: bool,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SolverInfo {
    pub method: String,
    pub order: Option<usize>,
    pub strict: bool,
    pub substeps: usize,
    #[serde(deserialize_with = "f64_or_nan")]
    pub internal_step_s: f64,
    pub integrator: String,
    /// Spacing (s) of the output times the convergence figures take their
    /// maxima over (and the last); perturbation solves only.
    #[serde(default)]
    pub convergence_every_s: Option<f64>,
    pub convergence: Vec<BandInfo>,
}

/// Whether a run computed a job or found its result.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum JobStatus {
    /// Computed in this run.
    Computed,
    /// From an earlier run or a sibling case.
    Reused,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JobInfo {
    pub kind: String,
    pub chunk: Option<usize>,
    pub key: String,
    #[serde(deserialize_with = "f64_or_nan")]
    pub seconds: f64,
    pub status: JobStatus,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CaseInfo {
    pub id: String,
    pub sweep: serde_json::Map<String, Value>,
    pub parameters: Value,
    pub solver: SolverInfo,
    /// Engineering checks (study key `checks`), as in `checks.parquet`.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub checks: Vec<CheckRow>,
    pub warnings: Vec<String>,
    pub files: Vec<FileInfo>,
    pub jobs: Vec<JobInfo>,
    /// What the model is (`vbi-study model`): modes, loads, crossing,
    /// resonance speeds, internal step. Absent in manifests of older runs.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model: Option<crate::overview::Overview>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    pub manifest_format: u32,
    pub study: StudyInfo,
    pub program: Program,
    pub run: RunInfo,
    pub warnings: Vec<String>,
    pub cases: Vec<CaseInfo>,
}

impl Manifest {
    /// The manifest of the study whose results are in `study_dir`.
    pub fn read(study_dir: &Path) -> Result<Self> {
        let path = layout::manifest(study_dir);
        let text = std::fs::read(&path)
            .map_err(|e| Error::io(format!("reading {}", path.display()), e))?;
        serde_json::from_slice(&text).map_err(|e| Error::Corrupt {
            path: path.clone(),
            message: format!("not a valid manifest ({e})"),
        })
    }

    /// The bytes of `manifest.json`.
    pub fn to_json(&self) -> Vec<u8> {
        serde_json::to_vec_pretty(self).expect("the manifest serialises")
    }
}

/// The study folders of output folder `out` (those with a manifest), sorted.
pub fn study_dirs(out: &Path) -> Result<Vec<PathBuf>> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(out)
        .map_err(|e| Error::io(format!("reading {}", out.display()), e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| layout::manifest(p).is_file())
        .collect();
    v.sort();
    Ok(v)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A manifest reads back as written, non-finite numbers included, and
    /// one without the fields added later reads too.
    #[test]
    fn manifests_read_back_what_was_written() {
        let band = BandInfo {
            output: "mid".into(),
            lo_hz: 1.0,
            hi_hz: 9.5,
            ratios: vec![0.5, f64::NAN],
            diverging: true,
        };
        let solver = SolverInfo {
            method: "perturbation".into(),
            order: Some(2),
            strict: false,
            substeps: 4,
            internal_step_s: 0.00025,
            integrator: "classical RK4".into(),
            convergence_every_s: Some(0.004),
            convergence: vec![band],
        };
        let m = Manifest {
            manifest_format: 1,
            study: StudyInfo {
                name: "s".into(),
                path: "s.yaml".into(),
                sha256: "ab".into(),
            },
            program: Program::this(),
            run: RunInfo {
                threads: 2,
                started: "t0".into(),
                finished: "t1".into(),
                jobs_computed: 1,
                jobs_reused: 0,
            },
            warnings: vec![],
            cases: vec![CaseInfo {
                id: "base".into(),
                sweep: serde_json::Map::new(),
                parameters: serde_json::json!({"speed": 50.0}),
                solver,
                checks: Vec::new(),
                warnings: vec!["w".into()],
                files: vec![FileInfo {
                    path: "base/moments.parquet".into(),
                    sha256: "cd".into(),
                    rows: 3,
                    bytes: 100,
                }],
                jobs: vec![JobInfo {
                    kind: "mean".into(),
                    chunk: None,
                    key: "k".into(),
                    seconds: 0.5,
                    status: JobStatus::Computed,
                }],
                model: None,
            }],
        };
        let json = m.to_json();
        let back: Manifest = serde_json::from_slice(&json).unwrap();
        assert_eq!(back.to_json(), json);
        assert!(back.cases[0].solver.convergence[0].ratios[1].is_nan());
        assert!(String::from_utf8_lossy(&json).contains("\"status\": \"computed\""));

        let mut old: Value = serde_json::from_slice(&json).unwrap();
        old["cases"][0]["solver"]
            .as_object_mut()
            .unwrap()
            .remove("convergence_every_s");
        let old: Manifest = serde_json::from_value(old).unwrap();
        assert_eq!(old.cases[0].solver.convergence_every_s, None);
    }
}
