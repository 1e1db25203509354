//! The job graph of a set of studies.
//!
//! Per case: one mean job (moving static loads on smooth track) and one FRF
//! job per chunk of the frequency grid (a contiguous slice solved
//! together), and with `monte_carlo` batches of samples; a deterministic
//! case has one history job. Every job has a content key ([`keys`]): jobs
//! with equal keys are one job, so sibling cases that differ only in track
//! class, safety factor or `bounds_sigma` share their FRF solves (those
//! only rescale or shift the result).
//!
//! [`build()`] makes the graph ([`graph`], of [`job`]s), [`pending()`]
//! says which jobs a store lacks, and [`describe()`] is the `plan`
//! command's listing of both.

pub mod build;
pub mod describe;
pub mod graph;
pub mod job;
pub mod keys;
pub mod pending;

pub use build::{FRF_CHUNK, MC_BATCH, build};
pub use describe::describe;
pub use graph::{CaseModel, CasePlan, Plan, StudyPlan};
pub use job::{Job, JobKind};
pub use keys::{KEY_FORMAT, changed_parts, key_of};
pub use pending::pending;
