//! The study-file format: parse, validate, expand the sweep.
//!
//! A study moves one way through this module:
//!
//! ```text
//! path ──load()──► LoadedStudy (typed, validated, hashed) ──expand()──► Vec<Case>
//! ```
//!
//! * [`format`](mod@format) — the serde + JSON-Schema types, exactly the keys
//!   of a study file (the committed `schemas/study.schema.json` is generated
//!   from them; docs/study-format.md explains each block).
//! * [`load()`] — size limit, YAML parsing with budgets (`yaml.rs`, `parse.rs`),
//!   the files a study names, validation; every error names file, key path,
//!   line and column ([`StudyError`], located by `locate.rs` and `diagnose.rs`).
//! * [`validate`] — the format's rules, all collected at once.
//! * [`expand()`] — the cartesian sweep, counted before it is built.
//! * [`schema_json()`] — the committed `schemas/study.schema.json`.
//!
//! This layer sits below the model: rules that need a built model are passed
//! in by the caller ([`ModelRules`]; the program's loading step is
//! `case::load`). Apart from the measured profile's type (`crate::track`), the
//! folder refers to its own items only, through `super::`. Its tests find
//! the committed schema under `CARGO_MANIFEST_DIR`; the file-based tests of
//! shipped and bad studies go through the full loading step, in `case`.

pub mod defaults;
mod diagnose;
pub mod error;
mod file_cache;
pub mod format;
pub mod keypath;
pub mod load;
mod locate;
pub mod modes_file;
pub mod number;
mod parse;
pub mod profile_file;
pub mod psd_table;
pub mod schema;
pub mod sweep;
pub mod validate;
mod yaml;

#[cfg(test)]
pub(crate) mod tests_support;

pub use error::{Problem, StudyError};
pub use format::*;
pub use load::{LoadedStudy, load, load_bytes};
pub use number::format_number;
pub use schema::schema_json;
pub use sweep::{Case, case_id, expand, format_value};
pub use validate::{ModelRules, Report};
pub use yaml::MAX_STUDY_BYTES;
