//! [`load`]: a study file read, parsed and validated (the program calls it
//! through `case::load`, which supplies the rules that need the model).
//!
//! Order matters for safety: the size is checked before the file is read,
//! the parser runs with explicit budgets (aliases, depth, nodes) so a hostile
//! file is refused quickly, and validation runs only on a document that
//! matched the format. The files a study names (modes file, profile, PSD
//! table) are read here too, for the base document and for each sweep case.

use std::fs::File;
use std::io::Read;
use std::path::{Path, PathBuf};

use sha2::{Digest, Sha256};

use super::diagnose::{self, Override};
use super::error::{Problem, StudyError};
use super::format::{ResolvedFile, Spectrum, StudyDoc};
use super::keypath::path as key;
use super::locate::LocationIndex;
use super::number::format_number;
use super::parse::parse;
use super::psd_table::PsdTable;
use super::validate::{self, Finding, ModelRules, Report};
use super::yaml::MAX_STUDY_BYTES;
use super::{modes_file, profile_file};

/// A study file that parsed and passed validation.
#[derive(Debug, Clone, PartialEq)]
pub struct LoadedStudy {
    /// The path as given to [`load`].
    pub path: PathBuf,
    /// SHA-256 of the file's bytes, lower-case hex (for the manifest).
    pub sha256: String,
    /// The parsed document, defaults filled in.
    pub doc: StudyDoc,
    /// Warnings about the base document (sweep cases carry their own).
    pub warnings: Vec<String>,
    /// The file's text, kept so that sweep errors can point at lines.
    pub source: String,
}

/// Reads, parses and validates one study file: the format's rules, then
/// `model`, the rules that need the built model (`case::load` passes them).
///
/// Errors name the file, the key path, the line and column, and what would
/// be valid; see [`StudyError`].
pub fn load(path: &Path, model: ModelRules) -> Result<LoadedStudy, StudyError> {
    load_bytes(path, read_limited(path, MAX_STUDY_BYTES)?, model)
}

/// [`load`] for bytes already in memory (`path` names them in messages):
/// the entry point of the fuzz target.
pub fn load_bytes(
    path: &Path,
    bytes: Vec<u8>,
    model: ModelRules,
) -> Result<LoadedStudy, StudyError> {
    if bytes.len() as u64 > MAX_STUDY_BYTES {
        return Err(too_large(path, bytes.len() as u64, MAX_STUDY_BYTES));
    }
    let sha256 = hex::encode(Sha256::digest(&bytes));
    let source = decode(path, bytes)?;
    let mut doc = parse(path, &source)?;
    let report = attach_and_check(path, &mut doc, model);
    if !report.problems.is_empty() {
        let index = LocationIndex::build(&source);
        return Err(diagnose::invalid(path, None, &report.problems, &index, &[]));
    }
    attach_table(path, &mut doc, &source, &[])?;
    Ok(LoadedStudy {
        path: path.to_owned(),
        sha256,
        doc,
        warnings: report.warnings,
        source,
    })
}

/// Reads the modes file and the profile `doc` names (relative to the study
/// file at `path`), then runs the format's rules and `model` on it. A file
/// that cannot be read comes first among the findings.
pub(super) fn attach_and_check(path: &Path, doc: &mut StudyDoc, model: ModelRules) -> Report {
    let modes = attach_modes_file(path, doc);
    let profile = attach_profile(path, doc);
    let mut report = validate::check(doc);
    model(doc, &mut report);
    for f in [profile, modes].into_iter().filter_map(Result::err) {
        report.problems.insert(0, f);
    }
    report
}

/// Largest tabulated-PSD file accepted, bytes.
pub const MAX_TABLE_BYTES: u64 = 16 << 20;

