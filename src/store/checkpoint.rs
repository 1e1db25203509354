//! Job checkpoints: a finished job's result and its record.
//!
//! Like Snakemake's persistence, but atomic: the result is staged, fsynced
//! and renamed into `jobs/<key>.bin`; only then is the record
//! `jobs/<key>.json` written the same way, and a line appended to
//! `events.jsonl`. A job counts as done only when its record exists and the
//! result's SHA-256 matches the one in the record, so a truncated or altered
//! result is detected and recomputed.

use serde::{Deserialize, Serialize};
use std::fs::{self, File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use super::atomic::Staging;
use super::blob::Blob;
use super::hash::sha256_hex;
use crate::error::{Error, Result};

/// What a finished job left behind, with everything its key was made of.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JobRecord {
    /// The content key (hex SHA-256 of the canonical `parts`).
    pub key: String,
    /// `mean` or `frf`.
    pub kind: String,
    /// Where the job was first planned: study, case, chunk (for `plan`'s
    /// "why would this re-run" and for people reading the folder).
    pub labels: serde_json::Value,
    /// The resolved parameters, program version and key-format version
    /// that the key hashes.
    pub parts: serde_json::Value,
    pub result_sha256: String,
    pub result_bytes: u64,
    /// Wall time of the computation, s.
    pub seconds: f64,
    pub finished_at: String,
}

/// Whether a job has to run.
#[derive(Debug, Clone, PartialEq)]
pub enum JobState {
    Done(Box<JobRecord>),
    Missing,
    /// A record exists but its result does not match: why.
    Corrupt(String),
}

/// The checkpoint store of one output folder.
#[derive(Debug)]
pub struct Checkpoints {
    jobs: PathBuf,
    events: Mutex<Option<File>>,
    events_path: PathBuf,
    staging: Staging,
}

impl Checkpoints {
    /// Opens (creating) the store under `vbi_dir` (`DIR/.vbi`).
    pub fn open(vbi_dir: &Path) -> Result<Self> {
        Self::open_shard(vbi_dir, vbi_dir)
    }

    /// Opens the store for one shard of a sharded run: the job results are
    /// shared, but staging and the event log are the shard's own (under
    /// `work_dir`), because shards run at once and a store's staging folder
    /// is cleared when it opens.
    pub fn open_shard(vbi_dir: &Path, work_dir: &Path) -> Result<Self> {
        let jobs = vbi_dir.join("jobs");
        fs::create_dir_all(&jobs)
            .map_err(|e| Error::io(format!("creating {}", jobs.display()), e))?;
        Ok(Checkpoints {
            jobs,
            events: Mutex::new(None),
            events_path: work_dir.join("events.jsonl"),
            staging: Staging::new(work_dir.join("staging"))?,
        })
    }

    /// Reads the store of an existing folder without touching it (for
    /// `plan` and `status`, which must not write).
    pub fn inspect(vbi_dir: &Path) -> ReadOnly {
        ReadOnly {
            jobs: vbi_dir.join("jobs"),
        }
    }

    pub fn staging(&self) -> &Staging {
        &self.staging
    }

    pub fn reader(&self) -> ReadOnly {
        ReadOnly {
            jobs: self.jobs.clone(),
        }
    }

    /// Saves a finished job: result first, record second, event last.
    pub fn save(&self, mut record: JobRecord, result: &Blob) -> Result<JobRecord> {
        let bytes = result.to_bytes();
        record.result_sha256 = sha256_hex(&bytes);
        record.result_bytes = bytes.len() as u64;
        self.staging
            .write(&self.jobs.join(format!("{}.bin", record.key)), &bytes)?;
        let json = serde_json::to_vec_pretty(&record).expect("a record serialises");
        self.staging
            .write(&self.jobs.join(format!("{}.json", record.key)), &json)?;
        self.append_event(&record)?;
        Ok(record)
    }

    fn append_event(&self, record: &JobRecord) -> Result<()> {
        let line = serde_json::json!({
            "event": "finished",
            "key": record.key,
            "kind": record.kind,
            "labels": record.labels,
            "at": record.finished_at,
            "pid": std::process::id(),
        });
        let mut guard = self
            .events
            .lock()
            .expect("no panic while holding the event log");
        if guard.is_none() {
            let f = OpenOptions::new()
                .create(true)
                .append(true)
                .open(&self.events_path)
                .map_err(|e| Error::io(format!("opening {}", self.events_path.display()), e))?;
            *guard = Some(f);
        }
        let f = guard.as_mut().expect("opened above");
        writeln!(f, "{line}")
            .and_then(|_| f.sync_data())
            .map_err(|e| Error::io(format!("appending to {}", self.events_path.display()), e))
    }
}

