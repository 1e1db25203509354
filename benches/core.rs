//! Benchmarks of the spectral core and the writers (`cargo bench`).
//!
//! Full-size paper case (25 DOF, 1000 frequencies × 2001 steps, 5 outputs):
//! exact solve, perturbation order 2, mean, EPSD/σ assembly, Parquet
//! writing, Monte Carlo 1000 samples; a naive per-frequency baseline on a
//! slice of the grid (same results to 1e-9, checked in `naive_baseline`)
//! gives the speed-up as a ratio measured in one run; scaling series in
//! frequencies, time steps, modes per span, spans and vehicles. See
//! BENCHMARKS.md.

use divan::Bencher;
use std::f64::consts::PI;
use std::path::Path;

use vbi_study::analysis::spectral_sd;
use vbi_study::case::{ResolvedCase, resolve};
use vbi_study::solve::monte_carlo::{SampleSet, simulate};
use vbi_study::solve::{Method, solve_chunk, solve_mean};
use vbi_study::stats::{epsd, variance_share};
use vbi_study::study::StudyDoc;

fn main() {
    divan::main();
}

fn paper_doc() -> StudyDoc {
    vbi_study::case::load(Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/studies/paper-three-span.yaml"
    )))
    .expect("the shipped study loads")
    .doc
}

fn paper() -> ResolvedCase {
    resolve(&paper_doc())
}

/// The top of the case's band: what its maps are tabulated for.
fn top(r: &ResolvedCase) -> f64 {
    vbi_study::solve::step_map::band_top(&r.freqs.hz)
}

fn sd(r: &ResolvedCase, method: Method) -> f64 {
    let spec = r.spectrum;
    let s = spectral_sd(
        &r.system,
        &r.schedule,
        &r.freqs,
        &r.observables(),
        method,
        |f| spec.temporal_per_hz(f, r.system.speed),
        vbi_study::plan::FRF_CHUNK,
    );
    s.sd[100]
}

/// σ at one time through the RK4 lane kernel, never the tabulated maps
/// (the path `tabulation_pays` weighs them against), 2 threads.
fn sd_lanes(r: &ResolvedCase, method: Method) -> f64 {
    use rayon::prelude::*;
    let spec = r.spectrum;
    let obs = r.observables();
    r.freqs
        .chunks(vbi_study::plan::FRF_CHUNK)
        .into_par_iter()
        .map(|c| {
            let f = &r.freqs.hz[c.clone()];
            let psd: Vec<f64> = f
                .iter()
                .map(|&x| spec.temporal_per_hz(x, r.system.speed))
                .collect();
            let (chunk, _) = solve_chunk(&r.system, &r.schedule, f, &obs, method, None);
            variance_share(&chunk, &psd, &r.freqs.weights[c])[100]
        })
        .sum::<f64>()
        .sqrt()
}

#[divan::bench(sample_count = 5)]
fn paper_exact(b: Bencher) {
    let r = paper();
    b.bench(|| sd(&r, Method::Exact));
}

/// The exact solve through the RK4 lane kernel, for the
/// ratio against `paper_exact` in one run.
#[divan::bench(sample_count = 5)]
fn paper_exact_lanes(b: Bencher) {
    let r = paper();
    let (a, l) = (sd(&r, Method::Exact), sd_lanes(&r, Method::Exact));
    assert!((a - l).abs() <= 1e-10 * l, "maps {a} against lanes {l}");
    b.bench(|| sd_lanes(&r, Method::Exact));
}

/// Tabulating the exact solve's step maps of the paper case (2 threads).
#[divan::bench(sample_count = 5)]
fn paper_exact_tabulation(b: Bencher) {
    let r = paper();
    let obs = r.observables();
    b.bench(|| vbi_study::solve::exact_maps(&r.system, &r.schedule, &obs, top(&r), true).work());
}

