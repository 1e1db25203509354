//! Faults: a full disk (a 4 MiB tmpfs) stops a run with the I/O exit code
//! and a clear message, leaves no partial or temporary file in a dataset
//! folder, and leaves the complete results of an earlier study untouched.
//! Needs root for `mount` (CI and the developers' machines run as root).

use assert_cmd::Command;
use std::path::{Path, PathBuf};

fn data(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

struct Tmpfs(PathBuf);

impl Tmpfs {
    fn mount(dir: &Path, size: &str) -> Self {
        std::fs::create_dir_all(dir).unwrap();
        let ok = std::process::Command::new("mount")
            .args(["-t", "tmpfs", "-o", &format!("size={size}"), "tmpfs"])
            .arg(dir)
            .status()
            .unwrap();
        assert!(
            ok.success(),
            "this test mounts a tmpfs and needs root (CAP_SYS_ADMIN)"
        );
        Tmpfs(dir.to_path_buf())
    }
}

impl Drop for Tmpfs {
    fn drop(&mut self) {
        let _ = std::process::Command::new("umount").arg(&self.0).status();
    }
}

fn sha(p: &Path) -> String {
    vbi_study::store::sha256_hex(&std::fs::read(p).unwrap())
}

#[test]
fn a_full_disk_fails_cleanly_and_keeps_earlier_results() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("small-disk");
    let _fs = Tmpfs::mount(&out, "4m");
    let run = |study: &str| {
        Command::cargo_bin("vbi-study")
            .unwrap()
            .args(["run", "--quiet", "--out"])
            .arg(&out)
            .arg(data(study))
            .output()
            .unwrap()
    };
    let first = run("mc-small.yaml");
    assert!(
        first.status.success(),
        "{}",
        String::from_utf8_lossy(&first.stderr)
    );
    let manifest: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("mc-small/manifest.json")).unwrap())
            .unwrap();

    let second = run("small-sweep.yaml");
    let err = String::from_utf8_lossy(&second.stderr);
    assert_eq!(second.status.code(), Some(4), "{err}");
    assert!(err.contains("No space left on device"), "{err}");
    assert!(!err.contains("panicked"), "{err}");

    // The earlier study is untouched.
    for f in manifest["cases"][0]["files"].as_array().unwrap() {
        let p = out.join("mc-small").join(f["path"].as_str().unwrap());
        assert_eq!(
            sha(&p),
            f["sha256"].as_str().unwrap(),
            "{} changed",
            p.display()
        );
    }
    // Whatever the failed run left in its dataset folders is complete.
    let study = out.join("small-sweep");
    if study.exists() {
        for case in std::fs::read_dir(&study).unwrap() {
            let case = case.unwrap().path();
            if !case.is_dir() {
                continue;
            }
            for f in std::fs::read_dir(&case).unwrap() {
                let f = f.unwrap().path();
                assert_eq!(
                    f.extension().and_then(|e| e.to_str()),
                    Some("parquet"),
                    "stray file {}",
                    f.display()
                );
                vbi_study::store::parquet::read(&f).expect("a complete Parquet file");
            }
        }
    }
    assert_eq!(
        std::fs::read_dir(out.join(".vbi/staging")).unwrap().count(),
        0,
        "no temporary file is left behind"
    );
}

fn run_study(study: &str) -> std::process::Output {
    let tmp = tempfile::tempdir().unwrap();
    Command::cargo_bin("vbi-study")
        .unwrap()
        .args(["run", "--quiet", "--out"])
        .arg(tmp.path().join("out"))
        .arg(data(study))
        .output()
        .unwrap()
}

/// A non-finite number stops the job with the solver exit code, naming the
/// case, the output, the time and the frequency, and the fix.
#[test]
fn a_non_finite_result_is_a_solver_error_naming_where() {
    let o = run_study("unstable.yaml");
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(3), "{err}");
    assert!(err.contains("case base: the FRF of output `"), "{err}");
    assert!(
        err.contains("is not finite at t = ") && err.contains(" Hz"),
        "{err}"
    );
    assert!(err.contains("solver.substeps"), "{err}");
    assert!(
        err.contains("warning: solver.substeps = 1"),
        "warned before the work: {err}"
    );
}

/// With `solver.strict`, a diverging perturbation series is an error (exit
/// 3); the figures are in the warning.
#[test]
fn a_diverging_series_is_an_error_in_strict_mode() {
    let o = run_study("strict-perturbation.yaml");
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(3), "{err}");
    assert!(err.contains("does not converge in"), "{err}");
    assert!(err.contains("diverges and `solver.strict` is set"), "{err}");
}

