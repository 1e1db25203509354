//! Reading a study folder's result files back for figures and reports, one
//! case at a time (a sweep's cases are never all in memory at once).

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};
use crate::store::manifest::{self, CaseInfo, Manifest};
use crate::store::parquet::{self, ReadTable};

/// What every case's figures need: its names, parameters and units.
pub struct CaseHead {
    pub study: String,
    pub case: String,
    pub sweep: serde_json::Map<String, serde_json::Value>,
    /// The case's resolved study parameters (the manifest's).
    pub parameters: serde_json::Value,
    /// Output → SI unit, from the files' metadata.
    pub units: HashMap<String, String>,
    /// Output names in file order.
    pub outputs: Vec<String>,
}

/// A spectral case's result files.
pub struct CaseData {
    pub head: CaseHead,
    pub moments: ReadTable,
    pub epsd: ReadTable,
    pub mc: Option<ReadTable>,
    pub paths: Option<ReadTable>,
    pub kappa: f64,
}

/// A deterministic case's result files (`moving_forces`, `track.profile`).
pub struct HistoryData {
    pub head: CaseHead,
    pub history: ReadTable,
    pub peaks: ReadTable,
}

/// One case of either kind (one is held at a time: boxing saves nothing).
#[allow(clippy::large_enum_variant)]
pub enum Case {
    Spectral(CaseData),
    History(HistoryData),
}

impl Case {
    pub fn head(&self) -> &CaseHead {
        match self {
            Case::Spectral(c) => &c.head,
            Case::History(h) => &h.head,
        }
    }
}

fn optional(path: &Path, columns: &[&str]) -> Result<Option<ReadTable>> {
    if path.is_file() {
        parquet::read_compact(path, columns).map(Some)
    } else {
        Ok(None)
    }
}

/// The columns the figures and summaries read (a file's keys and swept
/// columns are left on disk).
const MOMENTS: [&str; 6] = ["output", "t", "mean", "sd", "lower", "upper"];
const EPSD: [&str; 4] = ["output", "t", "f_hz", "epsd"];
const MC: [&str; 4] = ["output", "t", "mean", "sd"];
const PATHS: [&str; 4] = ["output", "sample", "t", "value"];
const HISTORY: [&str; 3] = ["output", "t", "value"];

/// The study folders of an output folder (those with a manifest); an
/// error when there are none.
pub fn study_dirs(dir: &Path) -> Result<Vec<PathBuf>> {
    if !dir.is_dir() {
        return Err(Error::Usage(format!(
            "{} is not an output folder (run `vbi-study run STUDY --out {}` first)",
            dir.display(),
            dir.display()
        )));
    }
    let v = manifest::study_dirs(dir)?;
    if v.is_empty() {
        return Err(Error::Usage(format!(
            "{} holds no study results (no <study>/manifest.json); run `vbi-study run STUDY --out {}` first",
            dir.display(),
            dir.display()
        )));
    }
    Ok(v)
}

/// Which studies and cases a command draws: all, or those named.
#[derive(Debug, Clone, Default)]
pub struct Filter {
    pub studies: Vec<String>,
    pub cases: Vec<String>,
}

impl Filter {
    /// The study folders of `dir` this filter keeps; an error naming the
    /// studies there when a named one is not.
    pub fn study_dirs(&self, dir: &Path) -> Result<Vec<PathBuf>> {
        let all = study_dirs(dir)?;
        let name = |p: &PathBuf| p.file_name().map(|n| n.to_string_lossy().into_owned());
        if let Some(missing) = self
            .studies
            .iter()
            .find(|s| !all.iter().any(|p| name(p).as_deref() == Some(s.as_str())))
        {
            let names: Vec<String> = all.iter().filter_map(name).collect();
            return Err(Error::Usage(format!(
                "--study {missing}: {} holds no such study; it holds {}",
                dir.display(),
                names.join(", ")
            )));
        }
        Ok(all
            .into_iter()
            .filter(|p| {
                self.studies.is_empty() || name(p).is_some_and(|n| self.studies.contains(&n))
            })
            .collect())
    }

    /// The cases of manifest `m` this filter keeps (all without `--case`).
    pub fn cases<'a>(&self, m: &'a Manifest) -> Vec<&'a CaseInfo> {
        m.cases
            .iter()
            .filter(|c| self.cases.is_empty() || self.cases.contains(&c.id))
            .collect()
    }

    /// An error for each `--case` that no kept study has.
    pub fn check_cases(&self, manifests: &[Manifest]) -> Result<()> {
        for c in &self.cases {
            if !manifests.iter().any(|m| m.cases.iter().any(|k| &k.id == c)) {
                let ids: Vec<&str> = manifests
                    .iter()
                    .flat_map(|m| m.cases.iter().map(|k| k.id.as_str()))
                    .take(12)
                    .collect();
                return Err(Error::Usage(format!(
                    "--case {c}: no such case in the chosen studies; their cases include {}",
                    ids.join(", ")
                )));
            }
        }
        Ok(())
    }
}

fn head(m: &Manifest, c: &CaseInfo, first: &ReadTable) -> CaseHead {
    let units: HashMap<String, String> = first
        .metadata
        .get("units")
        .and_then(|u| serde_json::from_str(u).ok())
        .unwrap_or_default();
    let outputs = first.output_names();
    CaseHead {
        study: m.study.name.clone(),
        case: c.id.clone(),
        sweep: c.sweep.clone(),
        parameters: c.parameters.clone(),
        units,
        outputs,
    }
}

/// Reads case `c` of the study in `study_dir` (manifest `m`): a
/// deterministic case when it has a `history.parquet`, else a spectral one.
pub fn load_case(study_dir: &Path, m: &Manifest, c: &CaseInfo) -> Result<Case> {
    let dir = study_dir.join(&c.id);
    let history = dir.join("history.parquet");
    if history.is_file() {
        let peaks = parquet::read(&dir.join("peaks.parquet"))?;
        let history = parquet::read_compact(&history, &HISTORY)?;
        return Ok(Case::History(HistoryData {
            head: head(m, c, &peaks),
            history,
            peaks,
        }));
    }
    let moments = parquet::read_compact(&dir.join("moments.parquet"), &MOMENTS)?;
    let epsd = parquet::read_compact(&dir.join("epsd.parquet"), &EPSD)?;
    let kappa = moments
        .metadata
        .get("bounds_sigma")
        .and_then(|k| k.parse().ok())
        .unwrap_or(3.0);
    Ok(Case::Spectral(CaseData {
        head: head(m, c, &moments),
        mc: optional(&dir.join("mc.parquet"), &MC)?,
        paths: optional(&dir.join("mc_paths.parquet"), &PATHS)?,
        moments,
        epsd,
        kappa,
    }))
}

/// Column `col` at rows `idx` (empty when the column is absent).
pub fn pick(t: &ReadTable, col: &str, idx: &[usize]) -> Vec<f64> {
    match t.floats.get(col) {
        Some(c) => idx.iter().map(|&i| c[i]).collect(),
        None => Vec::new(),
    }
}