/// Read-only access to job checkpoints.
#[derive(Debug, Clone)]
pub struct ReadOnly {
    jobs: PathBuf,
}

impl ReadOnly {
    fn record_path(&self, key: &str) -> PathBuf {
        self.jobs.join(format!("{key}.json"))
    }

    fn result_path(&self, key: &str) -> PathBuf {
        self.jobs.join(format!("{key}.bin"))
    }

    /// Job `key`'s record, `None` when it has none.
    fn record(&self, key: &str) -> Option<serde_json::Result<JobRecord>> {
        let text = fs::read(self.record_path(key)).ok()?;
        Some(serde_json::from_slice(&text))
    }

    /// Whether job `key` is done, verifying its result's hash.
    pub fn state(&self, key: &str) -> JobState {
        let record = match self.record(key) {
            None => return JobState::Missing,
            Some(Ok(r)) => r,
            Some(Err(e)) => return JobState::Corrupt(format!("its record is unreadable ({e})")),
        };
        match fs::read(self.result_path(key)) {
            Err(_) => JobState::Corrupt("its result file is missing".into()),
            Ok(bytes) if sha256_hex(&bytes) != record.result_sha256 => JobState::Corrupt(format!(
                "its result file is corrupt ({} bytes, the record says {}; hash mismatch)",
                bytes.len(),
                record.result_bytes
            )),
            Ok(_) => JobState::Done(Box::new(record)),
        }
    }

    /// The verified result of a finished job.
    pub fn load(&self, key: &str) -> Result<Blob> {
        let path = self.result_path(key);
        let bytes =
            fs::read(&path).map_err(|e| Error::io(format!("reading {}", path.display()), e))?;
        // The bytes read here are the ones hashed: read and hashed once.
        let agrees = self
            .record(key)
            .and_then(|r| r.ok())
            .is_some_and(|r| r.result_sha256 == sha256_hex(&bytes));
        match agrees {
            true => Blob::from_bytes(&bytes).map_err(|message| Error::Corrupt { path, message }),
            false => Err(Error::Corrupt {
                path,
                message: "the job result does not match its record; run again to recompute it"
                    .into(),
            }),
        }
    }

    /// Every readable record in the store.
    pub fn records(&self) -> Vec<JobRecord> {
        let Ok(entries) = fs::read_dir(&self.jobs) else {
            return Vec::new();
        };
        let mut out: Vec<JobRecord> = entries
            .filter_map(|e| e.ok())
            .filter(|e| e.path().extension().is_some_and(|x| x == "json"))
            .filter_map(|e| fs::read(e.path()).ok())
            .filter_map(|b| serde_json::from_slice(&b).ok())
            .collect();
        out.sort_by(|a, b| a.key.cmp(&b.key));
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn record(key: &str) -> JobRecord {
        JobRecord {
            key: key.into(),
            kind: "mean".into(),
            labels: serde_json::json!({}),
            parts: serde_json::json!({"a": 1}),
            result_sha256: String::new(),
            result_bytes: 0,
            seconds: 0.0,
            finished_at: String::new(),
        }
    }

    #[test]
    fn save_verify_and_detect_corruption() {
        let dir = tempfile::tempdir().unwrap();
        let store = Checkpoints::open(dir.path()).unwrap();
        let reader = store.reader();
        assert_eq!(reader.state("k1"), JobState::Missing);
        let mut blob = Blob::default();
        blob.push("x", vec![3], vec![1.0, 2.0, 3.0]);
        store.save(record("k1"), &blob).unwrap();
        assert!(matches!(reader.state("k1"), JobState::Done(_)));
        assert_eq!(reader.load("k1").unwrap(), blob);
        // Truncate the result: detected, not loaded.
        let bin = dir.path().join("jobs/k1.bin");
        let bytes = fs::read(&bin).unwrap();
        fs::write(&bin, &bytes[..bytes.len() - 4]).unwrap();
        assert!(matches!(reader.state("k1"), JobState::Corrupt(_)));
        assert!(reader.load("k1").is_err());
        let events = fs::read_to_string(dir.path().join("events.jsonl")).unwrap();
        assert_eq!(events.lines().count(), 1);
    }
}
