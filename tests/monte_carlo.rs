//! The spectral core against the Monte Carlo engine on a CI-sized case
//! (paper model, 1 s window, 150 frequencies, 400 samples, fixed seed):
//! `vbi-study compare` must find spectral σ and μ inside the MC 99 %
//! intervals at 8 times for all five outputs. Breaking either side on
//! purpose makes it fail (checked when the test was written: the one- vs
//! two-sided mix-up `sqrt(S ΔΩ)` in the samples puts all 40 σ outside, and
//! starting the FRF from rest instead of the stationary state puts 21
//! outside). Also: results do not depend on the thread count.

use assert_cmd::Command;
use std::path::{Path, PathBuf};

fn study() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/mc-small.yaml")
}

fn run(out: &Path, jobs: &str) {
    run_with(&study(), out, &["--jobs", jobs]);
}

/// `vbi-study run --quiet <extra> --out <out> <study>`, which must succeed.
fn run_with(study: &Path, out: &Path, extra: &[&str]) {
    let o = Command::cargo_bin("vbi-study")
        .unwrap()
        .args(["run", "--quiet"])
        .args(extra)
        .arg("--out")
        .arg(out)
        .arg(study)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn spectral_results_lie_inside_the_monte_carlo_intervals() {
    let tmp = tempfile::tempdir().unwrap();
    let (one, two) = (tmp.path().join("one"), tmp.path().join("two"));
    run(&one, "1");
    run(&two, "2");
    for f in ["moments.parquet", "epsd.parquet", "mc.parquet"] {
        let a = std::fs::read(one.join("mc-small/base").join(f)).unwrap();
        let b = std::fs::read(two.join("mc-small/base").join(f)).unwrap();
        assert!(a == b, "{f} differs between 1 and 2 threads");
    }
    let o = Command::cargo_bin("vbi-study")
        .unwrap()
        .arg("compare")
        .arg(&one)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "{text}\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(
        text.contains(
            "every compared value inside its interval at 99 % for all comparisons together"
        ),
        "{text}"
    );
    // 5 outputs × 8 times, a σ and a μ verdict each, all inside even the
    // per-comparison 99 % intervals on this seed.
    assert_eq!(text.matches(" ok ").count(), 80, "{text}");
    assert!(text.contains("0 of 80 comparisons outside"), "{text}");
    assert!(!text.contains("OUT"), "{text}");
    assert!(text.contains("needs N ≥ 770"), "{text}");
}

#[test]
fn compare_fails_when_the_spectral_sd_is_off() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    run(&out, "2");
    // Tamper with the spectral σ (a factor √2, the classic one-/two-sided
    // mix-up): compare must exit 6 and say where.
    let moments = out.join("mc-small/base/moments.parquet");
    let t = vbi_study::store::parquet::read(&moments).unwrap();
    let n = t.floats["sd"].len();
    let table = vbi_study::store::parquet::Table {
        columns: vec![
            (
                "output".into(),
                vbi_study::store::parquet::Column::Dictionary {
                    keys: {
                        let mut names: Vec<String> = Vec::new();
                        t.strings["output"]
                            .iter()
                            .map(|s| {
                                if !names.contains(s) {
                                    names.push(s.clone());
                                }
                                names.iter().position(|x| x == s).unwrap() as i32
                            })
                            .collect()
                    },
                    values: {
                        let mut names: Vec<String> = Vec::new();
                        for s in &t.strings["output"] {
                            if !names.contains(s) {
                                names.push(s.clone());
                            }
                        }
                        names
                    },
                },
            ),
            (
                "t".into(),
                vbi_study::store::parquet::Column::Float64(t.floats["t"].clone()),
            ),
            (
                "mean".into(),
                vbi_study::store::parquet::Column::Float64(t.floats["mean"].clone()),
            ),
            (
                "sd".into(),
                vbi_study::store::parquet::Column::Float64(
                    t.floats["sd"].iter().map(|s| s * 2f64.sqrt()).collect(),
                ),
            ),
        ],
        metadata: vec![],
    };
    assert_eq!(table.rows(), n);
    std::fs::write(&moments, table.to_parquet().unwrap()).unwrap();
    let o = Command::cargo_bin("vbi-study")
        .unwrap()
        .arg("compare")
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(6));
    assert!(String::from_utf8_lossy(&o.stdout).contains("OUT"));
    assert!(String::from_utf8_lossy(&o.stderr).contains("mc-small/base"));
}

/// `vbi-study run` of `tests/data/<file>` into a fresh folder, then
/// `compare` of it, which must succeed: its report.
fn run_and_compare(file: &str) -> String {
    let tmp = tempfile::tempdir().unwrap();
    let study = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(file);
    run_with(&study, tmp.path(), &[]);
    let o = Command::cargo_bin("vbi-study")
        .unwrap()
        .arg("compare")
        .arg(tmp.path())
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(o.status.success(), "{text}");
    text
}

/// Issue #7's acceptance: a 3-vehicle train (45 DOFs, 12 wheelsets) on the
/// paper's bridge, spectral against Monte Carlo, with outputs on the first
/// and the last vehicle and the third vehicle's leading contact force.
#[test]
fn a_three_vehicle_train_agrees_with_its_monte_carlo_ensemble() {
    let text = run_and_compare("mc-train.yaml");
    assert!(!text.contains("OUT"), "{text}");
    // 6 outputs × 8 times × (σ, μ).
    assert!(text.contains("of 96 comparisons outside"), "{text}");
    assert!(
        text.contains("body3_acc") && text.contains("contact9"),
        "{text}"
    );
}

/// The internal forces (bending moments at midspan and quarter span,
/// shear, an end and an inner support reaction) and the `W_b`-weighted
/// car-body acceleration, spectral against Monte Carlo: the engines read
/// the forces through the static correction, the spectral side weights
/// each frequency's amplitude by `W(f)` while the samples pass through the
/// digital filter from the start of their run-in, so σ and μ must lie
/// inside the ensemble's intervals like every other output.
#[test]
fn internal_forces_and_weighted_accelerations_agree_with_monte_carlo() {
    let text = run_and_compare("mc-forces.yaml");
    assert!(
        text.contains(
            "every compared value inside its interval at 99 % for all comparisons together"
        ),
        "{text}"
    );
    // 6 outputs × 8 times × (σ, μ).
    assert!(text.contains("of 96 comparisons outside"), "{text}");
    for name in ["m_mid1", "m_q2", "v_q1", "r1", "r2", "body_wb"] {
        assert!(text.contains(name), "{name}: {text}");
    }
}