/// The exact solve's frequency chunks through tabulated maps (2 threads),
/// the maps made once outside the timing.
#[divan::bench(sample_count = 5, args = [32, 64, 128, 256])]
fn paper_exact_stepping(b: Bencher, chunk: usize) {
    use rayon::prelude::*;
    let r = paper();
    let obs = r.observables();
    let maps = vbi_study::solve::exact_maps(&r.system, &r.schedule, &obs, top(&r), true);
    eprintln!(
        "paper maps: {} multiply-adds per lane, {:.1} MB",
        maps.work(),
        maps.bytes() as f64 / 1e6
    );
    b.bench(|| {
        r.freqs
            .chunks(chunk)
            .into_par_iter()
            .map(|c| {
                let f = &r.freqs.hz[c];
                vbi_study::solve::solve_exact_with(&maps, &r.system, &r.schedule, f, &obs).re[77]
            })
            .sum::<f64>()
    });
}

#[divan::bench(sample_count = 3)]
fn paper_perturbation_2(b: Bencher) {
    let r = paper();
    b.bench(|| sd(&r, Method::Perturbation { order: 2 }));
}

/// Tabulating perturbation order 2's step maps of the paper case (2 threads).
#[divan::bench(sample_count = 3)]
fn paper_perturbation_2_tabulation(b: Bencher) {
    let r = paper();
    let obs = r.observables();
    b.bench(|| {
        vbi_study::solve::perturbation_maps(&r.system, &r.schedule, &obs, 2, top(&r), true).work()
    });
}

/// Perturbation order 2's frequency chunks through tabulated maps (2
/// threads), the maps made once outside the timing.
#[divan::bench(sample_count = 3)]
fn paper_perturbation_2_stepping(b: Bencher) {
    use rayon::prelude::*;
    let r = paper();
    let obs = r.observables();
    let maps = vbi_study::solve::perturbation_maps(&r.system, &r.schedule, &obs, 2, top(&r), true);
    eprintln!(
        "perturbation maps: {} multiply-adds per lane, {:.1} MB",
        maps.work(),
        maps.bytes() as f64 / 1e6
    );
    let times = r.schedule.grid.len();
    b.bench(|| {
        r.freqs
            .chunks(vbi_study::plan::FRF_CHUNK)
            .into_par_iter()
            .map(|c| {
                let f = &r.freqs.hz[c];
                let (chunk, _) =
                    vbi_study::solve::solve_perturbation_with(&maps, &r.system, f, &obs, 2, times);
                chunk.re[77]
            })
            .sum::<f64>()
    });
}

/// Perturbation order 2 through the RK4 lane kernel.
#[divan::bench(sample_count = 3)]
fn paper_perturbation_2_lanes(b: Bencher) {
    let r = paper();
    let method = Method::Perturbation { order: 2 };
    let (a, l) = (sd(&r, method), sd_lanes(&r, method));
    assert!((a - l).abs() <= 1e-10 * l, "maps {a} against lanes {l}");
    b.bench(|| sd_lanes(&r, method));
}

#[divan::bench(sample_count = 10)]
fn paper_mean(b: Bencher) {
    let r = paper();
    let obs = r.observables();
    b.bench(|| solve_mean(&r.system, &r.schedule, &obs).values[10]);
}

/// EPSD sampling and the σ² share of one 32-frequency chunk.
#[divan::bench(sample_count = 20)]
fn epsd_and_sigma_assembly(b: Bencher) {
    let r = paper();
    let f = &r.freqs.hz[..32];
    let (chunk, _) = solve_chunk(
        &r.system,
        &r.schedule,
        f,
        &r.observables(),
        Method::Exact,
        None,
    );
    let psd: Vec<f64> = f
        .iter()
        .map(|&x| r.spectrum.temporal_per_hz(x, 60.0))
        .collect();
    b.bench(|| {
        let e = epsd(&chunk, &psd, &r.epsd_times());
        let v = variance_share(&chunk, &psd, &r.freqs.weights[..32]);
        e[7] + v[7]
    });
}

