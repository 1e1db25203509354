//! `run --shard`: one shard's jobs of a stage, written as job results only
//! (no Parquet file, no manifest); and what `merge` says when jobs are
//! missing.
//!
//! Monte Carlo batches need their case's μ ± κσ bounds, which depend on
//! every spectral job of the case, spread over all shards. A shard of the
//! `mc` stage recomputes those bounds in memory from the stored spectral
//! results ([`reduce::case_bounds`], bit for bit what the reduction
//! computes), so a sharded study runs as two arrays: `spectral`, then `mc`
//! once every spectral shard has finished (`vbi-study slurm` chains them
//! with `afterok`).

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};
use std::sync::atomic::Ordering;
use std::time::Instant;

use super::shard::{self, Shard, Stage};
use super::{Executor, execute, load_all, now_rfc3339, pending, reduce};
use crate::error::{Error, Result};
use crate::plan::{self, JobKind, Plan};
use crate::store::checkpoint::JobState;
use crate::store::lock::{Access, lock};
use crate::store::{Checkpoints, layout};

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

/// The folder of shard `s`'s own files.
pub fn shard_dir(out: &Path, s: Shard) -> PathBuf {
    layout::shard(out, s.count, s.index)
}

/// Runs shard `opts.shard` of the studies' job graph.
pub fn run_shard(paths: &[PathBuf], opts: &ShardOptions) -> Result<ShardSummary> {
    let t0 = Instant::now();
    let loaded = load_all(paths, opts.yes)?;
    for w in super::load_warnings(&loaded) {
        eprintln!("warning: {w}");
    }
    std::fs::create_dir_all(&opts.out).map_err(|e| {
        Error::io(
            format!("creating the output folder {}", opts.out.display()),
            e,
        )
    })?;
    let _shared = lock(&layout::lock(&opts.out), &opts.out, Access::Shared)?;
    let dir = shard_dir(&opts.out, opts.shard);
    // Two copies of one shard (a requeued task overlapping its first run)
    // would clear each other's staging folder.
    let _own = lock(&dir.join("lock"), &opts.out, Access::Exclusive)?;
    let store = Checkpoints::open_shard(&layout::vbi(&opts.out), &dir)?;
    let reader = store.reader();
    let plan = plan::build(loaded);
    let owner = shard::assign(&plan, opts.shard.count);
    let mine: Vec<usize> = (0..plan.jobs.len())
        .filter(|&j| {
            owner[j] == opts.shard.index && shard::in_stage(&plan.jobs[j].kind, opts.stage)
        })
        .collect();
    let (all_todo, notes) = pending(&plan, &reader, opts.force);
    for n in &notes {
        eprintln!("note: {n}");
    }
    let todo: Vec<usize> = all_todo
        .into_iter()
        .filter(|j| mine.binary_search(j).is_ok())
        .collect();
    let mut summary = ShardSummary {
        jobs_graph: plan.jobs.len(),
        jobs_shard: mine.len(),
        jobs_skipped: mine.len() - todo.len(),
        ..Default::default()
    };

    let bars = super::progress_for(&plan, &todo, opts.quiet);
    let pool = super::worker_pool(opts.threads)?;
    let (mc_todo, spectral_todo): (Vec<usize>, Vec<usize>) = todo
        .iter()
        .partition(|&&j| matches!(plan.jobs[j].kind, JobKind::MonteCarlo { .. }));
    let exec = Executor::new(&plan, &store, &bars);
    pool.install(|| {
        exec.run_all(&spectral_todo, |job, cp, maps| {
            execute::run_case_job(&job.kind, cp, maps)
        })
    });
    exec.stop_if_interrupted(todo.len())?;
    exec.stop_on_io_failure()?;

    // Bounds of every case this shard has batches of, once per case.
    let mut cases: BTreeMap<(usize, usize), Vec<usize>> = BTreeMap::new();
    for &j in &mc_todo {
        cases.entry(plan.jobs[j].owner).or_default().push(j);
    }
    let mut bounds = HashMap::new();
    let mut waiting = Vec::new();
    for (&o, batches) in &cases {
        let cp = &plan.studies[o.0].cases[o.1];
        let spectral = std::iter::once(cp.mean).chain(cp.frf.iter().copied());
        let missing = spectral
            .filter(|&j| !matches!(reader.state(&plan.jobs[j].key), JobState::Done(_)))
            .count();
        if missing == 0 {
            let b = pool.install(|| reduce::case_bounds(cp, &plan.jobs, &reader))?;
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
    pool.install(|| {
        exec.run_all(&mc_ready, |job, cp, _| {
            let JobKind::MonteCarlo { batch, samples } = &job.kind else {
                unreachable!("only Monte Carlo jobs are ready here")
            };
            let b = &bounds[&job.owner];
            execute::run_mc_job(
                samples.clone(),
                cp.spectral(),
                &b.lower,
                &b.upper,
                execute::paths_kept(cp, *batch),
                &cp.case.id,
            )
        })
    });
    exec.stop_if_interrupted(todo.len())?;
    exec.stop_on_io_failure()?;
    bars.finish();
    summary.jobs_run = exec.done.load(Ordering::SeqCst);
    summary.seconds = t0.elapsed().as_secs_f64();
    let failures = exec.failures.into_inner().expect("workers have stopped");
    if !failures.is_empty() {
        return Err(Error::Solver(
            failures
                .into_iter()
                .map(|f| f.1.to_string())
                .collect::<Vec<_>>()
                .join("\n"),
        ));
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
    store.staging().write(
        &dir.join(format!("done-{}.json", opts.stage.name())),
        &serde_json::to_vec_pretty(&marker).expect("a marker serialises"),
    )?;
    Ok(summary)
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
    let args = format!(
        "{} --out {}",
        paths
            .iter()
            .map(|p| crate::slurm::shell_quote(&p.display().to_string()))
            .collect::<Vec<_>>()
            .join(" "),
        crate::slurm::shell_quote(&out.display().to_string())
    );
    let describe = |j: usize| {
        let job = &plan.jobs[j];
        let cp = &plan.studies[job.owner.0].cases[job.owner.1];
        let what = match &job.kind {
            JobKind::Mean => "mean".to_string(),
            JobKind::Frf { chunk, .. } => format!("frf chunk {chunk}"),
            JobKind::MonteCarlo { batch, .. } => format!("mc batch {batch}"),
            JobKind::History => "history".to_string(),
        };
        format!(
            "{what} of {}/{}",
            plan.studies[job.owner.0].study.doc.name, cp.case.id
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
        let owner = shard::assign(plan, count);
        let mut groups: BTreeMap<(bool, usize), Vec<usize>> = BTreeMap::new();
        for &j in missing {
            let mc = matches!(plan.jobs[j].kind, JobKind::MonteCarlo { .. });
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
