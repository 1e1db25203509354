//! End-to-end runs of the binary on a CI-sized sweep: the files and their
//! contract (columns, types, metadata), values against the library, resume
//! after SIGKILL (byte-identical, no job finished twice), the lock, exit
//! codes, and the bad-input corpus through the CLI.

use arrow::array::{Array, DictionaryArray, Float64Array, StringArray};
use arrow::datatypes::{DataType, Int32Type};
use assert_cmd::Command;
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::time::Duration;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn small_study() -> PathBuf {
    root().join("tests/data/small-sweep.yaml")
}

fn bin() -> Command {
    Command::cargo_bin("vbi-study").unwrap()
}

fn run_ok(out: &Path, extra: &[&str]) -> String {
    let o = bin()
        .arg("run")
        .arg(small_study())
        .arg("--out")
        .arg(out)
        .args(extra)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(o.status.success(), "run failed: {err}");
    err
}

fn case_dirs(out: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(out.join("small-sweep"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_dir())
        .collect();
    v.sort();
    v
}

/// Every Parquet file of a run, by relative path.
fn parquet_bytes(out: &Path) -> HashMap<String, Vec<u8>> {
    let mut m = HashMap::new();
    for d in case_dirs(out) {
        for f in ["moments.parquet", "epsd.parquet"] {
            let p = d.join(f);
            let rel = p.strip_prefix(out).unwrap().display().to_string();
            m.insert(rel, std::fs::read(&p).unwrap());
        }
    }
    m
}

fn read_batch(path: &Path) -> (arrow::record_batch::RecordBatch, HashMap<String, String>) {
    let file = std::fs::File::open(path).unwrap();
    let builder = ParquetRecordBatchReaderBuilder::try_new(file).unwrap();
    let kv: HashMap<String, String> = builder
        .metadata()
        .file_metadata()
        .key_value_metadata()
        .unwrap()
        .iter()
        .map(|k| (k.key.clone(), k.value.clone().unwrap_or_default()))
        .collect();
    let batches: Vec<_> = builder.build().unwrap().map(|b| b.unwrap()).collect();
    let schema = batches[0].schema();
    (
        arrow::compute::concat_batches(&schema, &batches).unwrap(),
        kv,
    )
}

fn f64s(batch: &arrow::record_batch::RecordBatch, name: &str) -> Vec<f64> {
    let col = batch.column_by_name(name).unwrap();
    assert_eq!(col.data_type(), &DataType::Float64, "{name} is Float64");
    col.as_any()
        .downcast_ref::<Float64Array>()
        .unwrap()
        .values()
        .to_vec()
}

fn dict_strings(batch: &arrow::record_batch::RecordBatch, name: &str) -> Vec<String> {
    let col = batch.column_by_name(name).unwrap();
    assert_eq!(
        col.data_type(),
        &DataType::Dictionary(Box::new(DataType::Int32), Box::new(DataType::Utf8)),
        "{name} is dictionary-encoded"
    );
    let d = col
        .as_any()
        .downcast_ref::<DictionaryArray<Int32Type>>()
        .unwrap();
    let values = d.values().as_any().downcast_ref::<StringArray>().unwrap();
    d.keys()
        .values()
        .iter()
        .map(|&k| values.value(k as usize).to_string())
        .collect()
}

#[test]
fn run_writes_the_contract_files_with_the_library_values() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let log = run_ok(&out, &["--jobs", "2"]);
    assert!(log.contains("done: 1 study, 4 cases"), "{log}");
    let study = vbi_study::case::load(&small_study()).unwrap();
    let cases = vbi_study::case::expand(&study, 100).unwrap();
    assert_eq!(case_dirs(&out).len(), 4);
    for case in &cases {
        let dir = out.join("small-sweep").join(&case.id);
        let (m, kv) = read_batch(&dir.join("moments.parquet"));
        let names: Vec<String> = m
            .schema()
            .fields()
            .iter()
            .map(|f| f.name().clone())
            .collect();
        assert_eq!(
            names,
            [
                "case",
                "speed",
                "track.class",
                "output",
                "t",
                "mean",
                "sd",
                "lower",
                "upper",
                "sd_rate",
                "corr_rate",
                "bandwidth"
            ]
        );
        assert!(dict_strings(&m, "case").iter().all(|c| c == &case.id));
        let units: serde_json::Value = serde_json::from_str(&kv["units"]).unwrap();
        assert_eq!(units["body_acc"], "m/s^2");
        assert_eq!(units["contact1"], "N");

        // The library, directly: same resolution, same physics.
        let r = vbi_study::case::resolve(&case.doc);
        let obs = r.observables();
        let mean = vbi_study::solve::solve_mean(&r.system, &r.schedule, &obs);
        let spec = r.spectrum;
        let sd = vbi_study::analysis::spectral_sd(
            &r.system,
            &r.schedule,
            &r.freqs,
            &obs,
            r.method,
            |f| spec.temporal_per_hz(f, r.system.speed),
            vbi_study::plan::FRF_CHUNK,
        );
        let (t, mu, s, lo, up) = (
            f64s(&m, "t"),
            f64s(&m, "mean"),
            f64s(&m, "sd"),
            f64s(&m, "lower"),
            f64s(&m, "upper"),
        );
        let outputs = dict_strings(&m, "output");
        let times = r.schedule.grid.len();
        assert_eq!(t.len(), obs.len() * times);
        for i in 0..t.len() {
            let (o, n) = (i / times, i % times);
            assert_eq!(outputs[i], r.outputs[o].name);
            assert!((t[i] - r.schedule.grid.time(n)).abs() < 1e-12);
            assert_eq!(mu[i], mean.value(o, n));
            let want = sd.sd(o, n);
            assert!(
                (s[i] - want).abs() <= 1e-12 * want.abs().max(1e-300),
                "sd {} vs {want}",
                s[i]
            );
            assert!((lo[i] - (mu[i] - 3.0 * s[i])).abs() <= 1e-9 * s[i].max(mu[i].abs()));
            assert!((up[i] - (mu[i] + 3.0 * s[i])).abs() <= 1e-9 * s[i].max(mu[i].abs()));
        }

        let (e, ekv) = read_batch(&dir.join("epsd.parquet"));
        let names: Vec<String> = e
            .schema()
            .fields()
            .iter()
            .map(|f| f.name().clone())
            .collect();
        assert_eq!(
            names,
            [
                "case",
                "speed",
                "track.class",
                "output",
                "t",
                "f_hz",
                "epsd"
            ]
        );
        assert!(ekv["epsd_units"].contains("(m/s^2)^2/Hz"));
        assert_eq!(
            e.num_rows(),
            obs.len() * r.epsd_times().len() * r.freqs.len()
        );
        // σ² is the trapezoid integral of the EPSD over the grid.
        let (ef, ev, et) = (f64s(&e, "f_hz"), f64s(&e, "epsd"), f64s(&e, "t"));
        let nf = r.freqs.len();
        let k = 7; // an EPSD time
        let row0 = k * nf; // output 0
        let var: f64 = (0..nf).map(|j| r.freqs.weights[j] * ev[row0 + j]).sum();
        let n = r.epsd_times()[k];
        assert!((et[row0] - r.schedule.grid.time(n)).abs() < 1e-12);
        assert!((ef[row0 + 3] - r.freqs.hz[3]).abs() < 1e-12);
        assert!((var.sqrt() - sd.sd(0, n)).abs() < 1e-10 * sd.sd(0, n));
    }
    let manifest: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("small-sweep/manifest.json")).unwrap())
            .unwrap();
    assert_eq!(manifest["study"]["sha256"], study.sha256);
    assert_eq!(manifest["cases"].as_array().unwrap().len(), 4);
    assert_eq!(manifest["cases"][0]["files"][0]["rows"], 5 * 401);
    assert!(manifest["program"]["commit"].as_str().is_some());
}

