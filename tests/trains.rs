//! Trains through the binary: a paper coach, an articulated unit (three
//! bodies on four Jacobs bogies) and a two-axle wagon in one train, and the
//! vehicle library listing.

use assert_cmd::Command;
use std::path::PathBuf;
use vbi_study::store::parquet;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The mean contact forces before the bridge are the static wheel loads,
/// which for these statically determinate layouts have closed forms: an
/// articulated end bogie carries half a body, a shared bogie two halves, a
/// wagon wheelset half the body (numbers from tests/data/mixed-train.yaml,
/// g = 9.8).
#[test]
fn mixed_train_runs_and_its_wheels_carry_the_closed_form_static_loads() {
    let tmp = tempfile::tempdir().unwrap();
    let o = Command::cargo_bin("vbi-study")
        .unwrap()
        .args(["run", "--quiet", "--out"])
        .arg(tmp.path())
        .arg(root().join("tests/data/mixed-train.yaml"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let m = parquet::read(&tmp.path().join("mixed-train/base/moments.parquet")).unwrap();
    let (out, t, mean, sd) = (
        &m.strings["output"],
        &m.floats["t"],
        &m.floats["mean"],
        &m.floats["sd"],
    );
    let at0 = |name: &str| {
        (0..out.len())
            .find(|&i| out[i] == name && t[i] == 0.0)
            .map(|i| (mean[i], sd[i]))
            .unwrap_or_else(|| panic!("no row for {name} at t = 0"))
    };
    let g = 9.8;
    let end_bogie = (30_000.0 / 2.0 + 2_500.0) * g / 2.0 + 1_800.0 * g;
    let shared_bogie = (30_000.0 + 2_500.0) * g / 2.0 + 1_800.0 * g;
    let wagon = (20_000.0 / 2.0 + 1_200.0) * g;
    for (name, want) in [
        ("contact5", end_bogie),
        ("contact7", shared_bogie),
        ("contact14", wagon),
    ] {
        let (mu, sigma) = at0(name);
        assert!((mu - want).abs() < 1e-6 * want, "{name}: {mu} vs {want}");
        assert!(sigma > 0.0, "{name}: the track excites every wheel");
    }
    for name in ["body2_acc", "wagon_acc"] {
        assert!(at0(name).1 > 0.0, "{name}");
    }
}

#[test]
fn vehicles_lists_every_preset_with_its_source() {
    let o = Command::cargo_bin("vbi-study")
        .unwrap()
        .arg("vehicles")
        .output()
        .unwrap();
    assert!(o.status.success());
    let text = String::from_utf8_lossy(&o.stdout);
    for p in vbi_study::model::library::presets() {
        assert!(text.contains(p.name), "{}", p.name);
    }
    for c in vbi_study::model::library::consists() {
        assert!(text.contains(c.name), "{}", c.name);
    }
    assert_eq!(
        text.matches("source: ").count(),
        vbi_study::model::library::presets().len() + vbi_study::model::library::consists().len()
    );
    assert!(text.contains("10 DOFs, 4 wheelsets"), "{text}");
    assert!(
        text.contains("8 cars") && text.contains("32 wheelsets, 482.8 t, 193.3 m"),
        "{text}"
    );
}