/// Encoding the paper case's EPSD table (1 005 000 rows) as zstd Parquet.
#[divan::bench(sample_count = 5)]
fn parquet_epsd_table(b: Bencher) {
    use vbi_study::store::parquet::{Column, Table};
    let rows = 5 * 201 * 1000;
    b.bench(|| {
        let t = Table {
            columns: vec![
                ("case".into(), Column::repeated_string("base", rows)),
                (
                    "output".into(),
                    Column::Dictionary {
                        keys: (0..rows).map(|i| (i / 201_000) as i32).collect(),
                        values: (0..5).map(|i| format!("o{i}")).collect(),
                    },
                ),
                (
                    "t".into(),
                    Column::Float64(
                        (0..rows)
                            .map(|i| ((i / 1000) % 201) as f64 * 0.01)
                            .collect(),
                    ),
                ),
                (
                    "f_hz".into(),
                    Column::Float64(
                        (0..rows)
                            .map(|i| 0.6 + (i % 1000) as f64 * 0.0595)
                            .collect(),
                    ),
                ),
                (
                    "epsd".into(),
                    Column::Float64((0..rows).map(|i| (i as f64).sin().abs() * 1e-6).collect()),
                ),
            ],
            metadata: vec![],
        };
        t.to_parquet().unwrap().len()
    });
}

/// 1000 Monte Carlo samples of the paper case with its 3 s run-in, in
/// batches of 64 on rayon (what the runner does).
#[divan::bench(sample_count = 3)]
fn monte_carlo_1000(b: Bencher) {
    use rayon::prelude::*;
    let mut doc = paper_doc();
    doc.monte_carlo = Some(vbi_study::study::MonteCarlo {
        samples: 1000,
        seed: 1,
        run_in: 3.0,
        components: 2000,
        paths: vbi_study::study::format::DEFAULT_MC_PATHS,
    });
    let r = resolve(&doc);
    let mc = r.monte_carlo.clone().unwrap();
    let obs = r.observables();
    b.bench(|| {
        let batches: Vec<u64> = (0..1000).step_by(64).collect();
        batches
            .par_iter()
            .map(|&s| {
                simulate(
                    &r.system,
                    &r.schedule,
                    &obs,
                    SampleSet {
                        components: &mc.components,
                        seed: 1,
                        range: s..(s + 64).min(1000),
                    },
                    3.0,
                    &[],
                )
                .values[0]
            })
            .sum::<f64>()
    });
}

/// The naive baseline: one frequency at a time, dense `M⁻¹(F − C u̇ − K u)`
/// with the matrices rebuilt from `Ψ` at every stage (nalgebra, complex),
/// on the first 16 frequencies; against the lane kernel on the same 16.
mod naive {
    use super::*;
    use nalgebra::{DMatrix, DVector};
    use num_complex::Complex64;

    type Accel<'a> =
        dyn FnMut(f64, f64, &DVector<Complex64>, &DVector<Complex64>) -> DVector<Complex64> + 'a;

