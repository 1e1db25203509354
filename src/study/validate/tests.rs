//! The rules through [`check`], one concern per test.

use super::super::format::{BridgePoint, Epsd, MonteCarlo, Output, Spacing, TrackClass};
use super::super::tests_support::{has, keys, tiny_doc};
use super::{Report, check};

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
        quantity: None,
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
    assert!((super::warnings::natural_frequency_hz(&span, 1) - 4.88).abs() < 0.01);
    assert!((super::warnings::natural_frequency_hz(&span, 5) - 122.0).abs() < 0.2);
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
    let w = check(&doc).warnings;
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
    let local = super::warnings::grid_spacing_hz(&doc, 4.88);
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
fn all_problems_are_collected_not_only_the_first() {
    let mut doc = tiny_doc();
    doc.vehicle.as_mut().unwrap().body.mass = -1.0;
    doc.bridge.spans[0].ei = Some(0.0);
    doc.speed = f64::NAN;
    doc.time.step = f64::INFINITY;
    doc.vehicle.as_mut().unwrap().primary.damping = -3.0;
    let report = check(&doc);
    assert_eq!(
        keys(&report),
        [
            "bridge.spans[0].EI",
            "vehicle.body.mass",
            "vehicle.primary.damping",
            "speed",
            "time.step"
        ]
    );
    assert!(has(&report, "speed", "got NaN"));
    assert!(has(&report, "time.step", "got inf"));
}

#[test]
fn positive_rules_cover_every_physical_constant() {
    let mut doc = tiny_doc();
    doc.vehicle.as_mut().unwrap().body.pitch_inertia = 0.0;
    doc.vehicle.as_mut().unwrap().bogie.mass = 0.0;
    doc.vehicle.as_mut().unwrap().bogie.pitch_inertia = -1.0;
    doc.vehicle.as_mut().unwrap().wheelset.mass = 0.0;
    doc.vehicle.as_mut().unwrap().secondary.stiffness = 0.0;
    doc.vehicle.as_mut().unwrap().contact.stiffness = f64::INFINITY;
    doc.bridge.spans[0].length = 0.0;
    doc.bridge.spans[0].mass_per_length = Some(-2.0);
    doc.gravity = 0.0;
    doc.bounds_sigma = 0.0;
    doc.time.end = -1.0;
    let k = keys(&check(&doc));
    for key in [
        "vehicle.body.pitch_inertia",
        "vehicle.bogie.mass",
        "vehicle.bogie.pitch_inertia",
        "vehicle.wheelset.mass",
        "vehicle.secondary.stiffness",
        "vehicle.contact.stiffness",
        "bridge.spans[0].length",
        "bridge.spans[0].mass_per_length",
        "gravity",
        "bounds_sigma",
        "time.end",
    ] {
        assert!(k.contains(&key.to_owned()), "{key} missing from {k:?}");
    }
}

#[test]
fn bridge_needs_spans_and_a_sane_mode_count() {
    let mut doc = tiny_doc();
    doc.bridge.spans.clear();
    doc.outputs.retain(|o| o.bridge_point.is_none());
    doc.bridge.modes_per_span = Some(0);
    let report = check(&doc);
    assert!(has(&report, "bridge.spans", "at least one span"));
    assert!(has(&report, "bridge.modes_per_span", "from 1 to 50"));
    doc.bridge.modes_per_span = Some(51);
    assert!(has(&check(&doc), "bridge.modes_per_span", "got 51"));
}

#[test]
fn band_grid_and_time_rules() {
    let mut doc = tiny_doc();
    doc.frequency.as_mut().unwrap().min_hz = 30.0;
    doc.frequency.as_mut().unwrap().max_hz = 20.0;
    doc.frequency.as_mut().unwrap().points = 1;
    let report = check(&doc);
    assert!(has(&report, "frequency.max_hz", "min_hz < max_hz"));
    assert!(has(&report, "frequency.points", "≥ 2"));

    let mut doc = tiny_doc();
    doc.frequency.as_mut().unwrap().min_hz = 0.0;
    assert!(has(&check(&doc), "frequency.min_hz", "> 0"));

    let mut doc = tiny_doc();
    doc.time.end = 0.001;
    doc.time.step = 0.002;
    assert!(has(&check(&doc), "time.step", "less than time.end"));
}

#[test]
fn nyquist_names_both_numbers() {
    let mut doc = tiny_doc();
    doc.time.step = 0.01; // Nyquist 50 Hz
    doc.frequency.as_mut().unwrap().max_hz = 50.0;
    let report = check(&doc);
    assert!(has(&report, "frequency.max_hz", "max_hz = 50 Hz"));
    assert!(has(&report, "frequency.max_hz", "= 50 Hz of"));
    doc.frequency.as_mut().unwrap().max_hz = 49.9;
    assert!(!keys(&check(&doc)).contains(&"frequency.max_hz".to_owned()));
}

#[test]
fn track_rules() {
    let mut doc = tiny_doc();
    doc.track.as_mut().unwrap().class = Some(TrackClass::Number(7));
    doc.track.as_mut().unwrap().safety_factor = 1.5;
    let report = check(&doc);
    assert!(has(&report, "track.class", "from 1 to 6"));
    assert!(has(&report, "track.safety_factor", "(0, 1]"));
    let mut doc = tiny_doc();
    doc.track.as_mut().unwrap().safety_factor = 0.1;
    let report = check(&doc);
    assert!(report.problems.is_empty());
    assert!(report.warnings.iter().any(|w| w.contains("safety_factor")));
}

#[test]
fn solver_rules() {
    let mut doc = tiny_doc();
    doc.solver.as_mut().unwrap().order = 11;
    doc.solver.as_mut().unwrap().substeps = Some(0);
    let report = check(&doc);
    assert!(has(&report, "solver.order", "from 0 to 10"));
    assert!(has(&report, "solver.substeps", "≥ 1"));
}

#[test]
fn study_name_is_a_folder_name() {
    let mut doc = tiny_doc();
    doc.name = "My Study".into();
    assert!(has(&check(&doc), "name", "[a-z0-9_-]+"));
}

#[test]
fn axle_distance_below_bogie_distance() {
    let mut doc = tiny_doc();
    let v = doc.vehicle.as_mut().unwrap();
    v.half_axle_distance = v.half_bogie_distance;
    assert!(has(&check(&doc), "vehicle.half_axle_distance", "less than"));
}

#[test]
fn epsd_and_monte_carlo_rules() {
    let mut doc = tiny_doc();
    doc.epsd = Some(Epsd {
        every: Some(doc.time.step / 2.0),
    });
    doc.monte_carlo = Some(MonteCarlo {
        samples: 1,
        seed: 0,
        run_in: -1.0,
        components: 0,
        paths: 65,
    });
    let report = check(&doc);
    assert!(has(&report, "epsd.every", "finer than time.step"));
    assert!(has(&report, "monte_carlo.samples", "≥ 2"));
    assert!(has(&report, "monte_carlo.run_in", "≥ 0"));
    assert!(has(&report, "monte_carlo.components", "≥ 1"));
    assert!(has(&report, "monte_carlo.paths", "at most 64"));
}
