//! File-based tests of the loading step: the shipped studies load and
//! expand, and every file of the bad-study corpus fails with a message that
//! names the file, the key path and the line — whether the format's rules or
//! the model's ([`super::check`]) catch it.
//!
//! `tests/bad_studies/expected.txt` has one line per corpus file:
//! `<file>\t<fragment the message must contain>\t<line the message must name, or ->`.
//! Run with `SHOW_CORPUS=1 cargo test corpus -- --nocapture` to see every message.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use super::{expand, load};
use crate::study::{Method, StudyError};

/// What the caller passes unless the user confirms a huge sweep.
const MAX_CASES: usize = 10_000;

fn manifest_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// `load` then `expand`, as `vbi-study validate` does.
fn load_and_expand(path: &Path) -> Result<usize, StudyError> {
    let study = load(path)?;
    Ok(expand(&study, MAX_CASES)?.len())
}

/// One line of `expected.txt`.
struct Expectation {
    file: String,
    fragment: String,
    line: Option<u64>,
}

fn expectations(dir: &Path) -> Vec<Expectation> {
    let text = std::fs::read_to_string(dir.join("expected.txt")).unwrap_or_default();
    text.lines()
        .filter(|l| !l.trim().is_empty() && !l.starts_with('#'))
        .map(|l| {
            let mut cols = l.split('\t');
            let file = cols.next().unwrap_or_default().to_owned();
            let fragment = cols.next().unwrap_or_default().to_owned();
            let line = cols.next().and_then(|c| c.trim().parse().ok());
            Expectation {
                file,
                fragment,
                line,
            }
        })
        .collect()
}

fn yaml_files(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .map(|entries| {
            entries
                .filter_map(Result::ok)
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .filter(|n| n.ends_with(".yaml"))
                .collect()
        })
        .unwrap_or_default();
    names.sort();
    names
}

#[test]
fn corpus_of_bad_studies_fails_with_located_messages() {
    let dir = manifest_dir().join("tests/bad_studies");
    let expected = expectations(&dir);
    let mut listed: Vec<String> = expected.iter().map(|e| e.file.clone()).collect();
    listed.sort();
    assert_eq!(
        listed,
        yaml_files(&dir),
        "expected.txt must list every corpus file exactly once"
    );
    assert!(expected.len() >= 25, "the corpus needs at least 25 files");

    let mut failures = Vec::new();
    for e in &expected {
        let path = dir.join(&e.file);
        let start = Instant::now();
        let outcome = std::panic::catch_unwind(|| load_and_expand(&path));
        let elapsed = start.elapsed();
        let message = match outcome {
            Err(_) => {
                failures.push(format!("{}: panicked", e.file));
                continue;
            }
            Ok(Ok(n)) => {
                failures.push(format!("{}: loaded without error ({n} cases)", e.file));
                continue;
            }
            Ok(Err(err)) => err.to_string(),
        };
        if std::env::var_os("SHOW_CORPUS").is_some() {
            println!("==== {} ({elapsed:?})\n{message}\n", e.file);
        }
        failures.extend(check_message(e, &message, elapsed));
    }
    assert!(
        failures.is_empty(),
        "corpus failures:\n{}",
        failures.join("\n")
    );
}

/// Everything a corpus message must contain.
fn check_message(e: &Expectation, message: &str, elapsed: Duration) -> Vec<String> {
    let mut bad = Vec::new();
    if !message.contains(&e.file) {
        bad.push(format!(
            "{}: message does not name the file:\n{message}",
            e.file
        ));
    }
    if !message.contains(&e.fragment) {
        bad.push(format!(
            "{}: message lacks `{}`:\n{message}",
            e.file, e.fragment
        ));
    }
    if let Some(line) = e.line {
        let at = format!("{}:{line}:", e.file);
        if !message.contains(&at) {
            bad.push(format!(
                "{}: message does not name line {line} (`{at}`):\n{message}",
                e.file
            ));
        }
    }
    if elapsed > Duration::from_secs(2) {
        bad.push(format!("{}: took {elapsed:?}", e.file));
    }
    bad
}

#[test]
fn shipped_studies_load_and_expand() {
    let dir = manifest_dir().join("studies");
    let expected_cases = [
        ("paper-three-span.yaml", 1),
        ("paper-sign-off.yaml", 1),
        ("paper-perturbation.yaml", 1),
        ("paper-track-classes.yaml", 3),
        ("speed-sweep.yaml", 7),
        ("paper-monte-carlo.yaml", 1),
        ("paper-train.yaml", 1),
        ("hslm-sweep.yaml", 410),
        ("ice3-viaduct.yaml", 1),
    ];
    assert_eq!(
        yaml_files(&dir).len(),
        expected_cases.len(),
        "a new shipped study needs an entry here"
    );
    for (file, cases) in expected_cases {
        let path = dir.join(file);
        let study = match load(&path) {
            Ok(s) => s,
            Err(e) => panic!("{e}"),
        };
        assert!(study.warnings.is_empty(), "{file}: {:?}", study.warnings);
        let expanded = match expand(&study, MAX_CASES) {
            Ok(c) => c,
            Err(e) => panic!("{e}"),
        };
        assert_eq!(expanded.len(), cases, "{file}");
        for case in &expanded {
            assert!(
                case.warnings.is_empty(),
                "{file} {}: {:?}",
                case.id,
                case.warnings
            );
        }
    }
}

#[test]
fn shipped_studies_match_the_contract_example() {
    let dir = manifest_dir().join("studies");
    let base = match load(&dir.join("paper-three-span.yaml")) {
        Ok(s) => s.doc,
        Err(e) => panic!("{e}"),
    };
    assert_eq!(base.bridge.spans.len(), 3);
    assert_eq!(base.gravity, 9.8);
    assert_eq!(base.track().safety_factor, 1.0);
    assert_eq!(base.outputs.len(), 5);
    assert!(base.sweep.is_none() && base.monte_carlo.is_none());

    let perturbation = match load(&dir.join("paper-perturbation.yaml")) {
        Ok(s) => s.doc,
        Err(e) => panic!("{e}"),
    };
    let mut same = perturbation.clone();
    same.name = base.name.clone();
    same.description = base.description.clone();
    same.solver = base.solver.clone();
    assert_eq!(
        same, base,
        "paper-perturbation differs from the paper case beyond the solver"
    );
    assert_eq!(perturbation.solver().method, Method::Perturbation);
    assert_eq!(perturbation.solver().order, 2);

    let classes = match load(&dir.join("paper-track-classes.yaml")) {
        Ok(s) => s,
        Err(e) => panic!("{e}"),
    };
    let ids: Vec<String> = match expand(&classes, MAX_CASES) {
        Ok(c) => c.into_iter().map(|c| c.id).collect(),
        Err(e) => panic!("{e}"),
    };
    assert_eq!(ids, ["track.class=4", "track.class=5", "track.class=6"]);
}

#[test]
fn shipped_studies_reference_the_schema() {
    for file in yaml_files(&manifest_dir().join("studies")) {
        let text =
            std::fs::read_to_string(manifest_dir().join("studies").join(&file)).unwrap_or_default();
        assert!(
            text.starts_with("# yaml-language-server: $schema=../schemas/study.schema.json\n"),
            "{file} must start with the schema comment"
        );
    }
}
