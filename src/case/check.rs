//! The rules of a study that need the built model: whether a modes file's
//! shapes fit the spans, the train's structure, the HSLM train names, whether
//! a measured profile covers the wheels' path, which DOFs and wheelsets the
//! outputs may name, and the grid-resolution warnings.
//!
//! The study layer cannot build a model, so [`rules`] reaches its loader as
//! a [`ModelRules`](crate::study::ModelRules) (see [`super::load`]): it runs
//! after the format's rules on the base document and on every sweep case,
//! and its findings are located in the file with theirs.

use super::resolution;
use super::system::tabulated_shapes;
use super::vehicle::{VehicleError, vehicle};
use crate::model::Vehicle;
use crate::model::hslm::{HSLM_A, HslmTrain};
use crate::study::keypath::{Seg, path};
use crate::study::number::{format_number as num, round_sig};
use crate::study::validate::Report;
use crate::study::{DEFAULT_PROFILE_RUN_IN, MovingForces, StudyDoc, modes_file, profile_file};

/// Runs the model's rules on `doc`, adding to the format's `report`.
pub fn rules(doc: &StudyDoc, report: &mut Report) {
    shapes_fit_the_spans(doc, report);
    let built = vehicle(doc);
    match &doc.moving_forces {
        Some(mf) => hslm(mf, report),
        None => train_structure(built.as_ref().err(), report),
    }
    let vehicle = built.ok().map(|(v, _)| v);
    if let Some(v) = &vehicle {
        profile_coverage(doc, v, report);
        outputs(doc, v, report);
    }
    let last_axle = match &doc.moving_forces {
        Some(mf) => moving_force_length(mf),
        None => vehicle.as_ref().map(train_length),
    };
    if let Some(last) = last_axle {
        window_covers_the_crossing(doc, last, report);
    }
    resolution::warnings(doc, report);
}

/// Distance from the first to the last wheelset of a built train, m.
fn train_length(v: &Vehicle) -> f64 {
    v.wheelsets.iter().map(|w| w.offset).fold(0.0, f64::max)
}

/// Distance from the first to the last axle of a moving-force train, m
/// (none for an unknown HSLM name, which is an error of its own).
fn moving_force_length(mf: &MovingForces) -> Option<f64> {
    let offsets = match (&mf.hslm, &mf.axles) {
        (Some(name), None) => HslmTrain::by_name(name)?.axle_offsets(),
        (None, Some(axles)) => axles.iter().map(|a| a.offset).collect(),
        _ => return None,
    };
    Some(offsets.into_iter().fold(0.0, f64::max))
}

/// Warns when the window ends while axles are still on the bridge: the
/// leading axle enters at t = 0, the last leaves at (L + ℓ)/v (L the
/// bridge's length, ℓ the train's from first to last axle), and whatever
/// happens later (often the peak: the train's full load on the bridge, or
/// the resonance built up by its last coaches) is not computed.
fn window_covers_the_crossing(doc: &StudyDoc, train: f64, report: &mut Report) {
    let bridge: f64 = doc.bridge.spans.iter().map(|s| s.length).sum();
    let (v, end) = (doc.speed, doc.time.end);
    if !(v.is_finite() && v > 0.0 && end.is_finite() && bridge.is_finite() && train.is_finite()) {
        return;
    }
    let leaves = (bridge + train) / v;
    // Windows ending within a step of the exit are the exit.
    if end + doc.time.step.abs().max(1e-9 * leaves) < leaves {
        report.warn(format!(
            "the window ends at time.end = {} s, before the last axle leaves the bridge at \
             t = {} s ((bridge {} m + train {} m first to last axle) / {} m/s); the \
             response while the rest of the train is on the bridge, and its peak, may be \
             missed; set time.end ≥ {} s to cover the whole crossing",
            num(end),
            num(round_sig(leaves)),
            num(bridge),
            num(round_sig(train)),
            num(v),
            num(round_up(leaves)),
        ));
    }
}

/// `x` rounded up to three significant figures (a window that surely covers it).
fn round_up(x: f64) -> f64 {
    let scale = 10f64.powi(2 - x.abs().log10().floor() as i32);
    // Less a little, so that 2.2 (220.00000000000003 hundredths) stays 2.2.
    ((x * scale) * (1.0 - 1e-12)).ceil() / scale
}

