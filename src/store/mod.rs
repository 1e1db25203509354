//! Everything the program keeps in an output folder: atomic files, job
//! checkpoints, Parquet tables, the manifest and the folder's lock, and
//! `status`, which reports on them. The layout of an output folder `DIR`
//! ([`layout`] names these paths):
//!
//! ```text
//! DIR/<study>/<case>/moments.parquet   the results people open
//! DIR/<study>/<case>/epsd.parquet
//! DIR/<study>/manifest.json
//! DIR/.vbi/jobs/<key>.bin              finished job results (content-addressed)
//! DIR/.vbi/jobs/<key>.json             their records: key parts, result hash, timing
//! DIR/.vbi/events.jsonl                one line per finished job (an audit trail)
//! DIR/.vbi/staging/                    temporary files, renamed into place when complete
//! DIR/.vbi/lock                        held by the run using DIR (shared by shards)
//! DIR/.vbi/shards/<N>/<I>/             shard I of N: its staging, event log, lock, done marker
//! ```

pub mod atomic;
pub mod blob;
pub mod checkpoint;
pub mod clean;
pub mod float;
pub mod hash;
pub mod layout;
pub mod lock;
pub mod manifest;
pub mod parquet;
pub mod status;

pub use atomic::Staging;
pub use blob::Blob;
pub use checkpoint::{Checkpoints, JobRecord, JobState};
pub use hash::sha256_hex;
pub use manifest::Manifest;
