//! `vbi-study run` and `merge`: every job of the studies' graph on this
//! machine — the spectral jobs, the reduction of every case whose jobs all
//! have results, the Monte Carlo batches counted against those cases'
//! bounds, their reduction and the checks — then each study's manifest.
//! A merge computes nothing: it reduces the results a sharded run left.

use rayon::prelude::*;
use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};

use super::deterministic;
use super::executor::{Executor, worker_pool};
use super::merge;
use super::monte_carlo;
use super::outcome::CaseOutcome;
use super::progress::Progress;
use super::provenance::{self, RunFacts};
use super::session::{Role, Session};
use super::spectral::{self, Bounds};
use super::summary::Summary;
use crate::checks;
use crate::error::{Error, Result};
use crate::plan::{CaseModel, CasePlan, Job};
use crate::store::checkpoint::ReadOnly;
use crate::store::{Staging, layout};

/// Options of `run` and `merge`.
#[derive(Debug, Clone)]
pub struct RunOptions {
    pub out: PathBuf,
    pub threads: usize,
    pub force: bool,
    pub quiet: bool,
    pub yes: bool,
    /// `merge`: compute nothing; every job must already have a result
    /// (written by the shards of a sharded run), else say which are missing.
    pub merge: bool,
}

/// Runs studies end to end.
pub fn run(paths: &[PathBuf], opts: &RunOptions) -> Result<Summary> {
    if opts.merge {
        merge::check_has_results(&opts.out)?;
    }
    let session = Session::open(paths, &opts.out, opts.yes, Role::Whole)?;
    session.print_model_warnings();
    let todo = session.pending(opts.force);
    let plan = &session.plan;
    if opts.merge && !todo.is_empty() {
        return Err(merge::missing_jobs(plan, &todo, paths, &opts.out));
    }
    let mut summary = Summary {
        studies: plan.studies.len(),
        cases: plan.studies.iter().map(|s| s.cases.len()).sum(),
        jobs_total: plan.jobs.len(),
        jobs_skipped: plan.jobs.len() - todo.len(),
        warnings: session.warnings.clone(),
        ..Default::default()
    };

    let bars = Progress::for_jobs(plan, &todo, opts.quiet);
    let pool = worker_pool(opts.threads)?;
    let (mc_todo, spectral_todo): (Vec<usize>, Vec<usize>) = todo
        .iter()
        .partition(|&&j| plan.jobs[j].kind.is_monte_carlo());
    let exec = Executor::new(plan, &session.store, &bars);

    // Stage 1: mean and FRF jobs.
    pool.install(|| exec.run_all(&spectral_todo, &HashMap::new()));
    exec.stop_if_interrupted(todo.len())?;
    exec.stop_on_io_failure()?;

    // Reduce every case whose jobs all have results.
    let todo_set: HashSet<usize> = todo.iter().copied().collect();
    let staging = session.store.staging();
    let mut outcomes: Vec<Vec<Option<CaseOutcome>>> = Vec::new();
    let mut bounds: HashMap<(usize, usize), Bounds> = HashMap::new();
    for (si, sp) in plan.studies.iter().enumerate() {
        let study_dir = opts.out.join(&sp.study.doc.name);
        let reduced = pool.install(|| {
            sp.cases
                .par_iter()
                .map(|cp| {
                    if !cp.reduced_jobs().all(|j| exec.available(&todo_set, j)) {
                        return Ok(None);
                    }
                    reduce(cp, &plan.jobs, &session.reader, &study_dir, staging).map(Some)
                })
                .collect::<Vec<_>>()
        });
        let mut study = Vec::new();
        for (ci, r) in reduced.into_iter().enumerate() {
            study.push(r?.map(|(outcome, b)| {
                if let Some(b) = b {
                    bounds.insert((si, ci), b);
                }
                outcome
            }));
        }
        outcomes.push(study);
    }

    // Stage 2: Monte Carlo batches, counted against their case's bounds.
    let mc_ready: Vec<usize> = mc_todo
        .into_iter()
        .filter(|&j| bounds.contains_key(&plan.jobs[j].owner))
        .collect();
    pool.install(|| exec.run_all(&mc_ready, &bounds));
    exec.stop_if_interrupted(todo.len())?;
    exec.stop_on_io_failure()?;
    bars.finish();
    summary.jobs_run = exec.done();
    let have: HashSet<usize> = (0..plan.jobs.len())
        .filter(|&j| exec.available(&todo_set, j))
        .collect();
    let (mut solver_errors, timings) = exec.finish();

    let facts = RunFacts {
        started: &session.started,
        threads: opts.threads,
        jobs_computed: summary.jobs_run,
        jobs_reused: summary.jobs_skipped,
    };
    for (si, (sp, study_outcomes)) in plan.studies.iter().zip(outcomes).enumerate() {
        let study_dir = opts.out.join(&sp.study.doc.name);
        let mut cases_info = Vec::new();
        let mut study_warnings = sp.study.warnings.clone();
        for (ci, (cp, outcome)) in sp.cases.iter().zip(study_outcomes).enumerate() {
            let Some(mut outcome) = outcome else { continue };
            if let CaseModel::Spectral(r) = &cp.model {
                let reader = &session.reader;
                if !cp.mc.is_empty() && cp.mc.iter().all(|j| have.contains(j)) {
                    let (files, notes) =
                        monte_carlo::reduce(cp, r, &plan.jobs, reader, &study_dir, staging)?;
                    outcome.files.extend(files);
                    outcome.mc_notes = notes;
                }
                if let Some((file, rows)) = spectral::checks(cp, r, &study_dir, staging)? {
                    outcome.files.push(file);
                    summary
                        .checks
                        .push(checks::render(&sp.study.doc.name, &cp.case.id, &rows));
                    outcome.checks = rows;
                }
            }
            for w in &outcome.warnings {
                bars.println(&format!("warning: {w}"));
            }
            if strict_and_diverging(cp, &outcome) {
                solver_errors.push(format!(
                    "case {}: the perturbation series diverges and `solver.strict` is set",
                    cp.case.id
                ));
            }
            study_warnings.extend(cp.case.warnings.iter().cloned());
            study_warnings.extend(outcome.warnings.iter().cloned());
            cases_info.push(provenance::case_info(
                plan,
                &session.reader,
                &timings,
                (si, ci),
                cp,
                outcome,
            ));
        }
        study_warnings.sort();
        study_warnings.dedup();
        let manifest = provenance::manifest(sp, &facts, study_warnings, cases_info);
        staging.write(&layout::manifest(&study_dir), &manifest.to_json())?;
        summary.study_dirs.push(study_dir);
    }
    summary.seconds = session.clock.elapsed().as_secs_f64();
    if !solver_errors.is_empty() {
        return Err(Error::Solver(solver_errors.join("\n")));
    }
    Ok(summary)
}

/// Reduces case `cp` by its model; a spectral case with Monte Carlo
/// batches also gives the bounds they count against.
fn reduce(
    cp: &CasePlan,
    jobs: &[Job],
    reader: &ReadOnly,
    study_dir: &Path,
    staging: &Staging,
) -> Result<(CaseOutcome, Option<Bounds>)> {
    match &cp.model {
        CaseModel::Spectral(r) => spectral::reduce(cp, r, jobs, reader, study_dir, staging),
        CaseModel::Deterministic(h) => {
            deterministic::reduce(cp, h, jobs, reader, study_dir, staging).map(|o| (o, None))
        }
    }
}

/// Whether the case's perturbation series diverges and `solver.strict` makes that an error.
fn strict_and_diverging(cp: &CasePlan, outcome: &CaseOutcome) -> bool {
    matches!(&cp.model, CaseModel::Spectral(r) if r.strict) && !outcome.warnings.is_empty()
}