/// A modes file's shapes must fit the spans' supports (the column count is
/// the format's rule; a file that was not read has nothing to fit).
fn shapes_fit_the_spans(doc: &StudyDoc, report: &mut Report) {
    let Some(mf) = &doc.bridge.modes_file else {
        return;
    };
    let Some(table) = modes_file::loaded(mf) else {
        return;
    };
    if table.columns.len() != mf.modes.len() {
        return;
    }
    if let Err(why) = tabulated_shapes(&doc.bridge, &table) {
        report.fail(
            path("bridge.modes_file.file"),
            format!("{}: {why}", mf.file),
        );
    }
}

/// The keys of the rules that come before the train's structure in the
/// format's order.
const BEFORE_STRUCTURE: [&str; 4] = ["name", "bridge", "vehicle", "train"];

/// The structure of `vehicle`/`train` (one of them, one kind per entry,
/// presets, gaps), as the model builder judges it. Reported only when the
/// name, the bridge and the vehicle's numbers passed, so a file with bad
/// numbers is not also told about a structure built from them.
fn train_structure(error: Option<&VehicleError>, report: &mut Report) {
    let Some(e) = error else { return };
    let earlier = report.problems.iter().any(
        |f| matches!(f.key.0.first(), Some(Seg::Key(k)) if BEFORE_STRUCTURE.contains(&k.as_str())),
    );
    if !earlier {
        report.fail(path(&e.key), e.message.clone());
    }
}

/// `moving_forces` names one HSLM-A train of EN 1991-2 Annex E or gives an
/// axle list (whose numbers are the format's rules).
fn hslm(mf: &MovingForces, report: &mut Report) {
    let names = || HSLM_A.iter().map(|t| t.name).collect::<Vec<_>>().join(", ");
    match (&mf.hslm, &mf.axles) {
        (Some(name), None) => {
            if HslmTrain::by_name(name).is_none() {
                report.fail(
                    path("moving_forces.hslm"),
                    format!(
                        "unknown HSLM-A train `{name}`; EN 1991-2 Annex E has {}",
                        names()
                    ),
                );
            }
        }
        (None, Some(_)) => {}
        _ => report.fail(
            path("moving_forces"),
            format!(
                "give exactly one of `hslm` (one of {}) and `axles` (a list of \
                 {{offset, load}})",
                names()
            ),
        ),
    }
}

/// A measured profile must cover every wheel's path, from the run-in of the
/// last wheelset to the end of the window.
fn profile_coverage(doc: &StudyDoc, vehicle: &Vehicle, report: &mut Report) {
    let Some(t) = doc.track.as_ref().filter(|t| t.profile.is_some()) else {
        return;
    };
    let run_in = t.run_in.unwrap_or(DEFAULT_PROFILE_RUN_IN);
    let Some(resolved) = &t.resolved else { return };
    let Some(profile) = profile_file::cached(&resolved.sha256) else {
        return;
    };
    let (v, end) = (doc.speed, doc.time.end);
    if !(v.is_finite() && v > 0.0 && end.is_finite() && run_in.is_finite() && run_in >= 0.0) {
        return;
    }
    let last = vehicle
        .wheelsets
        .iter()
        .map(|w| w.offset)
        .fold(0.0, f64::max);
    let (lo, hi) = (-v * run_in - last, v * end);
    let (first, stop) = profile.range();
    if first > lo + 1e-9 || stop < hi - 1e-9 {
        report.fail(
            path("track.profile"),
            format!(
                "the profile {} covers x = {}..{} m, but the wheels run over x = {}..{} m \
                 ({} m/s for run_in = {} s before t = 0, the last wheelset {} m behind the \
                 first, and time.end = {} s); extend the profile or shorten run_in/time.end",
                resolved.path,
                num(first),
                num(stop),
                num(lo),
                num(hi),
                num(v),
                num(run_in),
                num(last),
                num(end)
            ),
        );
    }
}

/// Outputs name wheelsets and DOFs the built vehicle has.
fn outputs(doc: &StudyDoc, vehicle: &Vehicle, report: &mut Report) {
    let wheelsets = vehicle.wheelsets.len();
    for (i, out) in doc.outputs.iter().enumerate() {
        let at = path("outputs").index(i);
        if let Some(w) = out.contact_force
            && !(1..=wheelsets).contains(&(w as usize))
        {
            report.fail(
                at.key("contact_force"),
                format!(
                    "output `{}`: wheelset {w} does not exist; wheelsets are numbered 1 \
                     (leading) to {wheelsets}",
                    out.name
                ),
            );
        }
        if let Some(dof) = &out.dof
            && vehicle.dof_index(dof).is_none()
        {
            report.fail(
                at.key("dof"),
                format!(
                    "output `{}`: unknown dof `{dof}`; this {} has: {}",
                    out.name,
                    if doc.train.is_some() {
                        "train"
                    } else {
                        "vehicle"
                    },
                    dof_summary(vehicle)
                ),
            );
        }
    }
}