    /// Body acceleration `o(ω, t)` at every output time, by a per-frequency dense RK4.
    pub fn body_acc(r: &ResolvedCase, f_hz: f64) -> Vec<Complex64> {
        let sys = &r.system;
        let n = sys.n_dofs();
        let w = 2.0 * PI * f_hz;
        let jw = Complex64::new(0.0, w);
        let m_inv =
            DMatrix::from_diagonal(&DVector::from_iterator(n, sys.inv_mass().iter().copied()));
        let mut cfg = sys.new_configuration();
        let lags: Vec<Complex64> = sys
            .vehicle
            .wheelsets
            .iter()
            .map(|ws| Complex64::from_polar(1.0, -w * ws.offset / sys.speed))
            .collect();
        let mut accel = |t: f64, side: f64, u: &DVector<Complex64>, v: &DVector<Complex64>| {
            sys.configure(t, side, &mut cfg);
            let (c, k) = sys.operator_matrices(&cfg);
            let (c, k) = (c.map(Complex64::from), k.map(Complex64::from));
            let mut f = DVector::<Complex64>::zeros(n);
            for (i, lag) in lags.iter().enumerate() {
                let (psi, _) = sys.psi(&cfg, i);
                let drive = (sys.contacts[i].stiffness + jw * sys.contacts[i].damping)
                    * lag
                    * Complex64::from_polar(1.0, w * t);
                f += psi.map(Complex64::from) * drive;
            }
            m_inv.map(Complex64::from) * (f - c * v - k * u)
        };
        let y = vbi_study::solve::lti::vehicle_on_rigid_track(sys, w);
        let mut u = DVector::<Complex64>::zeros(n);
        let mut v = DVector::<Complex64>::zeros(n);
        for (d, yd) in y.iter().enumerate() {
            u[d] = *yd;
            v[d] = jw * yd;
        }
        let mut out = Vec::with_capacity(r.schedule.grid.len());
        let observe =
            |k: usize, u: &DVector<Complex64>, v: &DVector<Complex64>, accel: &mut Accel| {
                accel(r.schedule.grid.time(k), r.schedule.output_side(k), u, v)[0]
            };
        out.push(observe(0, &u, &v, &mut accel));
        for (k, interval) in r.schedule.intervals.iter().enumerate() {
            for s in interval {
                let (t, side) = (s.t, s.side());
                let h = Complex64::from(s.h);
                let half = h * 0.5;
                let a1 = accel(t, side, &u, &v);
                let (u2, v2) = (&u + &v * half, &v + &a1 * half);
                let a2 = accel(t + 0.5 * s.h, side, &u2, &v2);
                let (u3, v3) = (&u + &v2 * half, &v + &a2 * half);
                let a3 = accel(t + 0.5 * s.h, side, &u3, &v3);
                let (u4, v4) = (&u + &v3 * h, &v + &a3 * h);
                let a4 = accel(t + s.h, side, &u4, &v4);
                let two = Complex64::from(2.0);
                u += (&v + &v2 * two + &v3 * two + &v4) * (h / 6.0);
                v += (&a1 + &a2 * two + &a3 * two + &a4) * (h / 6.0);
            }
            out.push(observe(k + 1, &u, &v, &mut accel));
        }
        out
    }
}

const BASELINE_FREQS: usize = 16;

/// Every fifth frequency of `chunk` (body acceleration, output 0) agrees
/// with the naive baseline to 1e-9 of the peak.
fn assert_matches_baseline(r: &ResolvedCase, chunk: &vbi_study::solve::FrfChunk, f: &[f64]) {
    for (j, &fj) in f.iter().enumerate().step_by(5) {
        let base = naive::body_acc(r, fj);
        let peak = base.iter().fold(0.0f64, |m, z| m.max(z.norm()));
        for (k, z) in base.iter().enumerate() {
            assert!(
                (chunk.amplitude(0, k, j) - z).norm() <= 1e-9 * peak,
                "baseline differs at f = {fj}"
            );
        }
    }
}

#[divan::bench(sample_count = 3)]
fn naive_baseline_16_frequencies(b: Bencher) {
    let r = paper();
    b.bench(|| {
        r.freqs.hz[..BASELINE_FREQS]
            .iter()
            .map(|&f| naive::body_acc(&r, f)[500].norm())
            .sum::<f64>()
    });
}

#[divan::bench(sample_count = 10)]
fn kernel_16_frequencies(b: Bencher) {
    let r = paper();
    let obs = vec![r.observables()[1].clone()];
    let f = &r.freqs.hz[..BASELINE_FREQS];
    // Same answer as the baseline to 1e-9 (relative to the peak).
    let (chunk, _) = solve_chunk(&r.system, &r.schedule, f, &obs, Method::Exact, None);
    assert_matches_baseline(&r, &chunk, f);
    b.bench(|| {
        solve_chunk(&r.system, &r.schedule, f, &obs, Method::Exact, None)
            .0
            .re[7]
    });
}