/// For `spectrum: table`, reads `track.file` (relative to the study file's
/// folder) into `doc.track.table` and checks that the study's band in Ω
/// (`2π·frequency/speed`) lies inside the table. A fault in the CSV is
/// reported at the CSV's own line; a missing file or a band outside the
/// table at the `track.file` key of the study file (or at the sweep value
/// that set it, via `overrides`).
pub(super) fn attach_table(
    study_path: &Path,
    doc: &mut StudyDoc,
    source: &str,
    overrides: &[Override],
) -> Result<(), StudyError> {
    let Some(track) = doc.track.as_mut() else {
        return Ok(());
    };
    let (Some(Spectrum::Table), Some(file)) = (track.spectrum, track.file.clone()) else {
        track.table = None;
        return Ok(());
    };
    let file = &file;
    let invalid_key = |message: String| {
        let finding = Finding {
            key: key("track.file"),
            message,
        };
        let index = LocationIndex::build(source);
        diagnose::invalid(study_path, None, &[finding], &index, overrides)
    };
    let csv = study_path
        .parent()
        .unwrap_or_else(|| Path::new("."))
        .join(file);
    let bytes = read_limited(&csv, MAX_TABLE_BYTES).map_err(|e| match e {
        StudyError::Read { source, .. } => invalid_key(format!(
            "cannot read the PSD table {}: {source}",
            csv.display()
        )),
        other => other,
    })?;
    let text = String::from_utf8(bytes).map_err(|e| StudyError::Invalid {
        path: csv.clone(),
        case: None,
        problems: vec![Problem {
            key: String::new(),
            line: None,
            column: None,
            message: format!(
                "the PSD table is not UTF-8 text ({e}); it is the `track.file` of {}",
                study_path.display()
            ),
        }],
    })?;
    let table = PsdTable::parse(&text).map_err(|e| StudyError::Invalid {
        path: csv.clone(),
        case: None,
        problems: vec![Problem {
            key: String::new(),
            line: e.line,
            column: None,
            message: format!(
                "{} (this is the `track.file` of {})",
                e.message,
                study_path.display()
            ),
        }],
    })?;
    let to_omega = |f: f64| 2.0 * std::f64::consts::PI * f / doc.speed;
    let (lo, hi) = (
        to_omega(doc.frequency().min_hz),
        to_omega(doc.frequency().max_hz),
    );
    let (first, last) = (table.omega[0], table.omega[table.omega.len() - 1]);
    if lo < first * (1.0 - 1e-12) || hi > last * (1.0 + 1e-12) {
        return Err(invalid_key(format!(
            "the PSD table {} covers Ω = {first}..{last} rad/m, but the study's band \
             {}..{} Hz at {} m/s needs Ω = {lo:.6}..{hi:.6} rad/m; extend the table or narrow the band",
            csv.display(),
            format_number(doc.frequency().min_hz),
            format_number(doc.frequency().max_hz),
            format_number(doc.speed),
        )));
    }
    if let Some(track) = doc.track.as_mut() {
        track.table = Some(std::sync::Arc::new(table));
    }
    Ok(())
}

/// Reads the whole file, refusing it (by its size on disk, before reading)
/// when it is larger than `limit`. The read itself is bounded too, in case
/// the file grows or is not a regular file.
fn read_limited(path: &Path, limit: u64) -> Result<Vec<u8>, StudyError> {
    let read_err = |source| StudyError::Read {
        path: path.to_owned(),
        source,
    };
    let file = File::open(path).map_err(read_err)?;
    let size = file.metadata().map_err(read_err)?.len();
    if size > limit {
        return Err(too_large(path, size, limit));
    }
    let mut bytes = Vec::with_capacity(usize::try_from(size).unwrap_or(0));
    file.take(limit + 1)
        .read_to_end(&mut bytes)
        .map_err(read_err)?;
    let read = bytes.len() as u64;
    if read > limit {
        return Err(too_large(path, read.max(size), limit));
    }
    Ok(bytes)
}

fn too_large(path: &Path, size: u64, limit: u64) -> StudyError {
    StudyError::TooLarge {
        path: path.to_owned(),
        size,
        limit,
    }
}

/// The file as UTF-8 text, or an error pointing at the first bad byte.
fn decode(path: &Path, bytes: Vec<u8>) -> Result<String, StudyError> {
    String::from_utf8(bytes).map_err(|e| {
        let good = &e.as_bytes()[..e.utf8_error().valid_up_to()];
        let line = good.iter().filter(|&&b| b == b'\n').count() as u64 + 1;
        let column = good.iter().rev().take_while(|&&b| b != b'\n').count() as u64 + 1;
        StudyError::Parse {
            path: path.to_owned(),
            problem: Box::new(Problem {
                key: String::new(),
                line: Some(line),
                column: Some(column),
                message: format!(
                    "the file is not UTF-8 text (bad byte at offset {}); save it as UTF-8",
                    good.len()
                ),
            }),
            snippet: None,
        }
    })
}

/// Reads `bridge.modes_file.file` (relative to the study file) and records
/// its absolute path and SHA-256 in the document.
fn attach_modes_file(path: &Path, doc: &mut StudyDoc) -> Result<(), Finding> {
    let Some(mf) = doc.bridge.modes_file.as_mut() else {
        return Ok(());
    };
    mf.resolved = None;
    let file = modes_file::locate(path, &mf.file);
    let (_, sha256) = modes_file::read(&file).map_err(|message| Finding {
        key: key("bridge.modes_file.file"),
        message,
    })?;
    let absolute = std::path::absolute(&file).unwrap_or(file);
    mf.resolved = Some(ResolvedFile {
        path: absolute.display().to_string(),
        sha256,
    });
    Ok(())
}

