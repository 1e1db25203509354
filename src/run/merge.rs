//! `merge`'s checks: that the output folder holds job results at all, and
//! when jobs of the graph have none, which (in which shard, when shards of
//! one count filled the folder) and the commands that compute them.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use super::partition::{Stage, assign};
use crate::error::{Error, Result};
use crate::plan::Plan;
use crate::slurm::study_args;
use crate::store::layout;

/// Fails unless `out` holds job results (a sharded run has started there).
pub fn check_has_results(out: &Path) -> Result<()> {
    if layout::jobs(out).is_dir() {
        return Ok(());
    }
    Err(Error::Usage(format!(
        "{} holds no job results: run the shards first (`vbi-study run STUDY --out {} --shard I/N`, or `vbi-study slurm`)",
        out.display(),
        out.display()
    )))
}

/// What `merge` reports when jobs of the graph have no result: which, in
/// which shard (when the folder was filled by shards of one count), and the
/// commands that compute them.
pub fn missing_jobs(plan: &Plan, missing: &[usize], paths: &[PathBuf], out: &Path) -> Error {
    let counts: Vec<usize> = std::fs::read_dir(layout::shards(out))
        .map(|d| {
            d.filter_map(|e| e.ok()?.file_name().to_str()?.parse().ok())
                .collect()
        })
        .unwrap_or_default();
    let args = study_args(paths, out);
    let describe = |j: usize| {
        let job = &plan.jobs[j];
        format!(
            "{} of {}/{}",
            job.kind,
            plan.studies[job.owner.0].study.doc.name,
            plan.owner(job).case.id
        )
    };
    let mut text = format!(
        "merge: {} of {} jobs of the graph have no result in {} (nothing was written)",
        missing.len(),
        plan.jobs.len(),
        out.display()
    );
    let mut commands = Vec::new();
    if let [count] = counts[..] {
        let owner = assign(plan, count);
        let mut groups: BTreeMap<(bool, usize), Vec<usize>> = BTreeMap::new();
        for &j in missing {
            let mc = plan.jobs[j].kind.is_monte_carlo();
            groups.entry((mc, owner[j])).or_default().push(j);
        }
        for ((mc, s), jobs) in &groups {
            let stage = if *mc { Stage::Mc } else { Stage::Spectral };
            let shown: Vec<String> = jobs.iter().take(4).map(|&j| describe(j)).collect();
            text.push_str(&format!(
                "\n  shard {s}/{count}, {} stage: {} job(s): {}{}",
                stage.name(),
                jobs.len(),
                shown.join(", "),
                if jobs.len() > shown.len() {
                    ", …"
                } else {
                    ""
                }
            ));
            commands.push(format!(
                "vbi-study run {args} --shard {s}/{count} --stage {}",
                stage.name()
            ));
        }
    } else {
        let shown: Vec<String> = missing.iter().take(8).map(|&j| describe(j)).collect();
        text.push_str(&format!(
            "\n  {}{}",
            shown.join(", "),
            if missing.len() > shown.len() {
                ", …"
            } else {
                ""
            }
        ));
    }
    text.push_str("\nrerun them (spectral stages before mc stages), then merge again:");
    for c in &commands {
        text.push_str(&format!("\n  {c}"));
    }
    text.push_str(&format!(
        "\n  {}vbi-study run {args}   (computes every missing job on one machine, and merges)",
        if commands.is_empty() { "" } else { "or " }
    ));
    Error::Usage(text)
}
