//! Deterministic studies (issue #7 items 3 and 5): an HSLM-A speed sweep
//! through the binary peaks at the resonance speeds v = f₁·D/i, a sharded
//! run gives the same bytes; a measured profile that is zero reproduces the
//! moving-load mean, and a single-cosine profile the FRF of its frequency.

use arrow::array::{Array, DictionaryArray, Float64Array, StringArray};
use arrow::datatypes::Int32Type;
use assert_cmd::Command;
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use std::path::{Path, PathBuf};
use vbi_study::case::{HistoryCase, resolve_history};
use vbi_study::solve::{solve_exact, solve_mean};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn bin() -> Command {
    Command::cargo_bin("vbi-study").unwrap()
}

fn run(args: &[&str], study: &Path, out: &Path) -> String {
    let o = bin()
        .args(args)
        .arg(study)
        .arg("--out")
        .arg(out)
        .env_remove("SLURM_CPUS_PER_TASK")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(o.status.success(), "{args:?}: {err}");
    err
}

fn read(path: &Path) -> arrow::record_batch::RecordBatch {
    let file = std::fs::File::open(path).unwrap();
    let batches: Vec<_> = ParquetRecordBatchReaderBuilder::try_new(file)
        .unwrap()
        .build()
        .unwrap()
        .map(|b| b.unwrap())
        .collect();
    arrow::compute::concat_batches(&batches[0].schema(), &batches).unwrap()
}

fn f64s(b: &arrow::record_batch::RecordBatch, name: &str) -> Vec<f64> {
    let c = b.column_by_name(name).unwrap();
    c.as_any()
        .downcast_ref::<Float64Array>()
        .unwrap()
        .values()
        .to_vec()
}

fn strings(b: &arrow::record_batch::RecordBatch, name: &str) -> Vec<String> {
    let c = b.column_by_name(name).unwrap();
    let d = c
        .as_any()
        .downcast_ref::<DictionaryArray<Int32Type>>()
        .unwrap();
    let v = d.values().as_any().downcast_ref::<StringArray>().unwrap();
    d.keys()
        .iter()
        .map(|k| v.value(k.unwrap() as usize).to_string())
        .collect()
}

/// f₁ of the paper span, Hz: (π/2L²)·√(EI/m).
fn f1() -> f64 {
    std::f64::consts::PI / (2.0 * 30.0f64.powi(2)) * (2.459e11f64 / 3.14e4).sqrt()
}