/// Reads `track.profile` (relative to the study file) and records its path and
/// SHA-256 in `track.resolved`, so the profile's content enters job keys.
fn attach_profile(path: &Path, doc: &mut StudyDoc) -> Result<(), Finding> {
    let Some(track) = doc.track.as_mut() else {
        return Ok(());
    };
    track.resolved = None;
    let Some(name) = track.profile.as_ref().filter(|n| !n.trim().is_empty()) else {
        return Ok(());
    };
    let file = modes_file::locate(path, name);
    let (_, sha256) = profile_file::read(&file).map_err(|message| Finding {
        key: key("track.profile"),
        message,
    })?;
    let absolute = std::path::absolute(&file).unwrap_or(file);
    track.resolved = Some(ResolvedFile {
        path: absolute.display().to_string(),
        sha256,
    });
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::super::tests_support::{TINY_YAML, format_only};
    use super::*;
    use std::io::Write;
    use std::time::{Duration, Instant};

    fn write(dir: &tempfile::TempDir, name: &str, text: &str) -> PathBuf {
        let path = dir.path().join(name);
        let written = File::create(&path).and_then(|mut f| f.write_all(text.as_bytes()));
        if let Err(e) = written {
            panic!("cannot write {}: {e}", path.display());
        }
        path
    }

    fn tempdir() -> tempfile::TempDir {
        match tempfile::tempdir() {
            Ok(d) => d,
            Err(e) => panic!("no tempdir: {e}"),
        }
    }

    fn load_text(text: &str) -> (PathBuf, Result<LoadedStudy, StudyError>) {
        let dir = tempdir();
        let path = write(&dir, "study.yaml", text);
        let result = load(&path, format_only);
        (path, result)
    }

    fn error_text(text: &str) -> String {
        match load_text(text).1 {
            Ok(_) => panic!("expected an error"),
            Err(e) => e.to_string(),
        }
    }

    #[test]
    fn loads_the_tiny_study_with_defaults_and_hash() {
        let (path, result) = load_text(TINY_YAML);
        let study = match result {
            Ok(s) => s,
            Err(e) => panic!("{e}"),
        };
        assert_eq!(study.path, path);
        assert_eq!(study.doc.gravity, 9.81);
        assert_eq!(study.doc.bounds_sigma, 3.0);
        assert_eq!(study.doc.solver().order, 2);
        assert!(!study.doc.solver().strict);
        assert_eq!(study.doc.solver().substeps, None);
        assert_eq!(
            study.sha256,
            hex::encode(Sha256::digest(TINY_YAML.as_bytes()))
        );
        assert_eq!(study.sha256.len(), 64);
        assert!(study.warnings.is_empty(), "{:?}", study.warnings);
        assert_eq!(study.source, TINY_YAML);
    }

    #[test]
    fn refuses_files_over_the_limit_before_reading_them() {
        let dir = tempdir();
        let path = dir.path().join("big.yaml");
        let made = File::create(&path).and_then(|f| f.set_len(MAX_STUDY_BYTES * 64));
        if let Err(e) = made {
            panic!("{e}");
        }
        let start = Instant::now();
        let err = load(&path, format_only)
            .err()
            .map(|e| e.to_string())
            .unwrap_or_default();
        assert!(start.elapsed() < Duration::from_secs(1));
        assert!(err.contains("big.yaml"), "{err}");
        assert!(err.contains(&(MAX_STUDY_BYTES * 64).to_string()), "{err}");
        assert!(err.contains(&MAX_STUDY_BYTES.to_string()), "{err}");
    }

    #[test]
    fn refuses_a_real_file_just_over_the_limit() {
        let dir = tempdir();
        let mut text = String::from(TINY_YAML);
        while (text.len() as u64) <= MAX_STUDY_BYTES {
            text.push_str("# padding padding padding padding padding padding padding padding\n");
        }
        let path = write(&dir, "padded.yaml", &text);
        let start = Instant::now();
        let result = load(&path, format_only);
        assert!(start.elapsed() < Duration::from_secs(1));
        assert!(matches!(result, Err(StudyError::TooLarge { .. })));
    }

    #[test]
    fn missing_file_names_the_path() {
        let err = load(Path::new("/nonexistent/dir/s.yaml"), format_only)
            .err()
            .map(|e| e.to_string());
        let err = err.unwrap_or_default();
        assert!(
            err.starts_with("/nonexistent/dir/s.yaml: cannot read"),
            "{err}"
        );
    }

    #[test]
    fn unknown_key_error_has_path_line_allowed_keys_and_snippet() {
        let text = TINY_YAML.replace(
            "  wheelset:  {mass: 1780.0}",
            "  wheelset:  {mass: 1780.0, radius: 0.4}",
        );
        let err = error_text(&text);
        assert!(err.contains("study.yaml:9:"), "{err}");
        assert!(
            err.contains("vehicle.wheelset.radius: unknown field `radius`"),
            "{err}"
        );
        assert!(err.contains("expected `mass`"), "{err}");
        assert!(err.contains(" --> "), "snippet expected: {err}");
    }

    #[test]
    fn type_error_has_the_expected_type() {
        let text = TINY_YAML.replace("EI: 2.459e11", "EI: stiff");
        let err = error_text(&text);
        assert!(err.contains("study.yaml:4:"), "{err}");
        assert!(err.contains("bridge.spans[0].EI:"), "{err}");
        assert!(
            err.contains("expected a number > 0 (Flexural rigidity EI, N·m²)"),
            "{err}"
        );
    }

    #[test]
    fn missing_key_names_the_full_path_and_what_to_add() {
        let text = TINY_YAML.replace("  half_axle_distance: 1.25\n", "");
        let err = error_text(&text);
        assert!(
            err.contains("vehicle.half_axle_distance: missing field"),
            "{err}"
        );
        assert!(
            err.contains("add `half_axle_distance`: a number > 0"),
            "{err}"
        );
        assert!(err.contains("study.yaml:7:"), "{err}");
    }

    #[test]
    fn enum_error_lists_the_allowed_values() {
        let err = error_text(&TINY_YAML.replace("method: exact", "method: fast"));
        assert!(err.contains("solver.method"), "{err}");
        assert!(
            err.contains("`exact`") && err.contains("`perturbation`"),
            "{err}"
        );
    }

    #[test]
    fn duplicate_key_is_an_error_with_its_path() {
        let err = error_text(&TINY_YAML.replace("speed: 60.0\n", "speed: 60.0\nspeed: 70.0\n"));
        assert!(
            err.contains("study.yaml:16:1: speed: duplicate mapping key"),
            "{err}"
        );
    }

    #[test]
    fn tabs_and_malformed_yaml_give_the_parser_message() {
        let err = error_text(&TINY_YAML.replace("  end: 1.0", "\tend: 1.0"));
        assert!(err.contains("tabs"), "{err}");
        assert!(err.contains("study.yaml:25:2:"), "{err}");
        let err = error_text(&TINY_YAML.replace("name: tiny", "name: \"tiny"));
        assert!(err.contains("study.yaml:1:"), "{err}");
    }

    #[test]
    fn validation_errors_are_all_listed_with_lines() {
        let text = TINY_YAML
            .replace("mass: 41750.0", "mass: -41750.0")
            .replace("speed: 60.0", "speed: .nan");
        let err = error_text(&text);
        assert!(err.contains("2 problems"), "{err}");
        assert!(err.contains("study.yaml:7:15: vehicle.body.mass: mass (kg) must be a finite number > 0, got -41750"), "{err}");
        assert!(err.contains("study.yaml:15:1: speed:"), "{err}");
    }

    #[test]
    fn not_utf8_is_located() {
        let dir = tempdir();
        let path = dir.path().join("bin.yaml");
        let mut bytes = b"name: a\nbridge: \xff\n".to_vec();
        bytes.extend_from_slice(b"x");
        if let Err(e) = std::fs::write(&path, &bytes) {
            panic!("{e}");
        }
        let err = load(&path, format_only)
            .err()
            .map(|e| e.to_string())
            .unwrap_or_default();
        assert!(err.contains("bin.yaml:2:9: the file is not UTF-8"), "{err}");
    }

    #[test]
    fn alias_bomb_is_refused_fast() {
        // Sweep values are untyped, the one place where an alias bomb could expand.
        let mut text = format!("{TINY_YAML}sweep:\n  k0: &a0 [1, 1, 1, 1, 1, 1, 1, 1, 1, 1]\n");
        for i in 1..12 {
            let p = i - 1;
            text.push_str(&format!(
                "  k{i}: &a{i} [*a{p}, *a{p}, *a{p}, *a{p}, *a{p}, *a{p}, *a{p}, *a{p}, *a{p}, *a{p}]\n"
            ));
        }
        let start = Instant::now();
        let err = error_text(&text);
        assert!(start.elapsed() < Duration::from_secs(2));
        assert!(err.contains("alias"), "{err}");
    }
}
