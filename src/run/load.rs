//! The loading step every command that reads studies starts with: each
//! study file loaded, validated and expanded into its cases before any
//! work, names checked to differ; and `validate`, which stops there and
//! reports what it found.

use std::collections::HashMap;
use std::fmt;
use std::path::PathBuf;

use crate::case;
use crate::error::{Error, Result};
use crate::study::{Case, LoadedStudy};

/// Cases above which a sweep needs `--yes`.
pub const MAX_CASES_WITHOUT_YES: usize = 10_000;

/// Loads, validates and expands every study before any work.
pub fn load_all(paths: &[PathBuf], yes: bool) -> Result<Vec<(LoadedStudy, Vec<Case>)>> {
    let max = if yes {
        usize::MAX
    } else {
        MAX_CASES_WITHOUT_YES
    };
    let mut out = Vec::new();
    let mut names: HashMap<String, PathBuf> = HashMap::new();
    for p in paths {
        let s = case::load(p)?;
        if let Some(other) = names.insert(s.doc.name.clone(), p.clone()) {
            return Err(Error::Usage(format!(
                "{} and {} both have `name: {}`; each study writes to its own folder, so names must differ",
                other.display(),
                p.display(),
                s.doc.name
            )));
        }
        let cases = case::expand(&s, max)?;
        out.push((s, cases));
    }
    Ok(out)
}

/// The studies' and cases' warnings, sorted, each once.
pub fn load_warnings(loaded: &[(LoadedStudy, Vec<Case>)]) -> Vec<String> {
    let mut out: Vec<String> = loaded
        .iter()
        .flat_map(|(s, cases)| {
            s.warnings
                .iter()
                .chain(cases.iter().flat_map(|c| &c.warnings))
                .cloned()
        })
        .collect();
    out.sort();
    out.dedup();
    out
}

/// What `validate` found in one study; displays as its `ok` line.
#[derive(Debug, Clone)]
pub struct Validated {
    pub path: PathBuf,
    pub name: String,
    pub cases: usize,
    /// The study's, its cases' and their models' warnings, sorted, each once.
    pub warnings: Vec<String>,
    /// The defaults applied to keys the file does not give (`key = value (what)`).
    pub defaults: Vec<String>,
}

/// Loads every study and resolves its spectral cases' models (which warn
/// about what loading alone cannot see), computing nothing.
pub fn validate(paths: &[PathBuf], yes: bool) -> Result<Vec<Validated>> {
    let loaded = load_all(paths, yes)?;
    Ok(loaded
        .iter()
        .map(|(s, cases)| {
            let resolved: Vec<String> = cases
                .iter()
                .filter(|c| !c.doc.is_deterministic())
                .flat_map(|c| crate::case::resolve(&c.doc).warnings)
                .collect();
            let mut warnings: Vec<String> = s
                .warnings
                .iter()
                .chain(cases.iter().flat_map(|c| &c.warnings))
                .chain(&resolved)
                .cloned()
                .collect();
            warnings.sort();
            warnings.dedup();
            Validated {
                path: s.path.clone(),
                name: s.doc.name.clone(),
                cases: cases.len(),
                warnings,
                defaults: crate::study::defaults::applied(&s.doc, &s.source),
            }
        })
        .collect())
}

impl fmt::Display for Validated {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}: ok — study `{}`, {} case{}, {} warning{}",
            self.path.display(),
            self.name,
            self.cases,
            if self.cases == 1 { "" } else { "s" },
            self.warnings.len(),
            if self.warnings.len() == 1 { "" } else { "s" }
        )?;
        for d in &self.defaults {
            write!(f, "\n  default: {d}")?;
        }
        Ok(())
    }
}
