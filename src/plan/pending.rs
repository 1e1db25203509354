//! Which jobs of a graph have to run: those without a verified result in
//! the store (every job with `--force`).

use super::graph::Plan;
use crate::store::checkpoint::{JobState, ReadOnly};

/// Jobs that must run (indices into [`Plan::jobs`]), with the reason of
/// each re-run of a job whose stored result is corrupt.
pub fn pending(plan: &Plan, reader: &ReadOnly, force: bool) -> (Vec<usize>, Vec<String>) {
    let mut notes = Vec::new();
    let todo = plan
        .jobs
        .iter()
        .enumerate()
        .filter(|(_, j)| {
            if force {
                return true;
            }
            match reader.state(&j.key) {
                JobState::Done(_) => false,
                JobState::Missing => true,
                JobState::Corrupt(why) => {
                    notes.push(format!(
                        "recomputing {} job of {}: {why}",
                        j.kind.name(),
                        j.labels
                    ));
                    true
                }
            }
        })
        .map(|(i, _)| i)
        .collect();
    (todo, notes)
}
