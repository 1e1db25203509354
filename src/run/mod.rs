//! Running studies: load and check every study, build the job graph, run
//! the unfinished jobs on rayon workers, reduce each case to its Parquet
//! files and write the manifest. Resumable: finished jobs are checkpoints.
//!
//! The files, by what they hold:
//!
//! - the commands: [`full`] (`run` and `merge`), [`shard`] (`run --shard`),
//!   [`merge`] (what a merge checks), [`load`] (the loading step, and
//!   `validate`), [`summary`] (what each reports at the end);
//! - their shared machinery: [`session`] (the prologue: studies, folder,
//!   lock, store, graph), [`executor`] (jobs on the pool), [`job`] (the one
//!   dispatch of a job to the code that computes it), [`partition`] (which
//!   shard runs which job), [`progress`], [`interrupt`];
//! - per model, its jobs and their reduction: [`spectral`],
//!   [`monte_carlo`], [`deterministic`];
//! - what they share: [`results`] (the typed job results and their stored
//!   form), [`files`] (every result file's columns and metadata),
//!   [`outcome`] (what a case's reduction produced), [`provenance`] (job
//!   records and the manifest).

pub mod deterministic;
pub mod executor;
pub mod files;
pub mod full;
pub mod interrupt;
pub mod job;
pub mod load;
pub mod merge;
pub mod monte_carlo;
pub mod outcome;
pub mod partition;
pub mod progress;
pub mod provenance;
pub mod results;
pub mod session;
pub mod shard;
pub mod spectral;
pub mod summary;

pub use executor::default_threads;
pub use full::{RunOptions, run};
pub use load::{MAX_CASES_WITHOUT_YES, load_all, validate};
pub use shard::{ShardOptions, run_shard};
pub use summary::{ShardSummary, Summary};
