//! The Python dashboard example (`examples/dashboard/`) on a folder holding
//! a spectral and a deterministic study: a venv under `target/` (kept
//! between runs) with the pinned polars, matplotlib and pyarrow from PyPI,
//! the script run headless, and its figures checked to be PNGs of one per
//! output plus the checks table; pyarrow sees the units as schema and field
//! metadata. Skipped, with the reason printed, only when the packages
//! cannot be installed.

use assert_cmd::Command;
use std::path::{Path, PathBuf};
use std::process::Command as Process;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The venv's python with the pinned requirements, or why there is none.
fn venv() -> Result<PathBuf, String> {
    let dir = root().join("target/dashboard-venv");
    let python = dir.join("bin/python");
    let req = root().join("examples/dashboard/requirements.txt");
    let stamp = dir.join("requirements.installed");
    let wanted = std::fs::read_to_string(&req).map_err(|e| e.to_string())?;
    if python.is_file() && std::fs::read_to_string(&stamp).ok().as_deref() == Some(&wanted) {
        return Ok(python);
    }
    let ok = Process::new("python3")
        .args(["-m", "venv", "--clear"])
        .arg(&dir)
        .status()
        .map_err(|e| format!("python3 not found ({e})"))?;
    if !ok.success() {
        return Err("python3 -m venv failed".into());
    }
    let pip = Process::new(&python)
        .args([
            "-m",
            "pip",
            "install",
            "--quiet",
            "--disable-pip-version-check",
            "-r",
        ])
        .arg(&req)
        .output()
        .map_err(|e| e.to_string())?;
    if !pip.status.success() {
        return Err(format!(
            "pip could not install {}: {}",
            req.display(),
            String::from_utf8_lossy(&pip.stderr).trim()
        ));
    }
    std::fs::write(&stamp, wanted).map_err(|e| e.to_string())?;
    Ok(python)
}

fn is_png(path: &Path) -> bool {
    std::fs::read(path).is_ok_and(|b| b.len() > 1000 && b.starts_with(b"\x89PNG\r\n\x1a\n"))
}

#[test]
fn dashboard_draws_its_figures_from_the_parquet_files() {
    let python = match venv() {
        Ok(p) => p,
        Err(why) => {
            println!("SKIPPED dashboard test: {why}");
            return;
        }
    };
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let o = Command::cargo_bin("vbi-study")
        .unwrap()
        .args(["run", "--quiet", "--out"])
        .arg(&out)
        .arg(root().join("tests/data/checks-small.yaml"))
        .arg(root().join("tests/data/hslm-sweep.yaml"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));

    // Units as pyarrow users see them.
    let check = r#"
import json, sys
import pyarrow.parquet as pq
m = pq.read_schema(sys.argv[1] + "/checks-small/base/moments.parquet")
units = json.loads(m.metadata[b"units"])
assert units["mid1_acc"] == "m/s^2" and units["contact1"] == "N", units
assert m.field("t").metadata[b"unit"] == b"s"
assert m.field("mean").metadata[b"unit"] == b"per output"
e = pq.read_table(sys.argv[1] + "/checks-small/base/epsd.parquet").schema
assert e.field("f_hz").metadata[b"unit"] == b"Hz" and b"units" in e.metadata
h = pq.read_schema(sys.argv[1] + "/hslm-sweep/speed=88/peaks.parquet")
assert json.loads(h.metadata[b"units"])["mid_acc"] == "m/s^2"
assert h.field("t_at_max").metadata[b"unit"] == b"s"
print("units ok")
"#;
    let o = Process::new(&python)
        .arg("-c")
        .arg(check)
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        o.status.success() && String::from_utf8_lossy(&o.stdout).contains("units ok"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let figs = tmp.path().join("figs");
    let o = Process::new(&python)
        .arg(root().join("examples/dashboard/dashboard.py"))
        .arg(&out)
        .arg(&figs)
        .env("MPLBACKEND", "Agg")
        .env("MPLCONFIGDIR", tmp.path().join("mpl"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let printed = String::from_utf8_lossy(&o.stdout);
    let case = figs.join("checks-small/base");
    for name in [
        "body_disp",
        "body_acc",
        "mid1_disp",
        "mid1_acc",
        "contact1",
        "checks",
    ] {
        let p = case.join(format!("{name}.png"));
        assert!(is_png(&p), "{} missing or not a PNG", p.display());
        assert!(printed.contains(&p.display().to_string()));
    }
    // The deterministic study: one time history per output and case.
    for case in ["speed=40", "speed=88", "speed=120"] {
        for name in ["mid_disp", "mid_acc"] {
            let p = figs
                .join("hslm-sweep")
                .join(case)
                .join(format!("{name}.png"));
            assert!(is_png(&p), "{} missing or not a PNG", p.display());
        }
    }
    assert_eq!(printed.lines().count(), 6 + 24 * 2, "{printed}");
}
