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
//!   from them; the README explains each block).
//! * [`load()`] — size limit, YAML parsing with budgets, physics validation; every
//!   error names file, key path, line and column ([`StudyError`]).
//! * [`validate`] — the physics rules, all collected at once.
//! * [`expand()`] — the cartesian sweep, counted before it is built.
//! * [`schema_json()`] — the committed `schemas/study.schema.json`.
//!
//! The folder is self-contained: it refers to its own items through `super::`
//! only, so it can live at `crate::study` in any crate. Its tests find their
//! data (`schemas/`, `studies/`, `tests/bad_studies/`) under `CARGO_MANIFEST_DIR`.

pub mod error;
mod file_cache;
pub mod format;
pub mod keypath;
pub mod load;
mod locate;
pub mod modes_file;
pub mod profile_file;
pub mod psd_table;
pub mod schema;
pub mod sweep;
pub mod validate;

#[cfg(test)]
mod corpus_tests;

pub use error::{Problem, StudyError};
pub use format::*;
pub use load::{LoadedStudy, MAX_STUDY_BYTES, load, load_bytes};
pub use schema::schema_json;
pub use sweep::{Case, case_id, expand, format_value};

/// A number as the study module prints it (case ids, messages): the shortest
/// text that reads back to the same `f64`, without exponent or trailing `.0`
/// (`60.0` → `60`, `1.5e8` → `150000000`, `0.25` → `0.25`).
pub fn format_number(x: f64) -> String {
    if x == 0.0 {
        // Also turns -0 into 0.
        "0".to_owned()
    } else {
        format!("{x}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_print_in_shortest_form() {
        assert_eq!(format_number(60.0), "60");
        assert_eq!(format_number(0.25), "0.25");
        assert_eq!(format_number(1.5e8), "150000000");
        assert_eq!(format_number(-0.0), "0");
        assert_eq!(format_number(2.459e11), "245900000000");
        assert_eq!(format_number(f64::NAN), "NaN");
    }
}
