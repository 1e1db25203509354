//! Passenger comfort: the frequency weightings of ISO 2631 / EN 12299 on
//! acceleration outputs ([`weighting`]).

pub mod weighting;

pub use weighting::{Filter, Weighting};
