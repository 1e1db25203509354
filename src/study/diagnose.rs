//! Findings located in the file: a rule knows the key path it is about, the
//! user needs the line and column. Every validation error of a study — the
//! format's rules and the model's ones that run with them — is turned into a
//! [`StudyError::Invalid`] here.

use std::path::Path;

use super::error::{Problem, StudyError};
use super::keypath::KeyPath;
use super::locate::{LocationIndex, Pos};
use super::validate::Finding;

/// A swept key and where its value list is written: a finding under it
/// points there, since that is where the offending value came from.
pub type Override = (KeyPath, Option<Pos>);

/// The error listing every finding with its line and column. `case` names
/// the sweep case the findings are about.
pub fn invalid(
    path: &Path,
    case: Option<String>,
    findings: &[Finding],
    index: &LocationIndex,
    overrides: &[Override],
) -> StudyError {
    StudyError::Invalid {
        path: path.to_owned(),
        case,
        problems: locate(findings, index, overrides),
    }
}

/// Gives each finding its line and column. A finding under one of the
/// `overrides` paths (swept keys) points at the override's position instead.
fn locate(findings: &[Finding], index: &LocationIndex, overrides: &[Override]) -> Vec<Problem> {
    findings
        .iter()
        .map(|f| {
            let pos = overrides
                .iter()
                .find(|(swept, _)| f.key.starts_with(swept))
                .map(|(_, pos)| *pos)
                .unwrap_or_else(|| index.position_of(&f.key));
            Problem {
                key: f.key.to_string(),
                line: pos.map(|p| p.0),
                column: pos.map(|p| p.1),
                message: f.message.clone(),
            }
        })
        .collect()
}
