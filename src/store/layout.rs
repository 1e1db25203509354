//! Where things are in an output folder (the tree in [`crate::store`]'s
//! doc), each path spelled once.

use std::path::{Path, PathBuf};

/// The program's own folder in output folder `out`: job results, logs, locks.
pub fn vbi(out: &Path) -> PathBuf {
    out.join(".vbi")
}

/// Where the finished jobs' results and records are.
pub fn jobs(out: &Path) -> PathBuf {
    vbi(out).join("jobs")
}

/// The lock file of output folder `out`.
pub fn lock(out: &Path) -> PathBuf {
    vbi(out).join("lock")
}

/// The folder of every sharded run's shard folders, one subfolder per shard count.
pub fn shards(out: &Path) -> PathBuf {
    vbi(out).join("shards")
}

/// The folder of shard `index` of `count`: its staging, event log, lock and done markers.
pub fn shard(out: &Path, count: usize, index: usize) -> PathBuf {
    shards(out).join(count.to_string()).join(index.to_string())
}

/// The manifest of the study whose results are in `study_dir`.
pub fn manifest(study_dir: &Path) -> PathBuf {
    study_dir.join("manifest.json")
}