#[test]
fn hslm_sweep_through_the_binary_peaks_at_f1_d() {
    let tmp = tempfile::tempdir().unwrap();
    let study = root().join("tests/data/hslm-sweep.yaml");
    run(&["run", "--quiet", "--jobs", "2"], &study, tmp.path());
    let dir = tmp.path().join("hslm-sweep");
    let mut curve = Vec::new();
    for entry in std::fs::read_dir(&dir).unwrap() {
        let case = entry.unwrap().path();
        if !case.is_dir() {
            continue;
        }
        let p = read(&case.join("peaks.parquet"));
        let (out, q) = (strings(&p, "output"), strings(&p, "quantity"));
        assert_eq!(out, ["mid_disp", "mid_acc"]);
        assert_eq!(q, ["displacement", "acceleration"]);
        let speed = f64s(&p, "speed")[0];
        let (max_abs, t_at) = (f64s(&p, "max_abs"), f64s(&p, "t_at_max"));
        // The history holds the peak that peaks.parquet reports, at its time.
        let h = read(&case.join("history.parquet"));
        let (ho, t, v) = (strings(&h, "output"), f64s(&h, "t"), f64s(&h, "value"));
        let acc: Vec<(f64, f64)> = ho
            .iter()
            .zip(t.iter().zip(&v))
            .filter(|(o, _)| *o == "mid_acc")
            .map(|(_, (&t, &v))| (t, v))
            .collect();
        assert_eq!(acc.len(), 5501);
        let worst = acc.iter().fold(
            (0.0, 0.0f64),
            |m, &(t, v)| {
                if v.abs() > m.1 { (t, v.abs()) } else { m }
            },
        );
        assert_eq!((worst.0, worst.1), (t_at[1], max_abs[1]));
        curve.push((speed, max_abs[1], max_abs[0]));
    }
    curve.sort_by(|a, b| a.0.total_cmp(&b.0));
    assert_eq!(curve.len(), 24);
    let peak = curve
        .iter()
        .fold(curve[0], |m, &c| if c.1 > m.1 { c } else { m });
    let resonance = f1() * 18.0; // HSLM-A1: D = 18 m, i = 1
    assert!(
        (peak.0 - resonance).abs() <= 1.0,
        "peak at {} m/s, f1·D = {resonance:.2} m/s; curve {curve:?}",
        peak.0
    );
    // Resonance builds up: at the peak the deck acceleration is several times
    // the off-resonance one, and the deflection peaks there too.
    let off = curve.iter().find(|c| c.0 == 72.0).unwrap();
    assert!(peak.1 > 3.0 * off.1, "{peak:?} vs {off:?}");
    let disp_peak = curve
        .iter()
        .fold(curve[0], |m, &c| if c.2 > m.2 { c } else { m });
    assert!((disp_peak.0 - resonance).abs() <= 2.0, "{disp_peak:?}");
    // The manifest names the files and the exact solver.
    let manifest: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("manifest.json")).unwrap()).unwrap();
    let case0 = &manifest["cases"][0];
    assert_eq!(case0["solver"]["method"], "moving_forces");
    let files: Vec<&str> = case0["files"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f["path"].as_str().unwrap())
        .collect();
    assert!(
        files.iter().any(|f| f.ends_with("/history.parquet")),
        "{files:?}"
    );
    assert!(
        files.iter().any(|f| f.ends_with("/peaks.parquet")),
        "{files:?}"
    );
    assert_eq!(case0["jobs"][0]["kind"], "history");
    // A second run reuses every job and rewrites the same bytes.
    let before = std::fs::read(dir.join("speed=88/history.parquet")).unwrap();
    let log = run(&["run", "--jobs", "2"], &study, tmp.path());
    assert!(!log.contains("error"), "{log}");
    assert_eq!(
        std::fs::read(dir.join("speed=88/history.parquet")).unwrap(),
        before
    );
}

#[test]
fn sharded_history_jobs_merge_to_the_bytes_of_one_run() {
    let tmp = tempfile::tempdir().unwrap();
    let study = root().join("tests/data/hslm-sweep.yaml");
    let (one, out) = (tmp.path().join("one"), tmp.path().join("sharded"));
    run(&["run", "--quiet", "--jobs", "1"], &study, &one);
    for i in [1, 0] {
        let spec = format!("{i}/2");
        run(
            &[
                "run", "--jobs", "1", "--shard", &spec, "--stage", "spectral",
            ],
            &study,
            &out,
        );
    }
    run(&["merge", "--quiet"], &study, &out);
    for case in ["speed=40", "speed=88", "speed=120"] {
        for f in ["history.parquet", "peaks.parquet"] {
            let a = std::fs::read(one.join("hslm-sweep").join(case).join(f)).unwrap();
            let b = std::fs::read(out.join("hslm-sweep").join(case).join(f)).unwrap();
            assert_eq!(a, b, "{case}/{f}");
        }
    }
}

/// The profile study with its profile replaced by `csv`.
fn profile_case(csv: &str) -> vbi_study::case::history::ProfileCase {
    let tmp = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(root().join("tests/data/profile-run.yaml"))
        .unwrap()
        .replace(
            "profiles/cosine-12m.csv",
            &root()
                .join("tests/data/profiles")
                .join(csv)
                .display()
                .to_string(),
        );
    let path = tmp.path().join("p.yaml");
    std::fs::write(&path, text).unwrap();
    let study = vbi_study::case::load(&path).unwrap();
    match resolve_history(&study.doc) {
        HistoryCase::Profile(p) => p,
        HistoryCase::MovingForces(_) => panic!("a profile study"),
    }
}

