//! HSLM-A1…A10 speed sweep on one simply supported span (the paper's 30 m
//! span by default): max |acceleration| and |deflection| at mid-span for
//! every speed: the largest over the swept range (which may sit at its
//! end, above the last resonance in range), and the resonance peaks
//! (interior local maxima) against v = f₁·D/i.
//!
//! `cargo run --release --example hslm_sweep [v_min v_max step]`

use std::f64::consts::PI;
use vbi_study::model::Bridge;
use vbi_study::model::hslm::HSLM_A;
use vbi_study::solve::moving_force::{Axles, respond};

fn main() {
    let args: Vec<f64> = std::env::args()
        .skip(1)
        .filter_map(|a| a.parse().ok())
        .collect();
    let (lo, hi, step) = match args[..] {
        [a, b, c] => (a, b, c),
        _ => (40.0, 120.0, 0.25),
    };
    let (l, ei, m, xi) = (30.0, 2.459e11, 3.14e4, 0.01);
    let bridge = Bridge::simply_supported(&[(l, ei, m, xi)], 3);
    let f1 = bridge.modes[0].omega / (2.0 * PI);
    println!("span {l} m, f1 = {f1:.4} Hz, xi = {xi}, 3 modes, dt = 1 ms");
    let start = std::time::Instant::now();
    for train in HSLM_A {
        let e = train.axle_offsets();
        let p = vec![train.force; e.len()];
        let speeds: Vec<f64> = (0..)
            .map(|i| lo + step * i as f64)
            .take_while(|&v| v <= hi + 1e-9)
            .collect();
        let curve: Vec<(f64, f64, f64)> = speeds
            .iter()
            .map(|&v| {
                let end = (l + e[e.len() - 1]) / v + 1.0;
                let times: Vec<f64> = (0..=(end / 1e-3) as usize)
                    .map(|i| i as f64 * 1e-3)
                    .collect();
                let axles = Axles {
                    offsets: &e,
                    loads: &p,
                    speed: v,
                };
                let r = respond(&bridge, axles, &times, &[(0, l / 2.0)]);
                let (d, a) = r.peaks()[0];
                (v, d, a)
            })
            .collect();
        // Local maxima of the acceleration curve, largest first.
        let mut peaks: Vec<(f64, f64, f64)> = curve
            .windows(3)
            .filter(|w| w[1].2 > w[0].2 && w[1].2 >= w[2].2)
            .map(|w| w[1])
            .collect();
        peaks.sort_by(|a, b| b.2.total_cmp(&a.2));
        let top = curve
            .iter()
            .copied()
            .max_by(|a, b| a.2.total_cmp(&b.2))
            .expect("at least one speed");
        let w_top = curve.iter().map(|c| c.1).fold(0.0, f64::max);
        let edge = if top.0 == speeds[0] || top.0 == speeds[speeds.len() - 1] {
            " (end of the range)"
        } else {
            ""
        };
        print!(
            "{:>3} (D = {} m): max over {lo}–{hi} m/s: |a| = {:.3} m/s² at {:.2} m/s{edge}, |w| = {:.2} mm;",
            train.name,
            train.coach_length,
            top.2,
            top.0,
            w_top * 1e3
        );
        for (v, d, a) in peaks.iter().take(2) {
            let i = (f1 * train.coach_length / v).round().max(1.0);
            let pred = f1 * train.coach_length / i;
            print!(
                "  peak v = {v:.2} m/s (i = {i}: f1·D/i = {pred:.2}, {:+.2} %), max|a| = {a:.3} m/s², max|w| = {:.2} mm;",
                100.0 * (v / pred - 1.0),
                d * 1e3
            );
        }
        println!();
    }
    println!("{:.2} s", start.elapsed().as_secs_f64());
}
