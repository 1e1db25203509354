//! The tool as a product: the README's promises (its first lines, its
//! length, its minimal study valid and quiet, its links), the reference in
//! `docs/` covering every study key of the schema, shell completions and
//! the manual page, and the warning for a window shorter than the crossing.

use assert_cmd::Command;
use std::collections::BTreeSet;
use std::path::PathBuf;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn read(rel: &str) -> String {
    std::fs::read_to_string(root().join(rel)).unwrap_or_else(|e| panic!("{rel}: {e}"))
}

fn bin() -> Command {
    Command::cargo_bin("vbi-study").unwrap()
}

#[test]
fn the_readme_starts_with_the_two_commands_and_stays_short() {
    let readme = read("README.md");
    let first: Vec<&str> = readme.lines().take(6).collect();
    assert_eq!(first[0], "# vbi-study");
    assert!(first[3].starts_with("cargo run --release -- run studies/paper-three-span.yaml"));
    assert!(first[4].starts_with("cargo test --release "));
    assert!(
        read(".ci/run")
            .lines()
            .any(|l| l.trim() == "cargo test --release"),
        "CI runs the README's test command"
    );
    let n = readme.lines().count();
    assert!(n <= 300, "README has {n} lines");
}

#[test]
fn the_readmes_minimal_study_is_valid_and_quiet() {
    let readme = read("README.md");
    let section = readme
        .split("## A minimal study")
        .nth(1)
        .expect("a minimal-study section");
    let yaml = section
        .split("```yaml\n")
        .nth(1)
        .and_then(|s| s.split("\n```").next())
        .expect("a yaml block");
    let tmp = tempfile::tempdir().unwrap();
    let path = tmp.path().join("my-bridge.yaml");
    std::fs::write(
        &path,
        yaml.replace("$schema=schemas/", "$schema=../schemas/"),
    )
    .unwrap();
    let o = bin().arg("validate").arg(&path).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(!err.contains("warning"), "{err}");
    assert!(String::from_utf8_lossy(&o.stdout).contains("0 warnings"));
}

/// Every property name of a JSON Schema (any depth).
fn property_names(v: &serde_json::Value, out: &mut BTreeSet<String>) {
    match v {
        serde_json::Value::Object(m) => {
            if let Some(serde_json::Value::Object(p)) = m.get("properties") {
                out.extend(p.keys().cloned());
            }
            m.values().for_each(|x| property_names(x, out));
        }
        serde_json::Value::Array(a) => a.iter().for_each(|x| property_names(x, out)),
        _ => {}
    }
}

#[test]
fn the_study_format_reference_names_every_key_of_the_schema() {
    let schema: serde_json::Value =
        serde_json::from_str(&read("schemas/study.schema.json")).unwrap();
    let mut keys = BTreeSet::new();
    property_names(&schema, &mut keys);
    assert!(keys.len() > 50, "{keys:?}");
    let doc = read("docs/study-format.md");
    let missing: Vec<&String> = keys
        .iter()
        .filter(|k| !doc.contains(&format!("`{k}`")))
        .collect();
    assert!(missing.is_empty(), "docs/study-format.md lacks {missing:?}");
}

#[test]
fn the_docs_link_only_within_the_repository() {
    let mut files = vec![root().join("README.md")];
    for e in std::fs::read_dir(root().join("docs")).unwrap() {
        files.push(e.unwrap().path());
    }
    for f in files {
        let text = std::fs::read_to_string(&f).unwrap();
        assert!(
            !text.contains("../shared"),
            "{} points outside",
            f.display()
        );
        // Relative Markdown links resolve.
        for link in text.split("](").skip(1) {
            let target = link.split([')', '#']).next().unwrap_or_default();
            if target.is_empty() || target.contains("://") {
                continue;
            }
            let p = f.parent().unwrap().join(target);
            assert!(p.exists(), "{}: broken link {target}", f.display());
        }
    }
}