#[test]
fn a_zero_profile_reproduces_the_moving_load_mean() {
    let p = profile_case("zero.csv");
    let h = vbi_study::run::deterministic::solve(&HistoryCase::Profile(p.clone()));
    let obs: Vec<_> = p.outputs.iter().map(|o| o.observable.clone()).collect();
    let mean = solve_mean(&p.system, &p.schedule, &obs);
    for o in 0..obs.len() {
        let m = mean.series(o);
        let scale = m.iter().fold(0.0f64, |a, x| a.max(x.abs()));
        let times = m.len();
        let err = (0..times).fold(0.0f64, |a, n| a.max((h[o * times + n] - m[n]).abs()));
        assert!(err <= 1e-12 * scale, "output {o}: {err} vs scale {scale}");
    }
}

#[test]
fn a_cosine_profile_gives_the_frf_response_of_its_frequency() {
    let p = profile_case("cosine-12m.csv");
    let h = vbi_study::run::deterministic::solve(&HistoryCase::Profile(p.clone()));
    let obs: Vec<_> = p.outputs.iter().map(|o| o.observable.clone()).collect();
    let mean = solve_mean(&p.system, &p.schedule, &obs);
    // r(x) = A cos(Ωx) = Re(A e^{jΩx}): the response is μ(t) + Re(A·y(ω,t)), ω = vΩ.
    let (a, f) = (1e-3, 60.0 / 12.0);
    let frf = solve_exact(&p.system, &p.schedule, &[f], &obs);
    for o in 0..obs.len() {
        let m = mean.series(o);
        let times = m.len();
        let dynamic: Vec<f64> = (0..times).map(|n| a * frf.re[o * times + n]).collect();
        let scale = dynamic.iter().fold(0.0f64, |s, x| s.max(x.abs()));
        let err = (0..times).fold(0.0f64, |e, n| {
            e.max((h[o * times + n] - m[n] - dynamic[n]).abs())
        });
        eprintln!("output {o}: max |error| {err:.3e}, max |Re(A·y)| {scale:.3e}");
        assert!(err <= 1e-3 * scale, "output {o}: {err} vs {scale}");
    }
}

/// Internal forces under moving forces through the binary: one 100 kN axle
/// creeping over a 30 m span peaks at `PL/4` at midspan and at `P` in the
/// end reaction (three modes and the static correction), and
/// `peaks.parquet` names the quantities.
#[test]
fn a_creeping_axle_peaks_at_the_static_moment_and_reaction() {
    let tmp = tempfile::tempdir().unwrap();
    let study = tmp.path().join("creep.yaml");
    std::fs::write(
        &study,
        "name: creep
bridge:
  spans: [{length: 30.0, EI: 2.459e11, mass_per_length: 3.14e4, damping_ratio: 0.02}]
  modes_per_span: 3
moving_forces: {axles: [{offset: 0.0, load: 100.0e3}]}
speed: 1.0
time: {end: 30.0, step: 0.01}
outputs:
  - {name: m_mid, bridge_point: {span: 1, position: 0.5}, quantity: bending_moment}
  - {name: v_q, bridge_point: {span: 1, position: 0.25}, quantity: shear_force}
  - {name: r1, support_reaction: 1}
  - {name: mid_disp, bridge_point: {span: 1, position: 0.5}, quantity: displacement}
",
    )
    .unwrap();
    run(&["run", "--quiet"], &study, tmp.path());
    let p = read(&tmp.path().join("creep/base/peaks.parquet"));
    assert_eq!(
        strings(&p, "quantity"),
        [
            "bending_moment",
            "shear_force",
            "support_reaction",
            "displacement"
        ]
    );
    let peak = f64s(&p, "max_abs");
    let (pl4, load) = (100.0e3 * 30.0 / 4.0, 100.0e3);
    assert!((peak[0] / pl4 - 1.0).abs() < 2e-3, "{} vs {pl4}", peak[0]);
    // |V| at a quarter: 3P/4 just after the axle has passed it.
    assert!((peak[1] / (0.75 * load) - 1.0).abs() < 2e-3, "{}", peak[1]);
    assert!((peak[2] / load - 1.0).abs() < 2e-3, "{}", peak[2]);
}
