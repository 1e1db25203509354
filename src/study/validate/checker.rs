//! The checker: what a finding is, the report of one document, and the
//! order in which the format's rules run over it ([`check`]).
//!
//! Each rule is a method of [`Checker`] in the file of its concern; a rule
//! that needs the built model is not here but in `case::check`, passed in as
//! [`ModelRules`] by whoever loads a study.

use super::super::format::StudyDoc;
use super::super::keypath::KeyPath;
use super::super::number::format_number as num;

/// A rule a study breaks.
#[derive(Debug, Clone, PartialEq)]
pub struct Finding {
    /// The key the finding is about.
    pub key: KeyPath,
    /// What is wrong and what would be valid.
    pub message: String,
}

/// Result of [`check`]: errors and warnings.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Report {
    /// Rules broken; the study must not run.
    pub problems: Vec<Finding>,
    /// Things that are allowed but probably not intended.
    pub warnings: Vec<String>,
}

impl Report {
    /// Records a broken rule at `key`.
    pub fn fail(&mut self, key: KeyPath, message: impl Into<String>) {
        self.problems.push(Finding {
            key,
            message: message.into(),
        });
    }

    /// Records something allowed but probably not intended.
    pub fn warn(&mut self, message: impl Into<String>) {
        self.warnings.push(message.into());
    }
}

/// The rules that need the built model (a vehicle's DOFs, a beam's modes,
/// the HSLM trains, …), which this layer cannot build. They run on each
/// document after [`check`], see its findings and add their own; the loading
/// step above (`case::load`, `case::expand`) passes `case::check::rules`.
pub type ModelRules = fn(&StudyDoc, &mut Report);

/// Checks every rule of the study format on one document, collecting every
/// failure so that a user fixes the file in one round.
pub fn check(doc: &StudyDoc) -> Report {
    let mut c = Checker::default();
    c.name(doc);
    c.bridge(doc);
    if let Some(mf) = &doc.moving_forces {
        c.moving_forces(doc, mf);
    } else {
        c.vehicle(doc);
    }
    c.scalars(doc);
    c.analysis_blocks(doc);
    if doc.track.as_ref().is_some_and(|t| t.profile.is_some()) {
        c.profile(doc);
    } else if doc.track.as_ref().is_some_and(|t| t.spectrum.is_some()) {
        c.track(doc);
    }
    c.frequency_and_time(doc);
    if let Some(s) = &doc.solver {
        c.solver(s);
    }
    c.outputs(doc);
    c.epsd(doc);
    c.monte_carlo(doc);
    c.checks(doc);
    c.report
}

/// The report being filled, with the helpers every rule uses.
#[derive(Default)]
pub(super) struct Checker {
    pub(super) report: Report,
}

impl Checker {
    pub(super) fn fail(&mut self, key: KeyPath, message: impl Into<String>) {
        self.report.fail(key, message);
    }

    pub(super) fn warn(&mut self, message: impl Into<String>) {
        self.report.warn(message);
    }

    /// `value` must be finite and > 0.
    pub(super) fn positive(&mut self, key: KeyPath, value: f64, what: &str) {
        if !(value.is_finite() && value > 0.0) {
            self.fail(
                key,
                format!("{what} must be a finite number > 0, got {}", num(value)),
            );
        }
    }

    /// `value` must be finite and ≥ 0.
    pub(super) fn non_negative(&mut self, key: KeyPath, value: f64, what: &str) {
        if !(value.is_finite() && value >= 0.0) {
            self.fail(
                key,
                format!("{what} must be a finite number ≥ 0, got {}", num(value)),
            );
        }
    }
}