#[test]
fn completions_and_the_manual_page() {
    for (shell, marker) in [
        ("bash", "complete"),
        ("zsh", "#compdef"),
        ("fish", "complete -c vbi-study"),
    ] {
        let o = bin().args(["completions", shell]).output().unwrap();
        assert!(o.status.success(), "{shell}");
        let s = String::from_utf8_lossy(&o.stdout);
        assert!(s.contains(marker), "{shell}");
        for cmd in ["run", "summary", "plot", "vehicles"] {
            assert!(s.contains(cmd), "{shell} completes {cmd}");
        }
    }
    let o = bin().arg("man").output().unwrap();
    assert!(o.status.success());
    let s = String::from_utf8_lossy(&o.stdout);
    assert!(
        s.contains(".TH vbi-study 1") && s.contains("summary"),
        "{s}"
    );
    let o = bin().args(["completions", "tcsh"]).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
}

/// The issue's example: HSLM A8 at 61.75 m/s on a 30 m span with a 4 s
/// window; the last axle leaves at (30 + 385.4) / 61.75 s.
#[test]
fn a_window_shorter_than_the_crossing_is_warned_about_before_any_work() {
    let tmp = tempfile::tempdir().unwrap();
    let study = read("tests/data/hslm-sweep.yaml")
        .replace("moving_forces: {hslm: A1}", "moving_forces: {hslm: A8}")
        .replace("speed: 60.0", "speed: 61.75")
        .replace("end: 11.0", "end: 4.0")
        .replace("$schema=../../schemas/", "$schema=../schemas/");
    let study: String = study.split("\nsweep:").next().unwrap().to_string();
    let path = tmp.path().join("short.yaml");
    std::fs::write(&path, study).unwrap();
    let o = bin().arg("validate").arg(&path).output().unwrap();
    assert!(o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    let axles = vbi_study::model::hslm::HslmTrain::by_name("A8")
        .unwrap()
        .axle_offsets();
    let leaves = (30.0 + axles.iter().copied().fold(0.0, f64::max)) / 61.75;
    let t = vbi_study::study::format_number(vbi_study::study::number::round_sig(leaves));
    assert!(
        err.contains("time.end = 4 s") && err.contains(&format!("leaves the bridge at t = {t} s")),
        "{err}"
    );
}

/// A range expands to the same cases, with the same ids, as its list.
#[test]
fn a_sweep_range_gives_the_cases_of_its_list() {
    let tmp = tempfile::tempdir().unwrap();
    let base =
        read("tests/data/hslm-sweep.yaml").replace("$schema=../../schemas/", "$schema=../schemas/");
    let head = base.split("\nsweep:").next().unwrap();
    let plan = |name: &str, sweep: &str| {
        let path = tmp.path().join(format!("{name}.yaml"));
        std::fs::write(&path, format!("{head}\nsweep:\n  speed: {sweep}\n")).unwrap();
        let o = bin().arg("plan").arg(&path).output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let text = String::from_utf8_lossy(&o.stdout).into_owned();
        text.lines()
            .filter(|l| l.trim_start().starts_with("case "))
            .map(|l| l.split(':').next().unwrap().trim().to_string())
            .collect::<Vec<_>>()
    };
    let list = plan("list", "[40, 40.1, 40.2, 40.3, 40.4, 40.5]");
    assert_eq!(list.len(), 6);
    assert_eq!(plan("step", "{from: 40, to: 40.5, step: 0.1}"), list);
    assert_eq!(plan("count", "{from: 40, to: 40.5, count: 6}"), list);
    assert!(list.contains(&"case speed=40.3".to_string()), "{list:?}");
    // An integer key takes a range's whole numbers.
    let path = tmp.path().join("modes.yaml");
    std::fs::write(
        &path,
        format!("{head}\nsweep:\n  bridge.modes_per_span: {{from: 2, to: 3, step: 1}}\n"),
    )
    .unwrap();
    let o = bin().arg("validate").arg(&path).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

/// The README's command table lists every command the program has.
#[test]
fn the_readme_lists_every_command() {
    use clap::CommandFactory;
    let readme = read("README.md");
    let cmd = vbi_study::cli::Cli::command();
    for sub in cmd.get_subcommands() {
        let name = sub.get_name();
        if name == "help" {
            continue;
        }
        assert!(
            readme.contains(&format!("| `vbi-study {name}")),
            "README's command table lacks `{name}`"
        );
    }
}

/// `clean` removes the records of cases no longer in the study, keeps the
/// ones in use and any written after the last results, and a re-run then
/// computes nothing and writes the same bytes.
#[test]
fn clean_removes_only_the_records_no_study_uses() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let full =
        read("tests/data/hslm-sweep.yaml").replace("$schema=../../schemas/", "$schema=../schemas/");
    let path = tmp.path().join("hslm.yaml");
    let run = |text: &str| {
        std::fs::write(&path, text).unwrap();
        let o = bin()
            .args(["run", "--quiet", "--out"])
            .arg(&out)
            .arg(&path)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    };
    run(&full);
    let head = full.split("\nsweep:").next().unwrap();
    run(&format!("{head}\nsweep:\n  speed: [40, 88, 120]\n"));
    let jobs = out.join(".vbi/jobs");
    let count = |ext: &str| {
        std::fs::read_dir(&jobs)
            .unwrap()
            .filter(|e| {
                e.as_ref()
                    .unwrap()
                    .path()
                    .extension()
                    .is_some_and(|x| x == ext)
            })
            .count()
    };
    assert_eq!(count("json"), 24);
    // A record from after the last results (a shard not merged yet) stays.
    let rec = std::fs::read_dir(&jobs)
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| p.extension().is_some_and(|x| x == "json"))
        .unwrap();
    let mut r: serde_json::Value = serde_json::from_slice(&std::fs::read(&rec).unwrap()).unwrap();
    r["key"] = "f".repeat(64).into();
    r["finished_at"] = "2999-01-01T00:00:00.000Z".into();
    std::fs::write(jobs.join(format!("{}.json", "f".repeat(64))), r.to_string()).unwrap();
    let status = bin().arg("status").arg(&out).output().unwrap();
    assert!(String::from_utf8_lossy(&status.stdout).contains("25 finished job(s) on record ("));

    let clean = |extra: &[&str]| {
        let o = bin().arg("clean").args(extra).arg(&out).output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8_lossy(&o.stdout).into_owned()
    };
    let dry = clean(&["--dry-run"]);
    assert!(
        dry.starts_with("would remove 21 job record(s)") && dry.contains("kept 3 in use"),
        "{dry}"
    );
    assert!(dry.contains("and 1 newer than the last results"), "{dry}");
    assert_eq!(count("json"), 25);
    let bytes = |p: &std::path::Path| std::fs::read(p).unwrap();
    let before = bytes(&out.join("hslm-sweep/speed=88/history.parquet"));
    let done = clean(&[]);
    assert!(done.starts_with("removed 21 job record(s)"), "{done}");
    assert_eq!(count("json"), 4);
    assert_eq!(count("bin"), 3);
    // Nothing to recompute, the same bytes.
    std::fs::remove_file(jobs.join(format!("{}.json", "f".repeat(64)))).unwrap();
    let o = bin()
        .args(["run", "--out"])
        .arg(&out)
        .arg(&path)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        o.status.success() && err.contains("(0 run, 3 already done)"),
        "{err}"
    );
    assert_eq!(
        bytes(&out.join("hslm-sweep/speed=88/history.parquet")),
        before
    );
    // A folder without results is refused.
    let empty = tmp.path().join("empty");
    std::fs::create_dir_all(empty.join(".vbi/jobs")).unwrap();
    let o = bin().arg("clean").arg(&empty).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
}