#[test]
fn rerun_skips_finished_jobs_and_force_recomputes_them() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    run_ok(&out, &[]);
    let first = parquet_bytes(&out);
    let log = run_ok(&out, &[]);
    assert!(
        log.contains("(0 run, 16 already done)") || log.contains("(0 run, 28 already done)"),
        "{log}"
    );
    let log = run_ok(&out, &["--force"]);
    assert!(
        log.contains("already done") && log.contains(" 0 already done"),
        "{log}"
    );
    assert_eq!(
        parquet_bytes(&out),
        first,
        "recomputing gives the same bytes"
    );
    // A corrupted job result is detected and recomputed.
    let jobs = out.join(".vbi/jobs");
    let bin = std::fs::read_dir(&jobs)
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| p.extension().is_some_and(|x| x == "bin"))
        .unwrap();
    let bytes = std::fs::read(&bin).unwrap();
    std::fs::write(&bin, &bytes[..bytes.len() / 2]).unwrap();
    let status = bin_status(&out);
    assert!(status.contains("1 corrupt"), "{status}");
    let log = run_ok(&out, &[]);
    assert!(
        log.contains("recomputing") && log.contains("(1 run,"),
        "{log}"
    );
    assert_eq!(parquet_bytes(&out), first);
}

fn bin_status(out: &Path) -> String {
    let o = bin().arg("status").arg(out).output().unwrap();
    assert!(o.status.success());
    String::from_utf8_lossy(&o.stdout).into_owned()
}

