//! The prologue `run`, `merge` and `run --shard` share: load every study
//! (reporting its warnings), create and lock the output folder, open its
//! job store and build the job graph; then which of the graph's jobs have
//! to run.

use std::fs::{self, File};
use std::path::{Path, PathBuf};
use std::time::Instant;

use super::load::{load_all, load_warnings};
use super::partition::Shard;
use super::provenance::now_rfc3339;
use crate::error::{Error, Result};
use crate::plan::{self, Plan};
use crate::store::checkpoint::ReadOnly;
use crate::store::lock::{Access, lock};
use crate::store::{Checkpoints, layout};

/// Who uses the output folder.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// `run` or `merge`: alone, they reduce and write the manifests.
    Whole,
    /// One shard of a sharded run, next to the other shards.
    Shard(Shard),
}

/// An output folder opened for a run, with its studies' job graph.
pub struct Session {
    pub plan: Plan,
    pub store: Checkpoints,
    pub reader: ReadOnly,
    /// The studies' and cases' warnings (already printed).
    pub warnings: Vec<String>,
    /// When the session started, for the manifest and the summary.
    pub started: String,
    pub clock: Instant,
    /// Held until the session ends.
    _locks: Vec<File>,
}

impl Session {
    /// Loads the studies at `paths` and opens output folder `out` for `role`.
    pub fn open(paths: &[PathBuf], out: &Path, yes: bool, role: Role) -> Result<Self> {
        let clock = Instant::now();
        let started = now_rfc3339();
        let loaded = load_all(paths, yes)?;
        let warnings = load_warnings(&loaded);
        for w in &warnings {
            eprintln!("warning: {w}");
        }
        if out.exists() && !out.is_dir() {
            return Err(Error::Usage(format!(
                "--out {}: not a folder (a file or device by that name exists); name a folder, \
                 new or earlier results",
                out.display()
            )));
        }
        fs::create_dir_all(out)
            .map_err(|e| Error::io(format!("creating the output folder {}", out.display()), e))?;
        let (locks, store) = match role {
            Role::Whole => {
                let whole = lock(&layout::lock(out), out, Access::Exclusive)?;
                (vec![whole], Checkpoints::open(&layout::vbi(out))?)
            }
            Role::Shard(s) => {
                let shared = lock(&layout::lock(out), out, Access::Shared)?;
                let dir = layout::shard(out, s.count, s.index);
                // Two copies of one shard (a requeued task overlapping its
                // first run) would clear each other's staging folder.
                let own = lock(&dir.join("lock"), out, Access::Exclusive)?;
                let store = Checkpoints::open_shard(&layout::vbi(out), &dir)?;
                (vec![shared, own], store)
            }
        };
        let reader = store.reader();
        Ok(Session {
            plan: plan::build(loaded),
            store,
            reader,
            warnings,
            started,
            clock,
            _locks: locks,
        })
    }

    /// Prints the warnings of resolving the cases' models, sorted, each once.
    pub fn print_model_warnings(&self) {
        let mut warnings: Vec<&String> = self
            .plan
            .studies
            .iter()
            .flat_map(|s| s.cases.iter().flat_map(|c| c.model.warnings()))
            .collect();
        warnings.sort();
        warnings.dedup();
        for w in warnings {
            eprintln!("warning: {w}");
        }
    }

    /// The jobs without a verified result (every job with `force`),
    /// printing why each corrupt one runs again.
    pub fn pending(&self, force: bool) -> Vec<usize> {
        let (todo, notes) = plan::pending(&self.plan, &self.reader, force);
        for n in &notes {
            eprintln!("note: {n}");
        }
        todo
    }
}