/// Without `solver.strict` the same series is a warning, and the manifest
/// and the report give its figures with the spacing of the output times
/// their maxima are taken over (every fourth output step).
#[test]
fn a_diverging_series_is_a_warning_and_the_manifest_says_how_it_was_measured() {
    let tmp = tempfile::tempdir().unwrap();
    let study = std::fs::read_to_string(data("strict-perturbation.yaml"))
        .unwrap()
        .replace("strict: true", "strict: false");
    let path = tmp.path().join("lenient.yaml");
    std::fs::write(&path, study).unwrap();
    let out = tmp.path().join("out");
    let o = Command::cargo_bin("vbi-study")
        .unwrap()
        .args(["run", "--quiet", "--out"])
        .arg(&out)
        .arg(&path)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "{err}");
    assert!(err.contains("does not converge in"), "{err}");
    let manifest: serde_json::Value = serde_json::from_slice(
        &std::fs::read(out.join("strict-perturbation/manifest.json")).unwrap(),
    )
    .unwrap();
    let solver = &manifest["cases"][0]["solver"];
    let every = solver["convergence_every_s"].as_f64().unwrap();
    assert!((every - 4.0 * 0.002).abs() < 1e-15, "{solver}");
    let bands = solver["convergence"].as_array().unwrap();
    assert_eq!(
        bands.len(),
        5 * 3,
        "5 outputs, 3 decades of 0.6-30 Hz: {solver}"
    );
    assert!(bands.iter().any(|b| b["diverging"] == true), "{solver}");
    assert!(
        bands
            .iter()
            .all(|b| b["ratios"].as_array().unwrap().len() == 2),
        "{solver}"
    );
    let o = Command::cargo_bin("vbi-study")
        .unwrap()
        .arg("report")
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let html = std::fs::read_to_string(out.join("strict-perturbation/report.html")).unwrap();
    assert!(
        html.contains("maxima over the output times 0.008 s apart"),
        "the report names the figures' spacing"
    );
}

/// Output into a closed pipe ends the program quietly (no panic, no
/// backtrace), as `ls | head` does (issue #30, item 7). The pipe is made
/// one page small, so the program is still writing when it closes.
#[test]
fn a_closed_pipe_ends_output_quietly() {
    use std::io::{BufRead, BufReader};
    use std::os::fd::{FromRawFd, OwnedFd};
    use std::process::{Command as Process, Stdio};
    let bin = assert_cmd::cargo::cargo_bin("vbi-study");
    for args in [vec!["schema"], vec!["completions", "bash"]] {
        let mut fds = [0; 2];
        // SAFETY: a fresh pipe whose two descriptors we own from here on.
        let (read, write) = unsafe {
            // Close-on-exec, or the child would hold the read end open itself.
            assert_eq!(libc::pipe2(fds.as_mut_ptr(), libc::O_CLOEXEC), 0);
            libc::fcntl(fds[1], libc::F_SETPIPE_SZ, 4096);
            (OwnedFd::from_raw_fd(fds[0]), OwnedFd::from_raw_fd(fds[1]))
        };
        let child = {
            let mut cmd = Process::new(&bin);
            cmd.args(&args)
                .stdout(Stdio::from(write))
                .stderr(Stdio::piped());
            cmd.spawn().unwrap()
        };
        let mut first = String::new();
        BufReader::new(std::fs::File::from(read))
            .read_line(&mut first)
            .unwrap();
        // The reader is dropped here: the pipe closes with output pending.
        let out = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!first.is_empty(), "{args:?}");
        assert!(
            !err.contains("panicked") && !err.contains("Broken pipe"),
            "{args:?}: {err}"
        );
        assert_ne!(out.status.code(), Some(101), "{args:?}");
    }
}

/// `--jobs` is bounded, and `--out` naming a file is bad input (exit 2),
/// before any work (issue #30, items 6 and 11).
#[test]
fn absurd_jobs_and_an_out_that_is_a_file_are_bad_input() {
    let tmp = tempfile::tempdir().unwrap();
    let study = data("mc-small.yaml");
    let o = assert_cmd::Command::cargo_bin("vbi-study")
        .unwrap()
        .args(["run", "--jobs", "100000", "--out"])
        .arg(tmp.path().join("out"))
        .arg(&study)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("at most 1024 worker threads"));
    assert!(!tmp.path().join("out").exists(), "nothing written");
    let file = tmp.path().join("a-file");
    std::fs::write(&file, "x").unwrap();
    for out in [file.as_path(), std::path::Path::new("/dev/null")] {
        let o = assert_cmd::Command::cargo_bin("vbi-study")
            .unwrap()
            .args(["run", "--out"])
            .arg(out)
            .arg(&study)
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(2), "{}", out.display());
        assert!(String::from_utf8_lossy(&o.stderr).contains("not a folder"));
    }
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "x");
}