#[test]
fn results_do_not_depend_on_the_thread_count() {
    let tmp = tempfile::tempdir().unwrap();
    let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
    run_ok(&a, &["--jobs", "1"]);
    run_ok(&b, &["--jobs", "2"]);
    assert_eq!(parquet_bytes(&a), parquet_bytes(&b));
}

/// SIGKILL at 10 points of a sweep's runs, then resume: the same bytes as an
/// uninterrupted run, and no job recorded as finished twice.
#[test]
fn resume_after_sigkill_is_byte_identical() {
    let tmp = tempfile::tempdir().unwrap();
    let reference = tmp.path().join("reference");
    let t0 = std::time::Instant::now();
    run_ok(&reference, &["--jobs", "1"]);
    let full = t0.elapsed().as_secs_f64();
    let expected = parquet_bytes(&reference);

    let out = tmp.path().join("killed");
    let exe = assert_cmd::cargo::cargo_bin("vbi-study");
    let records = |out: &Path| {
        std::fs::read_dir(out.join(".vbi/jobs"))
            .map(|d| {
                d.filter(|e| {
                    e.as_ref()
                        .unwrap()
                        .path()
                        .extension()
                        .is_some_and(|x| x == "json")
                })
                .count()
            })
            .unwrap_or(0)
    };
    let total = records(&reference);
    let mut kills = 0;
    // Ten kill points, each a pseudo-random fraction of the work still left.
    for frac in [0.05, 0.5, 0.2, 0.8, 0.35, 0.65, 0.1, 0.9, 0.45, 0.3] {
        let left = (total - records(&out).min(total)) as f64 / total as f64;
        let mut child = std::process::Command::new(&exe)
            .args(["run", "--quiet", "--jobs", "1"])
            .arg(small_study())
            .arg("--out")
            .arg(&out)
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap();
        std::thread::sleep(Duration::from_secs_f64(full * left * frac));
        if child.try_wait().unwrap().is_none() {
            child.kill().unwrap();
            kills += 1;
        }
        child.wait().unwrap();
    }
    assert!(
        kills >= 5,
        "the runs must actually be interrupted ({kills} of 10 kills landed)"
    );
    run_ok(&out, &[]);
    assert_eq!(
        parquet_bytes(&out),
        expected,
        "resumed results are byte-identical"
    );
    let events = std::fs::read_to_string(out.join(".vbi/events.jsonl")).unwrap();
    let mut finished: HashMap<String, usize> = HashMap::new();
    for line in events.lines() {
        // A line cut by SIGKILL mid-write is not an event.
        if let Ok(v) = serde_json::from_str::<serde_json::Value>(line) {
            *finished
                .entry(v["key"].as_str().unwrap().to_string())
                .or_default() += 1;
        }
    }
    assert_eq!(records(&out), total, "every job has its record");
    assert!(
        finished.values().all(|&n| n == 1),
        "a job finished twice: {finished:?}"
    );
    // A kill between a record and its event line loses only the line.
    assert!(finished.len() <= total && finished.len() + kills >= total);
    let staging = out.join(".vbi/staging");
    assert_eq!(
        std::fs::read_dir(staging).unwrap().count(),
        0,
        "no temporary files left"
    );
}

