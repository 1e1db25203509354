//! `plot` and `report` end to end on CI-sized studies: every kind of figure
//! is written for every output, as a valid PNG (signature, IHDR size) and a
//! valid SVG of the expected size; the sweep figure appears for a sweep;
//! the report is one self-contained HTML page with its tables and images.

use assert_cmd::Command;
use std::path::{Path, PathBuf};

fn data(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

fn vbi(args: &[&str], dir: &Path) -> String {
    let o = Command::cargo_bin("vbi-study")
        .unwrap()
        .args(args)
        .arg(dir)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn run(study: &str, out: &Path) {
    let o = Command::cargo_bin("vbi-study")
        .unwrap()
        .args(["run", "--quiet", "--out"])
        .arg(out)
        .arg(data(study))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

/// Width and height from a PNG's IHDR chunk, after checking the signature.
fn png_size(bytes: &[u8]) -> (u32, u32) {
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "not a PNG");
    assert_eq!(&bytes[12..16], b"IHDR");
    let be = |i: usize| u32::from_be_bytes([bytes[i], bytes[i + 1], bytes[i + 2], bytes[i + 3]]);
    assert!(
        bytes.ends_with(&[0x49, 0x45, 0x4e, 0x44, 0xae, 0x42, 0x60, 0x82]),
        "no IEND"
    );
    (be(16), be(20))
}

/// Decodes the PNG and counts its distinct colours (a blank image has one).
fn colours(bytes: &[u8]) -> usize {
    let img = image::load_from_memory(bytes).unwrap().to_rgb8();
    let mut c: Vec<[u8; 3]> = img.pixels().map(|p| p.0).collect();
    c.sort();
    c.dedup();
    c.len()
}

#[test]
fn every_kind_of_figure_is_a_valid_image() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path();
    run("checks-small.yaml", out);
    let printed = vbi(&["plot", "--format", "png,svg", "--times", "0.25,0.5"], out);
    let dir = out.join("checks-small/plots/base");
    let outputs = ["body_disp", "body_acc", "mid1_disp", "mid1_acc", "contact1"];
    let kinds = ["moments", "sigma", "epsd", "epsd_slices"];
    for o in outputs {
        for k in kinds {
            let png = std::fs::read(dir.join(format!("{o}_{k}.png"))).unwrap();
            assert_eq!(png_size(&png), (1000, 600), "{o}_{k}.png");
            assert!(colours(&png) > 20, "{o}_{k}.png looks blank");
            let svg = std::fs::read_to_string(dir.join(format!("{o}_{k}.svg"))).unwrap();
            assert!(svg.starts_with("<svg"), "{o}_{k}.svg");
            assert!(svg.contains(r#"width="1000""#) && svg.contains(r#"height="600""#));
            assert!(svg.trim_end().ends_with("</svg>"));
            assert!(
                svg.contains("t (s)") || svg.contains("f (Hz)"),
                "axis label in {o}_{k}.svg"
            );
        }
    }
    // Units on the axes, the κ of the study, the MC overlays, the slice times.
    let s = std::fs::read_to_string(dir.join("mid1_acc_moments.svg")).unwrap();
    assert!(
        s.contains("m/s²") && s.contains("μ ± 3σ spectral"),
        "labels"
    );
    assert!(s.contains("Monte Carlo samples (3)") && s.contains("Monte Carlo mean"));
    let s = std::fs::read_to_string(dir.join("mid1_acc_epsd_slices.svg")).unwrap();
    assert!(
        s.contains("t = 0.25 s") && s.contains("t = 0.5 s"),
        "slice times"
    );
    let s = std::fs::read_to_string(dir.join("mid1_acc_epsd.svg")).unwrap();
    assert!(s.contains("log10 S ((m/s²)²/Hz)"), "colour bar label");
    assert_eq!(printed.lines().count(), outputs.len() * kinds.len() * 2);
    // Nothing left in the staging area.
    assert!(!std::fs::read_dir(out.join(".vbi")).unwrap().any(|e| {
        e.unwrap()
            .file_name()
            .to_string_lossy()
            .starts_with("staging-")
    }));

    // The report: one file, self-contained.
    vbi(&["report"], out);
    let html = std::fs::read_to_string(out.join("checks-small/report.html")).unwrap();
    assert!(html.starts_with("<!DOCTYPE html>") && html.trim_end().ends_with("</html>"));
    assert!(html.contains("Engineering checks") && html.contains("deck_acceleration"));
    assert!(html.contains("PASS") && html.contains("Monte Carlo P"));
    assert!(html.contains("Solver") && html.contains("SHA-256"));
    assert!(
        !html.contains("src=\"http") && !html.contains("src=\"/"),
        "external resources"
    );
    // 3 figures per output (moments, σ, EPSD map), each a PNG that decodes.
    let imgs: Vec<&str> = html.split("data:image/png;base64,").skip(1).collect();
    assert_eq!(imgs.len(), 3 * outputs.len());
    use base64::Engine;
    let first = imgs[0].split('"').next().unwrap();
    let png = base64::engine::general_purpose::STANDARD
        .decode(first)
        .unwrap();
    assert_eq!(png_size(&png), (1000, 600));
}

#[test]
fn a_sweep_gets_peak_against_parameter_figures() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path();
    run("small-sweep.yaml", out);
    vbi(&["plot"], out);
    let dir = out.join("small-sweep/plots");
    let png = std::fs::read(dir.join("sweep_mid1_acc.png")).unwrap();
    assert_eq!(png_size(&png), (1000, 600));
    assert!(colours(&png) > 20);
    for case in ["speed=50,track.class=5", "speed=60,track.class=6"] {
        assert!(dir.join(case).join("mid1_acc_epsd.png").is_file(), "{case}");
    }
    vbi(&["plot", "--format", "svg"], out);
    let s = std::fs::read_to_string(dir.join("sweep_mid1_acc.svg")).unwrap();
    // x = the first swept key with its unit, one line per value of the
    // other, named in the title; markers on the lines.
    assert!(
        s.contains("speed (m/s)") && s.contains("per track.class"),
        "labels"
    );
    let texts: Vec<&str> = s.lines().map(str::trim).collect();
    assert!(texts.contains(&"5") && texts.contains(&"6"), "line labels");
    assert!(texts.contains(&"envelope"), "the envelope of the lines");
    assert!(s.contains("<circle"), "markers");
}

/// One folder with a spectral sweep, a deterministic HSLM sweep and a
/// measured-profile study: `plot`, `report` and `summary` handle each kind;
/// the filters choose studies and cases; `summary` equals the maxima of the
/// files it reads.
#[test]
fn every_study_kind_is_plotted_reported_and_summarised() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path();
    for s in ["small-sweep.yaml", "hslm-sweep.yaml", "profile-run.yaml"] {
        run(s, out);
    }
    let printed = vbi(&["plot", "--format", "png,svg"], out);
    let hslm = out.join("hslm-sweep/plots");
    for case in ["speed=40", "speed=88", "speed=120"] {
        for o in ["mid_disp", "mid_acc"] {
            let png = std::fs::read(hslm.join(case).join(format!("{o}_history.png"))).unwrap();
            assert_eq!(png_size(&png), (1000, 600));
            assert!(colours(&png) > 20, "{case}/{o} looks blank");
        }
    }
    // The HSLM sweep with the EN 1990 limits, in display units.
    let s = std::fs::read_to_string(hslm.join("sweep_mid_acc.svg")).unwrap();
    assert!(s.contains("3.5 m/s²") && s.contains("5 m/s² direct fastening"));
    let s = std::fs::read_to_string(hslm.join("sweep_mid_disp.svg")).unwrap();
    assert!(
        s.contains("(mm)") && !s.contains("3.5 m/s²"),
        "no limits on a deflection"
    );
    let s = std::fs::read_to_string(hslm.join("speed=88/mid_disp_history.svg")).unwrap();
    assert!(
        s.contains("max |value| =") && s.contains("mm at t ="),
        "peak marked"
    );
    assert!(
        !s.contains("e-16") && !s.contains("e-17"),
        "a zero tick printed as rounding noise"
    );
    let profile = out.join("profile-run/plots/base");
    assert!(std::fs::read_dir(&profile).unwrap().count() > 0);
    assert!(
        printed
            .lines()
            .any(|l| l.ends_with("small-sweep/plots/sweep_mid1_acc.png"))
    );

    // Filters: one study, one case (ids hold commas: --case repeats).
    let before = std::fs::metadata(out.join("hslm-sweep/plots/speed=40/mid_acc_history.png"))
        .unwrap()
        .modified()
        .unwrap();
    let printed = vbi(
        &[
            "plot",
            "--study",
            "small-sweep",
            "--case",
            "speed=50,track.class=5",
            "--case",
            "speed=60,track.class=6",
        ],
        out,
    );
    let files: Vec<&str> = printed.lines().collect();
    assert!(
        files.iter().all(|f| f.contains("/small-sweep/plots/")),
        "{printed}"
    );
    assert!(files.iter().any(|f| f.contains("speed=60,track.class=6/")));
    assert!(!files.iter().any(|f| f.contains("speed=50,track.class=6/")));
    let after = std::fs::metadata(out.join("hslm-sweep/plots/speed=40/mid_acc_history.png"))
        .unwrap()
        .modified()
        .unwrap();
    assert_eq!(before, after, "another study was redrawn");
    for (flag, value, says) in [
        (
            "--study",
            "nope",
            "it holds hslm-sweep, profile-run, small-sweep",
        ),
        ("--case", "speed=1", "no such case"),
    ] {
        let o = Command::cargo_bin("vbi-study")
            .unwrap()
            .args(["plot", flag, value])
            .arg(out)
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(2), "{flag}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(says), "{err}");
    }

    // The report: every kind, a table of contents, the summary, the peaks.
    vbi(&["report"], out);
    let html = std::fs::read_to_string(out.join("hslm-sweep/report.html")).unwrap();
    assert!(html.contains("<nav><h2>Contents</h2>") && html.contains("href=\"#summary\""));
    assert!(html.contains("<h3>Peaks</h3>") && html.contains("HSLM A1"));
    // A sweep of 24 cases inlines only the governing cases' figures.
    let imgs = html.matches("data:image/png;base64,").count();
    assert!((2..=2 * 2 + 2).contains(&imgs), "{imgs} images");
    assert!(html.contains("vbi-study plot DIR --study hslm-sweep --case"));
    let html = std::fs::read_to_string(out.join("small-sweep/report.html")).unwrap();
    assert!(html.contains("id=summary") && html.contains("<td class=l>m/s²</td>"));

    // summary: CSV in SI equals the maxima of the files.
    let csv = vbi(
        &[
            "summary",
            "--format",
            "csv",
            "--study",
            "small-sweep,hslm-sweep",
        ],
        out,
    );
    let moments = vbi_study::store::parquet::read(
        &out.join("small-sweep/speed=60,track.class=6/moments.parquet"),
    )
    .unwrap();
    let rows: Vec<usize> = (0..moments.strings["output"].len())
        .filter(|&i| moments.strings["output"][i] == "mid1_acc")
        .collect();
    let f = |c: &str| {
        rows.iter()
            .map(|&i| moments.floats[c][i])
            .collect::<Vec<f64>>()
    };
    let (up, lo, sd) = (f("upper"), f("lower"), f("sd"));
    let peak = up
        .iter()
        .zip(&lo)
        .map(|(u, l)| u.max(-l))
        .fold(f64::MIN, f64::max);
    let peak_sd = sd.iter().copied().fold(f64::MIN, f64::max);
    let line = csv
        .lines()
        .find(|l| l.starts_with("\"speed=60,track.class=6\",60,6,mid1_acc,m/s^2,"))
        .unwrap_or_else(|| panic!("{csv}"));
    let cells: Vec<f64> = line
        .rsplit(',')
        .take(7)
        .map(|c| c.parse().unwrap())
        .collect();
    // cells reversed: t_peak_mean, peak_mean, t_peak_sd, peak_sd, t_peak, peak, κ.
    assert_eq!(cells[5], peak);
    assert_eq!(cells[3], peak_sd);
    assert_eq!(cells[6], 3.0);
    let peaks =
        vbi_study::store::parquet::read(&out.join("hslm-sweep/speed=88/peaks.parquet")).unwrap();
    let i = (0..2)
        .find(|&i| peaks.strings["output"][i] == "mid_acc")
        .unwrap();
    let line = csv
        .lines()
        .find(|l| l.starts_with("speed=88,88,mid_acc,"))
        .unwrap_or_else(|| panic!("{csv}"));
    let cells: Vec<&str> = line.split(',').collect();
    assert_eq!(cells[5].parse::<f64>().unwrap(), peaks.floats["max_abs"][i]);
    assert_eq!(
        cells[6].parse::<f64>().unwrap(),
        peaks.floats["t_at_max"][i]
    );
    assert!(out.join("hslm-sweep/summary.parquet").is_file());
    let table = vbi(&["summary", "--study", "hslm-sweep"], out);
    assert!(table.contains("m/s²") && table.contains("mm"), "{table}");
    let md = vbi(
        &["summary", "--format", "markdown", "--study", "profile-run"],
        out,
    );
    assert!(
        md.contains("### profile-run") && md.contains("max \\|x\\|"),
        "{md}"
    );
}

#[test]
fn plot_and_report_refuse_a_folder_without_results() {
    let tmp = tempfile::tempdir().unwrap();
    for cmd in ["plot", "report"] {
        let o = Command::cargo_bin("vbi-study")
            .unwrap()
            .arg(cmd)
            .arg(tmp.path())
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(2), "{cmd}");
        assert!(String::from_utf8_lossy(&o.stderr).contains("holds no study results"));
    }
}
