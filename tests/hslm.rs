//! Acceptance check of the HSLM-A moving-force model (CI-sized): a speed
//! sweep on the paper's 30 m span puts the largest mid-span acceleration
//! peak at a resonance speed v = f₁·D/i (within 3 %).

use std::f64::consts::PI;
use vbi_study::model::Bridge;
use vbi_study::model::hslm::HslmTrain;
use vbi_study::solve::moving_force::{Axles, respond};

fn largest_peak(name: &str, lo: f64, hi: f64) -> (f64, f64, f64) {
    let l = 30.0;
    let bridge = Bridge::simply_supported(&[(l, 2.459e11, 3.14e4, 0.01)], 2);
    let f1 = bridge.modes[0].omega / (2.0 * PI);
    let t = HslmTrain::by_name(name).unwrap();
    let e = t.axle_offsets();
    let p = vec![t.force; e.len()];
    let mut best = (0.0, 0.0);
    let mut v = lo;
    while v <= hi {
        let end = (l + e[e.len() - 1]) / v + 0.5;
        let times: Vec<f64> = (0..=(end / 2e-3) as usize)
            .map(|i| i as f64 * 2e-3)
            .collect();
        let axles = Axles {
            offsets: &e,
            loads: &p,
            speed: v,
        };
        let a = respond(&bridge, axles, &times, &[(0, l / 2.0)]).peaks()[0].1;
        if a > best.1 {
            best = (v, a);
        }
        v += 0.5;
    }
    (best.0, best.1, f1 * t.coach_length)
}

#[test]
fn hslm_resonances_sit_at_f1_d_over_i() {
    // A1 and A7: the first resonance (i = 1) is the largest.
    for name in ["A1", "A7"] {
        let (v, a, f1d) = largest_peak(name, 40.0, 120.0);
        assert!(
            (v / f1d - 1.0).abs() < 0.03,
            "{name}: peak at {v} m/s, f1·D = {f1d}"
        );
        assert!(a > 1.0, "{name}: resonance acceleration {a} m/s²");
    }
    // A10 (D = 27 m): f1·D = 132 m/s; below 100 m/s (away from its flank)
    // the second resonance i = 2 is the largest.
    let (v, _, f1d) = largest_peak("A10", 40.0, 100.0);
    assert!(
        (v / (f1d / 2.0) - 1.0).abs() < 0.03,
        "A10: peak at {v} m/s, f1·D/2 = {}",
        f1d / 2.0
    );
}
