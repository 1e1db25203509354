//! `run --shard`: one shard's jobs of a stage, written as job results only
//! (no Parquet file, no manifest), and a marker of the shard's stage done.
//!
//! Monte Carlo batches need their case's μ ± κσ bounds, which depend on
//! every spectral job of the case, spread over all shards. A shard of the
//! `mc` stage recomputes those bounds in memory from the stored spectral
//! results ([`spectral::case_bounds`], bit for bit what the reduction
//! computes), so a sharded study runs as two arrays: `spectral`, then `mc`
//! once every spectral shard has finished (`vbi-study slurm` chains them
//! with `afterok`).

use std::collections::{BTreeMap, HashMap};
use std::path::PathBuf;

use super::executor::{Executor, worker_pool};
use super::partition::{Shard, Stage, assign, by_stage, in_stage};
use super::progress::Progress;
use super::provenance::now_rfc3339;
use super::results::Stored;
use super::session::{Role, Session};
use super::spectral;
use super::summary::ShardSummary;
use crate::error::{Error, Result};
use crate::plan::CaseModel;
use crate::store::checkpoint::JobState;
use crate::store::layout;

/// Options of `run --shard`.
#[derive(Debug, Clone)]
pub struct ShardOptions {
    pub out: PathBuf,
    pub threads: usize,
    pub force: bool,
    pub quiet: bool,
    pub yes: bool,
    pub shard: Shard,
    pub stage: Stage,
}

/// Runs shard `opts.shard` of the studies' job graph.
pub fn run_shard(paths: &[PathBuf], opts: &ShardOptions) -> Result<ShardSummary> {
    let session = Session::open(paths, &opts.out, opts.yes, Role::Shard(opts.shard))?;
    let plan = &session.plan;
    let owner = assign(plan, opts.shard.count);
    let mine: Vec<usize> = (0..plan.jobs.len())
        .filter(|&j| owner[j] == opts.shard.index && in_stage(&plan.jobs[j].kind, opts.stage))
        .collect();
    let todo: Vec<usize> = session
        .pending(opts.force)
        .into_iter()
        .filter(|j| mine.binary_search(j).is_ok())
        .collect();
    let mut summary = ShardSummary {
        jobs_graph: plan.jobs.len(),
        jobs_shard: mine.len(),
        jobs_skipped: mine.len() - todo.len(),
        ..Default::default()
    };

    let bars = Progress::for_jobs(plan, &todo, opts.quiet);
    let pool = worker_pool(opts.threads)?;
    let exec = Executor::new(plan, &session.store, &bars, &pool, todo.len());
    let (spectral_todo, mc_todo) = by_stage(plan, &todo);
    exec.run_stage(&spectral_todo, &HashMap::new())?;

    // Bounds of every case this shard has batches of, once per case.
    let stored = Stored {
        jobs: &plan.jobs,
        reader: &session.reader,
    };
    let mut cases: BTreeMap<(usize, usize), Vec<usize>> = BTreeMap::new();
    for &j in &mc_todo {
        cases.entry(plan.jobs[j].owner).or_default().push(j);
    }
    let mut bounds = HashMap::new();
    let mut waiting = Vec::new();
    for (&o, batches) in &cases {
        let cp = &plan.studies[o.0].cases[o.1];
        let CaseModel::Spectral(r) = &cp.model else {
            unreachable!("only spectral cases have Monte Carlo batches")
        };
        let missing = cp
            .reduced_jobs()
            .filter(|&j| !matches!(session.reader.state(&plan.jobs[j].key), JobState::Done(_)))
            .count();
        if missing == 0 {
            let b = pool.install(|| spectral::case_bounds(cp, r, stored))?;
            bounds.insert(o, b);
        } else {
            waiting.push(format!(
                "{} batch(es) of case {}/{} wait for {missing} spectral job(s)",
                batches.len(),
                plan.studies[o.0].study.doc.name,
                cp.case.id
            ));
        }
    }
    let mc_ready: Vec<usize> = mc_todo
        .into_iter()
        .filter(|j| bounds.contains_key(&plan.jobs[*j].owner))
        .collect();
    exec.run_stage(&mc_ready, &bounds)?;
    bars.finish();
    summary.jobs_run = exec.done();
    summary.seconds = session.clock.elapsed().as_secs_f64();
    let (failures, _) = exec.finish();
    if !failures.is_empty() {
        return Err(Error::Solver(failures.join("\n")));
    }
    if !waiting.is_empty() {
        return Err(Error::Usage(format!(
            "shard {}: Monte Carlo batches need every spectral job of their case, and other shards compute those:\n  {}\n\
             run `--stage spectral` on every shard first, then `--stage mc` (`vbi-study slurm` chains the two arrays)",
            opts.shard,
            waiting.join("\n  ")
        )));
    }
    let marker = serde_json::json!({
        "shard": opts.shard.index,
        "count": opts.shard.count,
        "stage": opts.stage.name(),
        "studies": paths.iter().map(|p| p.display().to_string()).collect::<Vec<_>>(),
        "jobs_in_shard": summary.jobs_shard,
        "jobs_computed": summary.jobs_run,
        "jobs_reused": summary.jobs_skipped,
        "finished": now_rfc3339(),
    });
    session.store.staging().write(
        &layout::shard(&opts.out, opts.shard.count, opts.shard.index)
            .join(format!("done-{}.json", opts.stage.name())),
        &serde_json::to_vec_pretty(&marker).expect("a marker serialises"),
    )?;
    Ok(summary)
}
