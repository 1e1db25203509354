//! What the unit tests of the study layer and of the loading step above it
//! (`case`) share: a small valid study and ways to ask about a report.

use std::path::{Path, PathBuf};

use super::format::{MovingForces, StudyDoc};
use super::load::LoadedStudy;
use super::parse::parse;
use super::validate::Report;

/// The model's rules for tests of the study layer alone: none.
pub fn format_only(_: &StudyDoc, _: &mut Report) {}

/// One paper span, the paper vehicle, a short window.
pub const TINY_YAML: &str = "\
name: tiny
bridge:
  spans:
    - {length: 30.0, EI: 2.459e11, mass_per_length: 3.14e4, damping_ratio: 0.01}
  modes_per_span: 3
vehicle:
  body:      {mass: 41750.0, pitch_inertia: 2.08e6}
  bogie:     {mass: 3040.0,  pitch_inertia: 3930.0}
  wheelset:  {mass: 1780.0}
  primary:   {stiffness: 1.18e6, damping: 3.92e4}
  secondary: {stiffness: 5.3e5,  damping: 9.02e4}
  contact:   {stiffness: 1.5e8,  damping: 1.8e5}
  half_bogie_distance: 8.75
  half_axle_distance: 1.25
speed: 60.0
track:
  spectrum: fra
  class: 6
  safety_factor: 1.0
frequency:
  min_hz: 0.6
  max_hz: 60.0
  points: 1000
time:
  end: 1.0
  step: 0.001
solver:
  method: exact
outputs:
  - {name: body_acc, dof: body.bounce, quantity: acceleration}
  - {name: mid1_disp, bridge_point: {span: 1, position: 0.5}, quantity: displacement}
  - {name: contact1, contact_force: 1}
";

pub fn tiny_doc() -> StudyDoc {
    match serde_saphyr::from_str(TINY_YAML) {
        Ok(doc) => doc,
        Err(e) => panic!("TINY_YAML must parse: {e}"),
    }
}

/// The tiny study turned into an HSLM-A4 moving-force study.
pub fn moving_force_doc() -> StudyDoc {
    let mut doc = tiny_doc();
    doc.vehicle = None;
    doc.track = None;
    doc.frequency = None;
    doc.solver = None;
    doc.outputs.retain(|o| o.bridge_point.is_some());
    doc.moving_forces = Some(MovingForces {
        hslm: Some("A4".into()),
        axles: None,
    });
    doc
}

/// A study `s.yaml` whose text is TINY_YAML plus `extra` (a sweep block),
/// parsed but not validated: what `expand` starts from.
pub fn study(extra: &str) -> LoadedStudy {
    let source = format!("{TINY_YAML}{extra}");
    let doc = match parse(Path::new("s.yaml"), &source) {
        Ok(doc) => doc,
        Err(e) => panic!("{e}"),
    };
    LoadedStudy {
        path: PathBuf::from("s.yaml"),
        sha256: String::new(),
        doc,
        warnings: Vec::new(),
        source,
    }
}

/// The keys of a report's problems, in order.
pub fn keys(report: &Report) -> Vec<String> {
    report.problems.iter().map(|f| f.key.to_string()).collect()
}

/// Whether a problem at `key` says `fragment`.
pub fn has(report: &Report, key: &str, fragment: &str) -> bool {
    report
        .problems
        .iter()
        .any(|f| f.key.to_string() == key && f.message.contains(fragment))
}
