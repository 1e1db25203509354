//! What every result file of a case shares: its leading columns (`case`,
//! the swept keys, `output`), its key-value metadata, and its atomic write
//! into the case's folder.

use serde_json::json;
use std::path::{Path, PathBuf};

use crate::error::Result;
use crate::plan::{CasePlan, StudyPlan};
use crate::store::manifest::FileInfo;
use crate::store::parquet::{Column, Table, sweep_column};
use crate::store::{Staging, sha256_hex};

/// The leading columns of every table of a case: `case`, one column per
/// swept key, and `output` (each output's `per_output` rows contiguous).
pub fn key_columns(cp: &CasePlan, per_output: usize) -> Vec<(String, Column)> {
    let outputs = cp.model.output_units();
    let rows = outputs.len() * per_output;
    let mut cols = vec![(
        "case".to_string(),
        Column::repeated_string(&cp.case.id, rows),
    )];
    for (k, v) in &cp.case.sweep {
        cols.push((k.clone(), sweep_column(v, rows)));
    }
    cols.push((
        "output".to_string(),
        Column::Dictionary {
            keys: (0..outputs.len())
                .flat_map(|o| std::iter::repeat_n(o as i32, per_output))
                .collect(),
            values: outputs.iter().map(|o| o.0.clone()).collect(),
        },
    ));
    cols
}

/// The key-value metadata every table of a case carries (program, study,
/// case, the unit of every output), then `extra`.
pub fn case_metadata(cp: &CasePlan, extra: Vec<(String, String)>) -> Vec<(String, String)> {
    let units: serde_json::Map<String, serde_json::Value> = cp
        .model
        .output_units()
        .into_iter()
        .map(|(name, unit)| (name, json!(unit)))
        .collect();
    let mut m = vec![
        (
            "vbi_study.version".to_string(),
            env!("CARGO_PKG_VERSION").to_string(),
        ),
        ("vbi_study.study".to_string(), cp.case.doc.name.clone()),
        ("vbi_study.case".to_string(), cp.case.id.clone()),
        (
            "units".to_string(),
            serde_json::Value::Object(units).to_string(),
        ),
    ];
    m.extend(extra);
    m
}

/// The folder a study's result files go to, each staged then renamed into place.
#[derive(Debug)]
pub struct StudyFolder<'a> {
    pub dir: PathBuf,
    pub staging: &'a Staging,
}

impl<'a> StudyFolder<'a> {
    /// The folder of study `sp` in output folder `out`.
    pub fn of(out: &Path, sp: &StudyPlan, staging: &'a Staging) -> Self {
        StudyFolder {
            dir: out.join(&sp.study.doc.name),
            staging,
        }
    }

    /// The folder of case `cp`'s files.
    pub fn case_dir(&self, cp: &CasePlan) -> PathBuf {
        self.dir.join(&cp.case.id)
    }

    /// Encodes a table and writes it atomically as file `name` of case
    /// `cp`; what the manifest records of it.
    pub fn write(&self, cp: &CasePlan, name: &str, table: Table) -> Result<FileInfo> {
        let rows = table.rows();
        let bytes = table.to_parquet()?;
        self.staging.write(&self.case_dir(cp).join(name), &bytes)?;
        Ok(FileInfo {
            path: format!("{}/{name}", cp.case.id),
            sha256: sha256_hex(&bytes),
            rows,
            bytes: bytes.len(),
        })
    }
}
