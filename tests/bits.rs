//! Pinned result bits. A resumed run reuses stored job results whose key
//! matches, so a change to the bits a job computes must bump
//! `plan::KEY_FORMAT` (the key carries it), or an old folder would mix old
//! and new results. This test runs a tiny study (both methods through their
//! tabulated step maps, a support crossing inside the window, a Monte Carlo
//! batch) and compares the SHA-256 of every job result with the hashes
//! pinned for the current format: a refactor must leave them as they are;
//! a change of bits must come with a new format and new pins.

use assert_cmd::Command;
use std::path::{Path, PathBuf};

use vbi_study::plan::KEY_FORMAT;

/// The format the pins below were taken at.
const PINNED_FORMAT: u32 = 10;

/// `(kind, case, chunk, result SHA-256)` of every job of `tests/data/bits.yaml`.
const PINNED: &[(&str, &str, Option<u64>, &str)] = &[
    (
        "frf",
        "solver.method=exact",
        Some(0),
        "762d169441f0d6b9e85ef9e9cd59b99f9592a380953f33050d3ea6005add9537",
    ),
    (
        "frf",
        "solver.method=exact",
        Some(1),
        "6cd49731288dc32f2458c613ac10081356d342da577577cb9cb29c1fd5a9249c",
    ),
    (
        "frf",
        "solver.method=exact",
        Some(2),
        "a4ed80cfcb104506b5eeadf54b87f5424830e43ca0ca8dea3c1bc332e655b66a",
    ),
    (
        "frf",
        "solver.method=exact",
        Some(3),
        "2fa2752f33258b2e585529ba4d33eca26ddd30d28a60d81d90435bfedce499d8",
    ),
    (
        "frf",
        "solver.method=exact",
        Some(4),
        "7395f90dd70edfa412044cfc8edf80b0af7c236a328d0e2094b9040d9a73e36e",
    ),
    (
        "frf",
        "solver.method=perturbation",
        Some(0),
        "366804875d70b7e2e665ff76677c070e4f49b7decbc49c40e1ac674825515926",
    ),
    (
        "frf",
        "solver.method=perturbation",
        Some(1),
        "53f3a2fd857b4e691306510e69585db196137bed9f701038f8b65dd47bd92394",
    ),
    (
        "frf",
        "solver.method=perturbation",
        Some(2),
        "53ef9896d03c81d4592ce26d6b8687c2591f7b98dffd837784410eeccb96b29e",
    ),
    (
        "frf",
        "solver.method=perturbation",
        Some(3),
        "e263012c0c8b95cc6ff83be2bfdeb4356988537064a7a857359b6c83a19a9927",
    ),
    (
        "frf",
        "solver.method=perturbation",
        Some(4),
        "c9e7217477eab327709f527243c2ed90efaa064d3d1d9980a57909e0112e1087",
    ),
    (
        "mc",
        "solver.method=exact",
        Some(0),
        "69a465d9af2493eaf6bd67d654949fef1147cb80808549b0b769502ba014ae1e",
    ),
    (
        "mc",
        "solver.method=perturbation",
        Some(0),
        "5349ee968b24f3d9662587ce663bda062c072d65b8fa93dd57018557d5ce19fd",
    ),
    (
        "mean",
        "solver.method=exact",
        None,
        "13251f651af19cf15d8df7e728efda229f69cd38457080c495d3266ecf175cde",
    ),
];

fn study() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/bits.yaml")
}

/// `(kind, case, chunk, result SHA-256)` of every job record under `out`, sorted.
fn job_results(out: &Path) -> Vec<(String, String, Option<u64>, String)> {
    let mut rows = Vec::new();
    for entry in std::fs::read_dir(out.join(".vbi/jobs")).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_none_or(|e| e != "json") {
            continue;
        }
        let record: serde_json::Value =
            serde_json::from_slice(&std::fs::read(&path).unwrap()).unwrap();
        let text = |v: &serde_json::Value| v.as_str().unwrap().to_owned();
        rows.push((
            text(&record["kind"]),
            text(&record["labels"]["case"]),
            record["labels"]["chunk"].as_u64(),
            text(&record["result_sha256"]),
        ));
    }
    rows.sort();
    rows
}

/// Both methods of the pinned case take their tabulated step maps, so that
/// the pins cover the maps' stepping as well as the lane kernels (the mean
/// and Monte Carlo jobs).
#[test]
fn the_pinned_case_runs_through_step_maps() {
    let study = vbi_study::case::load(&study()).unwrap();
    let cases = vbi_study::case::expand(&study, 10).unwrap();
    assert_eq!(cases.len(), 2);
    for case in &cases {
        let r = vbi_study::case::resolve(&case.doc);
        let outputs = r.outputs.len();
        let pays = vbi_study::solve::tabulation_pays(
            &r.system,
            &r.schedule,
            &r.freqs.hz,
            outputs,
            r.method,
        );
        assert!(pays, "case {}: maps", case.id);
        assert!(
            !r.system.crossing_times(r.schedule.grid.end()).is_empty(),
            "case {}: a support crossing in the window",
            case.id
        );
    }
}

#[test]
fn job_results_keep_their_bits_for_this_key_format() {
    let out = tempfile::tempdir().unwrap();
    let o = Command::cargo_bin("vbi-study")
        .unwrap()
        .arg("run")
        .arg(study())
        .arg("--out")
        .arg(out.path())
        .arg("--quiet")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let got = job_results(out.path());
    let pinned: Vec<(String, String, Option<u64>, String)> = PINNED
        .iter()
        .map(|&(k, c, n, h)| (k.to_owned(), c.to_owned(), n, h.to_owned()))
        .collect();
    assert_eq!(
        KEY_FORMAT, PINNED_FORMAT,
        "KEY_FORMAT changed: pin this test's hashes for the new format"
    );
    assert!(
        got == pinned,
        "job results changed bits under KEY_FORMAT {KEY_FORMAT}: a change of bits needs a \
         KEY_FORMAT bump (plan::KEY_FORMAT, CHANGELOG.md) and new pins here.\n\
         got:\n{got:#?}\npinned:\n{pinned:#?}"
    );
}
