//! The limits a study file's text is read under and the YAML parser options
//! that enforce them, shared by the typed parse ([`super::parse`]) and the
//! location index ([`super::locate`]).

use serde_saphyr::{DuplicateKeyPolicy, NonFiniteFloatPolicy, Options};

/// Largest study file accepted, bytes. Real studies are a few kB.
pub const MAX_STUDY_BYTES: u64 = 1 << 20;

/// Deepest YAML nesting accepted (a study needs about 5 levels).
pub const MAX_DEPTH: usize = 24;

/// Total events replayed from aliases; a study needs few or none, and this
/// refuses a "billion laughs" file before it expands.
pub const MAX_ALIAS_REPLAY: usize = 10_000;

/// Parser options with explicit limits. The location index re-reads the
/// text more permissively (duplicates and non-finite numbers pass) so it can
/// locate exactly those errors; its depth allows for one `Spanned` level per node.
pub fn parser_options(for_index: bool) -> Options {
    serde_saphyr::options! {
        budget: serde_saphyr::budget! {
            max_depth: if for_index { 2 * MAX_DEPTH + 2 } else { MAX_DEPTH },
            max_documents: 1,
            max_aliases: 1_000,
            max_anchors: 1_000,
            max_nodes: 200_000,
            max_events: 500_000,
            max_total_scalar_bytes: MAX_STUDY_BYTES as usize,
        },
        alias_limits: serde_saphyr::alias_limits! {
            max_total_replayed_events: MAX_ALIAS_REPLAY,
            max_replay_stack_depth: 16,
        },
        duplicate_keys: if for_index { DuplicateKeyPolicy::PassThrough } else { DuplicateKeyPolicy::Error },
        non_finite_float_policy: if for_index { NonFiniteFloatPolicy::PassThrough } else { NonFiniteFloatPolicy::Reject },
    }
}
