//! General bridges through the binary: the paper's spans given as a modes
//! file (a CSV written here from the analytic shapes) reproduce the analytic
//! run, a sweep over the modes file reads each case's own file, and a
//! continuous beam runs.

use assert_cmd::Command;
use std::f64::consts::PI;
use std::path::Path;
use vbi_study::store::parquet;

const HEAD: &str = "name: NAME
speed: 60.0
gravity: 9.8
track: {spectrum: fra, class: 6, safety_factor: 1.0}
frequency: {min_hz: 0.6, max_hz: 30.0, points: 60, spacing: log}
time: {end: 0.8, step: 0.002}
solver: {method: exact}
vehicle:
  body:      {mass: 41750.0, pitch_inertia: 2.08e6}
  bogie:     {mass: 3040.0,  pitch_inertia: 3930.0}
  wheelset:  {mass: 1780.0}
  primary:   {stiffness: 1.18e6, damping: 3.92e4}
  secondary: {stiffness: 5.3e5,  damping: 9.02e4}
  contact:   {stiffness: 1.5e8,  damping: 1.8e5}
  half_bogie_distance: 8.75
  half_axle_distance: 1.25
outputs:
  - {name: body_acc, dof: body.bounce, quantity: acceleration}
  - {name: mid1_disp, bridge_point: {span: 1, position: 0.5}, quantity: displacement}
  - {name: mid2_acc, bridge_point: {span: 2, position: 0.5}, quantity: acceleration}
  - {name: contact1, contact_force: 1}
";

const SPAN: &str = "{length: 30.0, EI: 2.459e11, mass_per_length: 3.14e4, damping_ratio: 0.01}";

/// The paper's 3 × 5 simply supported modes every `h` m, scaled by `scale`.
fn write_modes(path: &Path, h: f64, scale: f64) {
    let rows = (90.0 / h).round() as usize;
    let mut text = String::from("# paper spans, 5 modes each\nx");
    for m in 1..=15 {
        text += &format!(",phi{m}");
    }
    text += "\n";
    for i in 0..=rows {
        let x = i as f64 * h;
        text += &format!("{x}");
        for s in 0..3 {
            for n in 1..=5 {
                let start = 30.0 * s as f64;
                let v = if (start..=start + 30.0).contains(&x) {
                    scale * (n as f64 * PI * (x - start) / 30.0).sin()
                } else {
                    0.0
                };
                text += &format!(",{v:e}");
            }
        }
        text += "\n";
    }
    std::fs::write(path, text).unwrap();
}

/// The modes block for the tabulated study: frequencies, ξ and `m l / 2`
/// modal masses of the analytic spans (times `scale²`).
fn modes_yaml(file: &str, scale: f64) -> String {
    let mut s = format!(
        "bridge:\n  spans: [{{length: 30.0}}, {{length: 30.0}}, {{length: 30.0}}]\n  modes_file:\n    file: {file}\n    modes:\n"
    );
    for _ in 0..3 {
        for n in 1..=5 {
            let f = (n as f64 * PI / 30.0).powi(2) * (2.459e11f64 / 3.14e4).sqrt() / (2.0 * PI);
            s += &format!(
                "      - {{frequency_hz: {f}, damping_ratio: 0.01, modal_mass: {}}}\n",
                3.14e4 * 30.0 / 2.0 * scale * scale
            );
        }
    }
    s
}

fn run(dir: &Path, study: &str, name: &str) -> std::path::PathBuf {
    let file = dir.join(format!("{name}.yaml"));
    std::fs::write(&file, study.replace("NAME", name)).unwrap();
    let o = Command::cargo_bin("vbi-study")
        .unwrap()
        .args(["run", "--quiet", "--out"])
        .arg(dir.join("out"))
        .arg(&file)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    dir.join("out").join(name)
}

fn column(case: &Path, name: &str) -> Vec<f64> {
    parquet::read(&case.join("moments.parquet")).unwrap().floats[name].clone()
}

fn max_diff_over_peak(a: &[f64], b: &[f64]) -> f64 {
    let peak = a.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
        / peak
}

#[test]
fn a_modes_file_of_the_paper_spans_reproduces_the_analytic_run() {
    let tmp = tempfile::tempdir().unwrap();
    write_modes(&tmp.path().join("modes.csv"), 0.05, 1.0);
    let analytic =
        format!("{HEAD}bridge:\n  spans: [{SPAN}, {SPAN}, {SPAN}]\n  modes_per_span: 5\n");
    let tabulated = format!("{HEAD}{}", modes_yaml("modes.csv", 1.0));
    let a = run(tmp.path(), &analytic, "analytic").join("base");
    let t = run(tmp.path(), &tabulated, "tabulated").join("base");
    for col in ["mean", "sd"] {
        let d = max_diff_over_peak(&column(&a, col), &column(&t, col));
        assert!(d < 1e-6, "{col}: {d:e}");
    }
    let manifest = std::fs::read_to_string(t.parent().unwrap().join("manifest.json")).unwrap();
    assert!(manifest.contains("sha256"), "the modes file is recorded");
}