/// The 16 frequencies of the baseline through the tabulated maps, one
/// thread, the maps made once outside the timing (they are shared by all
/// 1000 frequencies of the case: `paper_exact_tabulation`).
#[divan::bench(sample_count = 10)]
fn maps_16_frequencies(b: Bencher) {
    let r = paper();
    let obs = vec![r.observables()[1].clone()];
    let f = &r.freqs.hz[..BASELINE_FREQS];
    let maps = vbi_study::solve::exact_maps(&r.system, &r.schedule, &obs, top(&r), false);
    let (chunk, _) = solve_chunk(&r.system, &r.schedule, f, &obs, Method::Exact, Some(&maps));
    assert_matches_baseline(&r, &chunk, f);
    b.bench(|| {
        solve_chunk(&r.system, &r.schedule, f, &obs, Method::Exact, Some(&maps))
            .0
            .re[7]
    });
}

/// Scaling: frequencies (250 → 4000) on the paper model, 1 s window.
#[divan::bench(args = [250, 500, 1000, 2000, 4000], sample_count = 3)]
fn scale_frequencies(b: Bencher, points: usize) {
    let mut doc = paper_doc();
    doc.frequency.as_mut().unwrap().points = points as u32;
    doc.time.end = 1.0;
    let r = resolve(&doc);
    b.bench(|| sd(&r, Method::Exact));
}

/// Scaling: time steps (500 → 8000) at Δt = 1 ms.
#[divan::bench(args = [500, 1000, 2000, 4000, 8000], sample_count = 3)]
fn scale_time_steps(b: Bencher, steps: usize) {
    let mut doc = paper_doc();
    doc.frequency.as_mut().unwrap().points = 250;
    doc.time.end = steps as f64 * doc.time.step;
    let r = resolve(&doc);
    b.bench(|| sd(&r, Method::Exact));
}

/// Scaling: modes per span (1 → 10) with a fixed internal step (the
/// automatic rule would shorten it as the highest mode rises).
#[divan::bench(args = [1, 2, 5, 10], sample_count = 3)]
fn scale_modes_per_span(b: Bencher, modes: u32) {
    let mut doc = paper_doc();
    doc.frequency.as_mut().unwrap().points = 250;
    doc.time.end = 1.0;
    doc.bridge.modes_per_span = Some(modes);
    doc.solver.as_mut().unwrap().substeps = Some(2);
    let r = resolve(&doc);
    b.bench(|| sd(&r, Method::Exact));
}

/// Scaling: spans (1 → 10), 1 s window.
#[divan::bench(args = [1, 2, 5, 10], sample_count = 3)]
fn scale_spans(b: Bencher, spans: usize) {
    let mut doc = paper_doc();
    doc.frequency.as_mut().unwrap().points = 250;
    doc.time.end = 1.0;
    let span = doc.bridge.spans[0].clone();
    doc.bridge.spans = vec![span; spans];
    let r = resolve(&doc);
    b.bench(|| sd(&r, Method::Exact));
}

/// Scaling: vehicles in the train (1 → 8 of the paper's coaches, 7.5 m
/// apart; 15 bridge modes + 10 DOFs and 4 wheelsets per coach), 1 s window.
#[divan::bench(args = [1, 2, 4, 8], sample_count = 3)]
fn scale_vehicles(b: Bencher, vehicles: u32) {
    let r = train_case(vehicles);
    eprintln!(
        "{vehicles} vehicle(s): tabulated maps {}",
        vbi_study::solve::tabulation_pays(
            &r.system,
            &r.schedule,
            &r.freqs.hz,
            r.observables().len(),
            Method::Exact
        )
    );
    b.bench(|| sd(&r, Method::Exact));
}

/// `scale_vehicles` through the RK4 lane kernel only: where the two cross
/// calibrates `tabulation_pays`.
#[divan::bench(args = [1, 2, 4, 8], sample_count = 3)]
fn scale_vehicles_lanes(b: Bencher, vehicles: u32) {
    let r = train_case(vehicles);
    b.bench(|| sd_lanes(&r, Method::Exact));
}

