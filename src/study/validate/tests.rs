//! The format's rules through [`check`], one concern per test.

use super::super::format::{Epsd, MonteCarlo, TrackClass};
use super::super::tests_support::{has, keys, tiny_doc};
use super::check;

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
