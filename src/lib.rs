//! vbi-study: non-stationary random vibration of a train crossing a bridge by
//! time-dependent frequency response functions and Priestley's evolutionary
//! spectra (see `README.md`).
//!
//! The data flow is the layout: [`study`] (parse, validate, expand) →
//! [`case`] (resolve into model objects) → [`plan`] (job graph) → [`solve`]
//! (integrators over [`model`]) → [`stats`] (EPSD, σ, μ) → [`store`]
//! (Parquet, manifest, checkpoints), driven by [`run`] and [`cli`].

pub mod analysis;
pub mod case;
pub mod checks;
pub mod cli;
pub mod comfort;
pub mod compare;
pub mod error;
pub mod lanes;
pub mod model;
pub mod overview;
pub mod plan;
pub mod plot;
pub mod report;
pub mod run;
pub mod slurm;
pub mod solve;
pub mod stats;
pub mod store;
pub mod study;
pub mod summary;
pub mod track;