#[test]
fn a_second_run_on_the_same_folder_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    std::fs::create_dir_all(out.join(".vbi")).unwrap();
    let lock = std::fs::OpenOptions::new()
        .create(true)
        .truncate(false)
        .write(true)
        .open(out.join(".vbi/lock"))
        .unwrap();
    lock.try_lock().unwrap();
    let o = bin()
        .arg("run")
        .arg(small_study())
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(5));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("another vbi-study run is using"), "{err}");
    drop(lock);
    run_ok(&out, &["--quiet"]);
}

#[test]
fn ctrl_c_stops_cleanly_with_the_resumable_exit_code() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let exe = assert_cmd::cargo::cargo_bin("vbi-study");
    let child = std::process::Command::new(&exe)
        .arg("run")
        .arg(small_study())
        .arg("--out")
        .arg(&out)
        .arg("--jobs")
        .arg("1")
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(150));
    std::process::Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    if o.status.code() == Some(0) {
        // The run was faster than the signal: nothing to check on this machine.
        assert!(err.contains("done:"), "{err}");
        return;
    }
    assert_eq!(o.status.code(), Some(130), "{err}");
    assert!(
        err.contains("Run the same command again to resume"),
        "{err}"
    );
    run_ok(&out, &[]);
}

#[test]
fn bad_studies_fail_cleanly_through_the_cli() {
    let dir = root().join("tests/bad_studies");
    let expected = std::fs::read_to_string(dir.join("expected.txt")).unwrap();
    let mut n = 0;
    for line in expected
        .lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
    {
        let mut parts = line.split('\t');
        let (file, fragment) = (parts.next().unwrap(), parts.next().unwrap());
        let tmp = tempfile::tempdir().unwrap();
        let out = tmp.path().join("out");
        for cmd in ["validate", "run"] {
            let o = bin()
                .arg(cmd)
                .arg(dir.join(file))
                .arg("--out")
                .arg(&out)
                .output()
                .unwrap();
            let err = String::from_utf8_lossy(&o.stderr);
            assert_eq!(o.status.code(), Some(2), "{cmd} {file}: {err}");
            assert!(
                err.contains(file),
                "{cmd} {file}: the message names the file: {err}"
            );
            assert!(
                err.contains(fragment),
                "{cmd} {file}: expected `{fragment}` in: {err}"
            );
            assert!(!err.contains("panicked"), "{cmd} {file}: {err}");
            assert!(!out.exists(), "{cmd} {file}: no output folder is created");
        }
        n += 1;
    }
    assert!(n >= 20, "corpus of {n} files");
}

#[test]
fn schema_command_prints_the_committed_schema() {
    let o = bin().arg("schema").output().unwrap();
    assert!(o.status.success());
    let committed = std::fs::read_to_string(root().join("schemas/study.schema.json")).unwrap();
    assert_eq!(String::from_utf8_lossy(&o.stdout).trim(), committed.trim());
    for s in std::fs::read_dir(root().join("studies")).unwrap() {
        let text = std::fs::read_to_string(s.unwrap().path()).unwrap();
        assert!(text.starts_with("# yaml-language-server: $schema=../schemas/study.schema.json"));
    }
}

#[test]
fn plan_shows_shared_and_pending_jobs_and_why() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let plan = |out: &Path| {
        let o = bin()
            .arg("plan")
            .arg(small_study())
            .arg("--out")
            .arg(out)
            .output()
            .unwrap();
        assert!(o.status.success());
        String::from_utf8_lossy(&o.stdout).into_owned()
    };
    let p = plan(&out);
    assert!(
        p.contains("not run yet") && p.contains("shared with case speed=50,track.class=5"),
        "{p}"
    );
    run_ok(&out, &["--quiet"]);
    assert!(plan(&out).contains(" 0 to run"));
    // Change the speed of the study: the plan says what changed.
    let text = std::fs::read_to_string(small_study())
        .unwrap()
        .replace("speed: [50.0, 60.0]", "speed: [50.0, 65.0]");
    let changed = tmp.path().join("small-sweep.yaml");
    std::fs::write(&changed, text).unwrap();
    let o = bin()
        .arg("plan")
        .arg(&changed)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    let p = String::from_utf8_lossy(&o.stdout);
    assert!(p.contains("changed since the last run: speed"), "{p}");
}
