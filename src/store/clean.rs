//! `vbi-study clean DIR`: removes the job records (`.vbi/jobs/<key>.json`
//! and `.bin`) that no study's manifest in the folder references — results
//! of cases removed from a sweep, of parameters since changed, of older
//! program versions. A record written after the newest manifest is kept: it
//! may belong to a run in progress or to a sharded run not merged yet. Runs
//! under the folder's exclusive lock, so it never races a run.

use std::collections::HashSet;
use std::fs;
use std::path::Path;

use super::checkpoint::JobRecord;
use super::layout;
use super::lock::{self, Access};
use super::manifest::{self, Manifest};
use crate::error::{Error, Result};

/// What `clean` found and did.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Cleaned {
    /// Records (with their results) removed, or that would be with `dry_run`.
    pub removed: usize,
    /// Bytes those files took.
    pub bytes: u64,
    /// Records a manifest references.
    pub referenced: usize,
    /// Unreferenced records newer than the newest manifest, kept.
    pub newer: usize,
}

/// Total size of the job store of output folder `dir`, bytes.
pub fn store_bytes(dir: &Path) -> u64 {
    fs::read_dir(layout::jobs(dir))
        .into_iter()
        .flatten()
        .filter_map(|e| e.ok()?.metadata().ok())
        .filter(|m| m.is_file())
        .map(|m| m.len())
        .sum()
}

/// `12.3 MB`.
pub fn size_text(bytes: u64) -> String {
    const UNITS: [&str; 4] = ["B", "kB", "MB", "GB"];
    let mut v = bytes as f64;
    let mut u = 0;
    while v >= 1000.0 && u + 1 < UNITS.len() {
        v /= 1000.0;
        u += 1;
    }
    if u == 0 {
        format!("{bytes} B")
    } else {
        format!("{v:.1} {}", UNITS[u])
    }
}

/// Cleans output folder `dir` (or, with `dry_run`, only says what it would remove).
pub fn clean(dir: &Path, dry_run: bool) -> Result<Cleaned> {
    if !layout::vbi(dir).is_dir() {
        return Err(Error::Usage(format!(
            "{} is not an output folder (no .vbi/ inside)",
            dir.display()
        )));
    }
    let studies = manifest::study_dirs(dir)?;
    if studies.is_empty() {
        return Err(Error::Usage(format!(
            "{} holds no study results (no <study>/manifest.json), so no record is known to be \
             unused; nothing removed",
            dir.display()
        )));
    }
    let _lock = lock::lock(&layout::lock(dir), dir, Access::Exclusive)?;
    let mut keep: HashSet<String> = HashSet::new();
    let mut newest = String::new();
    for sd in &studies {
        let m = Manifest::read(sd)?;
        newest = newest.max(m.run.finished.clone());
        keep.extend(
            m.cases
                .iter()
                .flat_map(|c| c.jobs.iter().map(|j| j.key.clone())),
        );
    }
    let jobs = layout::jobs(dir);
    let mut found = Cleaned::default();
    let mut keys: Vec<String> = fs::read_dir(&jobs)
        .into_iter()
        .flatten()
        .filter_map(|e| e.ok())
        .filter_map(|e| {
            let p = e.path();
            let ext = p.extension()?.to_str()?;
            (ext == "json" || ext == "bin").then(|| p.file_stem()?.to_str().map(String::from))?
        })
        .collect();
    keys.sort();
    keys.dedup();
    for key in keys {
        if keep.contains(&key) {
            found.referenced += 1;
            continue;
        }
        let (json, bin) = (
            jobs.join(format!("{key}.json")),
            jobs.join(format!("{key}.bin")),
        );
        let finished = fs::read(&json)
            .ok()
            .and_then(|b| serde_json::from_slice::<JobRecord>(&b).ok())
            .map(|r| r.finished_at);
        // A readable record from after the newest results may still be wanted.
        if finished.as_ref().is_some_and(|f| *f > newest) {
            found.newer += 1;
            continue;
        }
        let size: u64 = [&json, &bin]
            .iter()
            .filter_map(|p| fs::metadata(p).ok())
            .map(|m| m.len())
            .sum();
        if !dry_run {
            // The record first: without it the result is not a finished job.
            for p in [&json, &bin] {
                match fs::remove_file(p) {
                    Ok(()) => {}
                    Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
                    Err(e) => return Err(Error::io(format!("removing {}", p.display()), e)),
                }
            }
        }
        found.removed += 1;
        found.bytes += size;
    }
    Ok(found)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_read_as_people_write_them() {
        assert_eq!(size_text(999), "999 B");
        assert_eq!(size_text(262_000_000), "262.0 MB");
        assert_eq!(size_text(1_500), "1.5 kB");
    }
}