/// Shapes scaled by 2 with modal masses scaled by 4 are the same bridge;
/// shapes scaled by 2 with the unscaled masses are a different one: a sweep
/// over the file must read each case's own table.
#[test]
fn a_sweep_over_the_modes_file_reads_each_file() {
    let tmp = tempfile::tempdir().unwrap();
    write_modes(&tmp.path().join("one.csv"), 0.25, 1.0);
    write_modes(&tmp.path().join("two.csv"), 0.25, 2.0);
    let study = format!(
        "{HEAD}{}sweep:\n  bridge.modes_file.file: [one.csv, two.csv]\n",
        modes_yaml("one.csv", 1.0)
    );
    let out = run(tmp.path(), &study, "swept");
    let one = column(&out.join("bridge.modes_file.file=one.csv"), "mean");
    let two = column(&out.join("bridge.modes_file.file=two.csv"), "mean");
    assert!(
        max_diff_over_peak(&one, &two) > 1e-3,
        "the two files gave the same results"
    );
}

#[test]
fn a_continuous_beam_study_runs() {
    let tmp = tempfile::tempdir().unwrap();
    let study = format!(
        "{HEAD}bridge:\n  spans: [{SPAN}, {SPAN}, {SPAN}]\n  modes_per_span: 3\n  continuous: true\n"
    );
    let c = run(tmp.path(), &study, "continuous").join("base");
    let mean = column(&c, "mean");
    assert!(mean.iter().all(|x| x.is_finite()));
}

/// A continuous beam's internal forces through the binary: the moment over
/// the first inner support hogs (negative) while the coach is on the first
/// span, the midspan moment sags, units are recorded.
#[test]
fn a_continuous_beam_reports_hogging_over_its_supports() {
    let tmp = tempfile::tempdir().unwrap();
    let outputs = "  - {name: m_support2, bridge_point: {span: 1, position: 1.0}, quantity: bending_moment}\n  - {name: m_mid1, bridge_point: {span: 1, position: 0.5}, quantity: bending_moment}\n  - {name: r2, support_reaction: 2}\n";
    let study = format!(
        "{HEAD}{outputs}bridge:\n  spans: [{SPAN}, {SPAN}, {SPAN}]\n  modes_per_span: 3\n  continuous: true\n"
    );
    let c = run(tmp.path(), &study, "hogging").join("base");
    let t = parquet::read(&c.join("moments.parquet")).unwrap();
    let (names, mean) = (&t.strings["output"], &t.floats["mean"]);
    let of = |name: &str| -> Vec<f64> {
        names
            .iter()
            .zip(mean)
            .filter(|(n, _)| *n == name)
            .map(|(_, m)| *m)
            .collect()
    };
    let hog = of("m_support2").iter().fold(0.0f64, |m, &x| m.min(x));
    let sag = of("m_mid1").iter().fold(0.0f64, |m, &x| m.max(x));
    assert!(hog < -1e5 && sag > 1e6, "{hog} {sag}");
    assert!(of("r2").iter().any(|&r| r > 1e5));
    let units = &t.metadata["units"];
    assert!(
        units.contains("m_support2") && units.contains("N·m"),
        "{units}"
    );
}

/// Internal forces need curvature and the static system, which a modes
/// file does not give: a clear error naming the output's key and the file.
#[test]
fn internal_forces_on_tabulated_modes_are_refused() {
    let tmp = tempfile::tempdir().unwrap();
    write_modes(&tmp.path().join("modes.csv"), 0.25, 1.0);
    let study = format!(
        "{HEAD}  - {{name: m_mid1, bridge_point: {{span: 1, position: 0.5}}, quantity: bending_moment}}\n  - {{name: r1, support_reaction: 1}}\n{}",
        modes_yaml("modes.csv", 1.0)
    );
    let file = tmp.path().join("tab.yaml");
    std::fs::write(&file, study.replace("NAME", "tab")).unwrap();
    let o = Command::cargo_bin("vbi-study")
        .unwrap()
        .arg("validate")
        .arg(&file)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    for key in ["outputs[4].quantity", "outputs[5].support_reaction"] {
        assert!(err.contains(key), "{key}: {err}");
    }
    assert!(err.contains("`bridge.modes_file` does not give"), "{err}");
}
