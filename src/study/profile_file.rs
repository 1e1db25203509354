//! The CSV file of a measured track profile (`track.profile`): read once by
//! the loader (same CSV rules as a modes file: a header row, `#` comments),
//! kept by content hash for every case of a sweep and for the solver.

use std::path::Path;
use std::sync::Arc;

use super::file_cache::FileCache;
use crate::track::measured::MeasuredProfile;

static CACHE: FileCache<MeasuredProfile> = FileCache::new();

/// Reads `path` into a profile; returns it and the file's SHA-256. Errors name
/// the file (and the line or row) and what is wrong.
pub fn read(path: &Path) -> Result<(Arc<MeasuredProfile>, String), String> {
    let (table, sha) = super::modes_file::read(path)?;
    if let Some(p) = cached(&sha) {
        return Ok((p, sha));
    }
    let shown = path.display();
    if table.columns.len() != 1 {
        return Err(format!(
            "{shown}: a track profile has two columns, x (m) and r (m, downward positive); \
             this file has {}",
            table.columns.len() + 1
        ));
    }
    let profile = MeasuredProfile::new(table.x.clone(), table.columns[0].clone())
        .map_err(|e| format!("{shown}: {e}"))?;
    let profile = Arc::new(profile);
    CACHE.insert(&sha, profile.clone());
    Ok((profile, sha))
}

/// The profile of a file already read, by its SHA-256.
pub fn cached(sha256: &str) -> Option<Arc<MeasuredProfile>> {
    CACHE.get(sha256)
}

/// The profile of a loaded study's `track.resolved` (re-read if the cache was dropped).
pub fn of(resolved: &super::format::ResolvedFile) -> Arc<MeasuredProfile> {
    cached(&resolved.sha256).unwrap_or_else(|| {
        read(Path::new(&resolved.path))
            .expect("the profile was read when the study was loaded")
            .0
    })
}
