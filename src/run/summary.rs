//! What a run, a merge or a shard did, and the lines that say so at the end.

use std::path::PathBuf;

use super::partition::{Shard, Stage};
use crate::slurm::study_args;

/// What a run or merge did.
#[derive(Debug, Clone, Default)]
pub struct Summary {
    pub studies: usize,
    pub cases: usize,
    pub jobs_total: usize,
    pub jobs_run: usize,
    pub jobs_skipped: usize,
    pub seconds: f64,
    pub warnings: Vec<String>,
    pub study_dirs: Vec<PathBuf>,
    /// The pass/fail table of each checked case.
    pub checks: Vec<String>,
}

impl Summary {
    /// The end of `run` on `threads` threads: what was done, where the results are.
    pub fn run_text(&self, threads: usize) -> String {
        format!(
            "done: {}, {} jobs ({} run, {} already done) in {:.2} s on {} thread{}\n{}",
            self.studies_and_cases(),
            self.jobs_total,
            self.jobs_run,
            self.jobs_skipped,
            self.seconds,
            threads,
            if threads == 1 { "" } else { "s" },
            self.results_text()
        )
    }

    /// The end of `merge`.
    pub fn merge_text(&self) -> String {
        format!(
            "merged: {}, {} jobs in {:.2} s\n{}",
            self.studies_and_cases(),
            self.jobs_total,
            self.seconds,
            self.results_text()
        )
    }

    fn studies_and_cases(&self) -> String {
        format!(
            "{} stud{}, {} case{}",
            self.studies,
            if self.studies == 1 { "y" } else { "ies" },
            self.cases,
            if self.cases == 1 { "" } else { "s" }
        )
    }

    fn results_text(&self) -> String {
        self.study_dirs
            .iter()
            .map(|d| format!("results: {}\n", d.display()))
            .collect()
    }
}

/// What a shard did.
#[derive(Debug, Clone, Default)]
pub struct ShardSummary {
    /// Jobs of the whole graph.
    pub jobs_graph: usize,
    /// Jobs of this shard in the stage(s) run.
    pub jobs_shard: usize,
    pub jobs_run: usize,
    pub jobs_skipped: usize,
    pub seconds: f64,
}

impl ShardSummary {
    /// The end of shard `shard` of stage `stage` on `threads` threads of
    /// the studies `studies` into `out`, with the command that merges the shards.
    pub fn text(
        &self,
        shard: Shard,
        stage: Stage,
        threads: usize,
        studies: &[PathBuf],
        out: &std::path::Path,
    ) -> String {
        format!(
            "shard {shard} ({} stage): {} of the graph's {} jobs ({} run, {} already done) in {:.2} s on {} thread{}\n\
             when every shard has finished: vbi-study merge {}\n",
            stage.name(),
            self.jobs_shard,
            self.jobs_graph,
            self.jobs_run,
            self.jobs_skipped,
            self.seconds,
            threads,
            if threads == 1 { "" } else { "s" },
            study_args(studies, out)
        )
    }
}