/// `scale_vehicles` through tabulated maps whatever `tabulation_pays`
/// says (tabulation included): the other side of the calibration.
#[divan::bench(args = [1, 2, 4, 8], sample_count = 3)]
fn scale_vehicles_maps(b: Bencher, vehicles: u32) {
    use rayon::prelude::*;
    let r = train_case(vehicles);
    let obs = r.observables();
    b.bench(|| {
        let maps = vbi_study::solve::exact_maps(&r.system, &r.schedule, &obs, top(&r), true);
        r.freqs
            .chunks(vbi_study::plan::FRF_CHUNK)
            .into_par_iter()
            .map(|c| {
                let f = &r.freqs.hz[c];
                vbi_study::solve::solve_exact_with(&maps, &r.system, &r.schedule, f, &obs).re[77]
            })
            .sum::<f64>()
    });
}

/// The paper train with `vehicles` coaches, 250 frequencies, 1 s.
fn train_case(vehicles: u32) -> ResolvedCase {
    let mut doc = vbi_study::case::load(Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/studies/paper-train.yaml"
    )))
    .expect("the shipped study loads")
    .doc;
    doc.frequency.as_mut().unwrap().points = 250;
    doc.time.end = 1.0;
    doc.monte_carlo = None;
    let train = doc.train.as_mut().expect("paper-train has a train");
    if vehicles == 1 {
        train.truncate(1);
    } else {
        train[1].count = Some(vehicles - 1);
    }
    // Outputs on the first vehicle and the bridge only, so that every size runs the same ones.
    doc.outputs.retain(|o| {
        o.dof.as_deref().is_none_or(|d| d.starts_with("vehicle1."))
            && o.contact_force.is_none_or(|w| w == 1)
    });
    resolve(&doc)
}

/// `studies/ice3-viaduct.yaml` (8-car ICE 3, ten 30 m spans, 80 m/s, 6.4 s)
/// with `cars` cars over `spans` spans, the window until the last wheelset
/// leaves, its outputs on the first car and the bridge.
fn viaduct_doc(cars: u32, spans: usize) -> StudyDoc {
    let mut doc = vbi_study::case::load(Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/studies/ice3-viaduct.yaml"
    )))
    .expect("the shipped study loads")
    .doc;
    let span = doc.bridge.spans[0].clone();
    doc.bridge.spans = vec![span; spans];
    let train = doc.train.as_mut().expect("ice3-viaduct has a train");
    train[1].count = Some(cars - 2);
    let r = resolve(&doc);
    doc.time.end = (30.0 * spans as f64 + r.system.vehicle.wheelbase()) / r.system.speed + 0.01;
    doc.outputs.retain(|o| {
        o.dof.as_deref().is_none_or(|d| d.starts_with("vehicle1."))
            && o.bridge_point
                .as_ref()
                .is_none_or(|p| p.span as usize <= spans)
            && o.contact_force.is_none_or(|w| w == 1)
    });
    doc
}

/// Resolving a long-train case (the step rule's bound over every crossing
/// interval: what `plan` and `validate` pay per case).
#[divan::bench(args = [(8, 10), (16, 20)], sample_count = 5)]
fn viaduct_resolve(b: Bencher, (cars, spans): (u32, usize)) {
    let doc = viaduct_doc(cars, spans);
    b.bench(|| resolve(&doc).schedule.substeps);
}

/// One chunk of 64 frequencies of the long-train case through the lane
/// kernel, the rows narrowed to those the train reaches (one thread): a
/// sixteenth of the exact solve's work at 1000 frequencies.
#[divan::bench(args = [(8, 10), (16, 20)], sample_count = 3)]
fn viaduct_exact_chunk(b: Bencher, (cars, spans): (u32, usize)) {
    let r = resolve(&viaduct_doc(cars, spans));
    let obs = r.observables();
    let f = &r.freqs.hz[..vbi_study::plan::FRF_CHUNK];
    b.bench(|| vbi_study::solve::solve_exact(&r.system, &r.schedule, f, &obs).re[77]);
}
