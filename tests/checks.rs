//! Engineering checks end to end, and the first-passage estimate (Rice rate
//! with Vanmarcke's correction, from the rate moments of `ȯ(ω,t)`) and the
//! derivative's σ `sd_rate` against
//! the Monte Carlo engine on the paper model (CI-sized: 1 s, 150
//! frequencies, 400 samples, fixed seed). Limits are chosen where the
//! probability is neither ≈ 0 nor ≈ 1.

use assert_cmd::Command;
use std::path::{Path, PathBuf};
use vbi_study::store::parquet;

fn study_with(limits: &str, tmp: &Path) -> PathBuf {
    let base = std::fs::read_to_string(
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/checks-small.yaml"),
    )
    .unwrap();
    let head = base.split("\nchecks:").next().unwrap();
    let path = tmp.join("study.yaml");
    std::fs::write(&path, format!("{head}\nchecks:\n{limits}")).unwrap();
    path
}

fn run(study: &Path, out: &Path) -> String {
    let o = Command::cargo_bin("vbi-study")
        .unwrap()
        .args(["run", "--out"])
        .arg(out)
        .arg(study)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8_lossy(&o.stdout).into_owned()
}

struct Row {
    check: String,
    p: f64,
    mc: f64,
    lo: f64,
    hi: f64,
    worst: f64,
    passed: bool,
}

fn rows(out: &Path) -> Vec<Row> {
    let t = parquet::read(&out.join("checks-small/base/checks.parquet")).unwrap();
    let f = |c: &str, i: usize| t.floats[c][i];
    (0..t.strings["check"].len())
        .map(|i| Row {
            check: t.strings["check"][i].clone(),
            p: f("p_exceed", i),
            mc: f("mc_p_exceed", i),
            lo: f("mc_p_lo", i),
            hi: f("mc_p_hi", i),
            worst: f("worst", i),
            passed: f("worst", i) <= f("limit", i),
        })
        .collect()
}

#[test]
fn first_passage_estimate_agrees_with_monte_carlo() {
    let tmp = tempfile::tempdir().unwrap();
    let study = study_with(
        "  deck_acceleration: {outputs: [mid1_acc], limit: 0.3}\n  \
         body_acceleration: {limit: 0.5}\n  wheel_unloading: {limit: 0.35}\n",
        tmp.path(),
    );
    let out = tmp.path().join("out");
    let printed = run(&study, &out);
    let r = rows(&out);
    assert_eq!(r.len(), 3);
    for row in &r {
        eprintln!(
            "{}: spectral {:.3}, Monte Carlo {:.3} [{:.3}, {:.3}]",
            row.check, row.p, row.mc, row.lo, row.hi
        );
        // Neither ≈ 0 nor ≈ 1, so the comparison means something.
        assert!(
            row.mc > 0.05 && row.mc < 0.95,
            "{}: MC {}",
            row.check,
            row.mc
        );
        // Every limit here is below μ + 3σ: the 3σ rule fails them.
        assert!(!row.passed && row.worst > 0.0);
    }
    // Every estimate inside the Monte Carlo 99 % interval of its fraction.
    for row in &r {
        assert!(
            row.lo <= row.p && row.p <= row.hi,
            "{}: spectral {} outside MC [{}, {}]",
            row.check,
            row.p,
            row.lo,
            row.hi
        );
    }
    rate_moments_agree_with_monte_carlo(&out.join("checks-small/base"));
    assert!(printed.contains("checks checks-small/base:") && printed.contains("FAIL"));

    // The manifest carries the same rows.
    let m: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("checks-small/manifest.json")).unwrap())
            .unwrap();
    let checks = m["cases"][0]["checks"].as_array().unwrap();
    assert_eq!(checks.len(), 3);
    assert_eq!(checks[1]["check"], "body_acceleration");
    assert!((checks[1]["p_exceed"].as_f64().unwrap() - r[1].p).abs() < 1e-12);
    let files: Vec<&str> = m["cases"][0]["files"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f["path"].as_str().unwrap())
        .collect();
    for f in ["checks.parquet", "mc_peaks.parquet", "mc_paths.parquet"] {
        assert!(files.contains(&format!("base/{f}").as_str()), "{files:?}");
    }
}

/// `sd_rate`, the σ of each output's time derivative from `ȯ(ω,t)`, against
/// the σ of the samples' derivatives (same stencils): the median ratio over
/// the window within 8 %, 95 % of the times within 15 % (400 samples: one
/// sample σ is good to ±3.5 % (1σ); slow outputs have few independent
/// values in the window).
fn rate_moments_agree_with_monte_carlo(case: &Path) {
    let m = parquet::read(&case.join("moments.parquet")).unwrap();
    let c = parquet::read(&case.join("mc.parquet")).unwrap();
    assert_eq!(m.strings["output"], c.strings["output"]);
    let names = &m.strings["output"];
    let mut outputs: Vec<&String> = names.iter().collect();
    outputs.dedup();
    for name in outputs {
        let mut ratios: Vec<f64> = (0..names.len())
            .filter(|&i| &names[i] == name && m.floats["t"][i] > 0.05)
            .filter(|&i| m.floats["sd_rate"][i] > 0.0)
            .map(|i| c.floats["sd_rate"][i] / m.floats["sd_rate"][i])
            .collect();
        assert!(ratios.len() > 100, "{name}");
        ratios.sort_by(f64::total_cmp);
        let median = ratios[ratios.len() / 2];
        let mut dev: Vec<f64> = ratios.iter().map(|x| (x - 1.0).abs()).collect();
        dev.sort_by(f64::total_cmp);
        let p95 = dev[dev.len() * 95 / 100];
        eprintln!(
            "{name}: sd_rate MC/spectral median {median:.4}, 95th percentile |ratio − 1| {p95:.4}"
        );
        assert!((median - 1.0).abs() < 0.08, "{name}: median ratio {median}");
        assert!(p95 < 0.15, "{name}: 95th percentile deviation {p95}");
    }
}

#[test]
fn default_limits_pass_the_small_case_and_quiet_prints_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let study = study_with(
        "  deck_acceleration: {}\n  body_acceleration: {level: good}\n  wheel_unloading: {}\n",
        tmp.path(),
    );
    let out = tmp.path().join("out");
    let printed = run(&study, &out);
    let r = rows(&out);
    // Every deck-acceleration output is checked when none is named.
    assert_eq!(
        r.iter().filter(|x| x.check == "deck_acceleration").count(),
        1
    );
    let t = parquet::read(&out.join("checks-small/base/checks.parquet")).unwrap();
    let limits = &t.floats["limit"];
    assert_eq!(limits, &vec![3.5, 1.3, 0.6]);
    for row in &r {
        assert!(row.passed, "{}", row.check);
        assert!(
            row.p < 0.01 && row.mc < 0.02,
            "{}: {} {}",
            row.check,
            row.p,
            row.mc
        );
    }
    assert_eq!(printed.matches("PASS").count(), 3, "{printed}");
    // The unloading ratio's static load is the model's P = M g / 4 (134.63 kN with g = 9.8).
    let p = t.floats["static_load"][2];
    assert!((p - 134.63e3).abs() < 10.0, "{p}");
    let o = Command::cargo_bin("vbi-study")
        .unwrap()
        .args(["run", "--quiet", "--out"])
        .arg(&out)
        .arg(&study)
        .output()
        .unwrap();
    assert!(o.status.success());
    assert!(
        o.stdout.is_empty(),
        "{}",
        String::from_utf8_lossy(&o.stdout)
    );
}