/// The DOF names of a vehicle for an error message (the first 24 of a long train).
fn dof_summary(v: &Vehicle) -> String {
    const SHOWN: usize = 24;
    let names: Vec<&str> = v.dofs.iter().map(|d| d.name.as_str()).collect();
    if names.len() <= SHOWN {
        return names.join(", ");
    }
    format!(
        "{}, … ({} in all, up to {})",
        names[..SHOWN].join(", "),
        names.len(),
        names[names.len() - 1]
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::study::tests_support::{has, moving_force_doc, tiny_doc};
    use crate::study::{Axle, BridgePoint, Output, Quantity, Spacing, validate};

    /// Every rule: the format's, then the model's, as the loader runs them.
    fn check(doc: &StudyDoc) -> Report {
        let mut report = validate::check(doc);
        rules(doc, &mut report);
        report
    }

    #[test]
    fn a_window_shorter_than_the_crossing_is_warned_about() {
        let mut doc = moving_force_doc();
        let bridge: f64 = doc.bridge.spans.iter().map(|s| s.length).sum();
        let train = moving_force_length(doc.moving_forces.as_ref().unwrap()).unwrap();
        let leaves = (bridge + train) / doc.speed;
        doc.time.end = 0.66 * leaves;
        let w = check(&doc).warnings;
        let text = format!("t = {} s", num(round_sig(leaves)));
        assert!(
            w.iter()
                .any(|w| w.contains(&text) && w.contains("time.end")),
            "{w:?}"
        );
        doc.time.end = leaves;
        assert!(!check(&doc).warnings.iter().any(|w| w.contains("last axle")));
    }

    #[test]
    fn round_up_keeps_three_figures_and_never_rounds_down() {
        assert_eq!(round_up(5.3712), 5.38);
        assert_eq!(round_up(123.01), 124.0);
        assert_eq!(round_up(0.5), 0.5);
        assert_eq!(round_up(110.0 / 50.0), 2.2);
    }

    #[test]
    fn the_tiny_study_is_valid_and_quiet() {
        let report = check(&tiny_doc());
        assert_eq!(report, Report::default());
    }

    #[test]
    fn damping_ratio_is_in_zero_to_one() {
        let mut doc = tiny_doc();
        doc.bridge.spans[0].damping_ratio = Some(1.0);
        assert!(has(&check(&doc), "bridge.spans[0].damping_ratio", "[0, 1)"));
        doc.bridge.spans[0].damping_ratio = Some(0.0);
        let report = check(&doc);
        assert!(report.problems.is_empty());
        // Undamped modes are allowed but cannot be resolved by any grid.
        assert!(report.warnings.iter().any(|w| w.contains("too coarse")));
    }

    #[test]
    fn output_rules() {
        let mut doc = tiny_doc();
        doc.outputs.push(doc.outputs[0].clone());
        doc.outputs.push(Output {
            name: "Bad-Name".into(),
            dof: None,
            bridge_point: Some(BridgePoint {
                span: 4,
                position: 1.5,
            }),
            contact_force: Some(5),
            support_reaction: None,
            quantity: None,
            weighting: None,
        });
        let report = check(&doc);
        assert!(has(&report, "outputs[3].name", "must be unique"));
        assert!(has(&report, "outputs[4].name", "[a-z0-9_]+"));
        assert!(has(&report, "outputs[4]", "2 targets"));
        assert!(has(
            &report,
            "outputs[4].bridge_point.span",
            "numbered 1 to 1"
        ));
        assert!(has(&report, "outputs[4].bridge_point.position", "got 1.5"));
        assert!(has(&report, "outputs[4].contact_force", "wheelset 5"));
        doc.outputs.clear();
        assert!(has(&check(&doc), "outputs", "at least one output"));
    }

    #[test]
    fn paper_frequencies_match_the_physics_contract() {
        let span = tiny_doc().bridge.spans[0].clone();
        // Paper: 4.88 Hz fundamental for 30 m, EI 2.459e11, m 3.14e4.
        assert!((resolution::natural_frequency_hz(&span, 1) - 4.88).abs() < 0.01);
        assert!((resolution::natural_frequency_hz(&span, 5) - 122.0).abs() < 0.2);
    }

    #[test]
    fn coarse_grid_warning_names_mode_frequency_bandwidth_and_spacing() {
        let mut doc = tiny_doc();
        doc.frequency.as_mut().unwrap().points = 100; // spacing 0.6 Hz > 0.0977 Hz bandwidth of mode 1
        let report = check(&doc);
        let w = report.warnings.join("\n");
        assert!(w.contains("span 1: mode 1 at 4.884 Hz"), "{w}");
        assert!(w.contains("bandwidth 2·ξ·f = 0.09768 Hz"), "{w}");
        assert!(w.contains("spacing 0.6 Hz"), "{w}");
    }

    #[test]
    fn identical_spans_share_one_warning() {
        let mut doc = tiny_doc();
        doc.bridge.spans.push(doc.bridge.spans[0].clone());
        doc.frequency.as_mut().unwrap().points = 100;
        let w: Vec<String> = check(&doc)
            .warnings
            .into_iter()
            .filter(|w| w.contains("too coarse"))
            .collect();
        assert_eq!(w.len(), 1, "{w:?}");
        assert!(w[0].contains("spans 1, 2"));
    }

    #[test]
    fn log_grid_uses_the_local_spacing() {
        let mut doc = tiny_doc();
        doc.frequency.as_mut().unwrap().spacing = Spacing::Log;
        doc.frequency.as_mut().unwrap().points = 1000;
        // ratio (100)^(1/999) - 1 ≈ 0.0046 < 2ξ = 0.02: fine.
        assert!(check(&doc).warnings.is_empty());
        doc.frequency.as_mut().unwrap().points = 100; // ratio - 1 ≈ 0.0476 > 0.02
        let w = check(&doc).warnings.join("\n");
        assert!(w.contains("mode 1 at 4.884 Hz"), "{w}");
        let local = resolution::grid_spacing_hz(&doc, 4.88);
        assert!((local - 4.88 * 0.04762).abs() < 1e-3, "{local}");
    }

    #[test]
    fn warns_when_no_mode_is_in_the_band() {
        let mut doc = tiny_doc();
        doc.frequency.as_mut().unwrap().min_hz = 0.5;
        doc.frequency.as_mut().unwrap().max_hz = 4.0;
        let w = check(&doc).warnings.join("\n");
        assert!(
            w.contains("no bridge mode lies inside the band 0.5–4 Hz"),
            "{w}"
        );
    }

    #[test]
    fn a_moving_force_study_needs_no_spectral_blocks() {
        let doc = moving_force_doc();
        assert!(
            check(&doc).problems.is_empty(),
            "{:?}",
            check(&doc).problems
        );
        assert!(doc.is_deterministic());
    }

    #[test]
    fn moving_force_rules_name_the_key() {
        let mut doc = moving_force_doc();
        doc.frequency = tiny_doc().frequency;
        assert!(has(&check(&doc), "frequency", "no meaning here"));
        let mut doc = moving_force_doc();
        doc.moving_forces = Some(MovingForces {
            hslm: Some("A4".into()),
            axles: Some(vec![]),
        });
        assert!(has(&check(&doc), "moving_forces", "exactly one of `hslm`"));
        doc.moving_forces = Some(MovingForces {
            hslm: None,
            axles: Some(vec![
                Axle {
                    offset: 0.0,
                    load: 1e5,
                },
                Axle {
                    offset: -3.0,
                    load: 0.0,
                },
            ]),
        });
        assert!(has(
            &check(&doc),
            "moving_forces.axles[1].offset",
            "non-decreasing"
        ));
        assert!(has(&check(&doc), "moving_forces.axles[1].load", "> 0"));
        let mut doc = moving_force_doc();
        doc.outputs[0].quantity = Some(Quantity::Velocity);
        assert!(has(
            &check(&doc),
            "outputs[0].quantity",
            "velocity is not available"
        ));
        let mut doc = moving_force_doc();
        doc.bridge.continuous = true;
        assert!(has(&check(&doc), "bridge.continuous", "simply supported"));
        doc.vehicle = tiny_doc().vehicle;
        assert!(has(&check(&doc), "vehicle", "not both"));
    }
}
