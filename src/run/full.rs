//! `vbi-study run` and `merge`: every job of the studies' graph on this
//! machine — the spectral jobs, the reduction of every case whose jobs all
//! have results, the Monte Carlo batches counted against those cases'
//! bounds, their reduction and the checks — then each study's manifest.
//! A merge computes nothing: it reduces the results a sharded run left.

use rayon::prelude::*;
use std::collections::{HashMap, HashSet};
use std::path::PathBuf;

use super::deterministic;
use super::executor::{Executor, worker_pool};
use super::files::StudyFolder;
use super::merge;
use super::monte_carlo;
use super::outcome::CaseOutcome;
use super::partition::by_stage;
use super::progress::Progress;
use super::provenance::{self, RunFacts};
use super::results::Stored;
use super::session::{Role, Session};
use super::spectral::{self, Bounds};
use super::summary::Summary;
use crate::case::ResolvedCase;
use crate::checks;
use crate::error::{Error, Result};
use crate::plan::{CaseModel, CasePlan};
use crate::store::layout;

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
    let stored = Stored {
        jobs: &plan.jobs,
        reader: &session.reader,
    };
    let staging = session.store.staging();

    let bars = Progress::for_jobs(plan, &todo, opts.quiet);
    let pool = worker_pool(opts.threads)?;
    let exec = Executor::new(plan, &session.store, &bars, &pool, todo.len());
    let (spectral_todo, mc_todo) = by_stage(plan, &todo);
    exec.run_stage(&spectral_todo, &HashMap::new())?;

    // Reduce every case whose jobs all have results.
    let todo_set: HashSet<usize> = todo.iter().copied().collect();
    let mut outcomes: Vec<Vec<Option<CaseOutcome>>> = Vec::new();
    let mut bounds: HashMap<(usize, usize), Bounds> = HashMap::new();
    for (si, sp) in plan.studies.iter().enumerate() {
        let folder = StudyFolder::of(&opts.out, sp, staging);
        // Every case is reduced before the first failure (in case order) stops the run.
        let reduced = pool.install(|| {
            sp.cases
                .par_iter()
                .map(|cp| {
                    let ready = cp.reduced_jobs().all(|j| exec.available(&todo_set, j));
                    ready.then(|| reduce(cp, stored, &folder)).transpose()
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

    // Monte Carlo batches, counted against their case's bounds.
    let mc_ready: Vec<usize> = mc_todo
        .into_iter()
        .filter(|&j| bounds.contains_key(&plan.jobs[j].owner))
        .collect();
    exec.run_stage(&mc_ready, &bounds)?;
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
        let folder = StudyFolder::of(&opts.out, sp, staging);
        let mut cases_info = Vec::new();
        let mut study_warnings = sp.study.warnings.clone();
        for (ci, (cp, outcome)) in sp.cases.iter().zip(study_outcomes).enumerate() {
            let Some(mut outcome) = outcome else { continue };
            if let CaseModel::Spectral(r) = &cp.model {
                let mc_done = !cp.mc.is_empty() && cp.mc.iter().all(|j| have.contains(j));
                if complete(cp, r, &mut outcome, mc_done, stored, &folder)? {
                    let table = checks::render(&sp.study.doc.name, &cp.case.id, &outcome.checks);
                    summary.checks.push(table);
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
            let info =
                provenance::case_info(plan, &session.reader, &timings, (si, ci), cp, outcome);
            cases_info.push(info);
        }
        study_warnings.sort();
        study_warnings.dedup();
        let manifest = provenance::manifest(sp, &facts, study_warnings, cases_info);
        staging.write(&layout::manifest(&folder.dir), &manifest.to_json())?;
        summary.study_dirs.push(folder.dir);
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
    stored: Stored,
    folder: &StudyFolder,
) -> Result<(CaseOutcome, Option<Bounds>)> {
    match &cp.model {
        CaseModel::Spectral(r) => spectral::reduce(cp, r, stored, folder),
        CaseModel::Deterministic(h) => {
            deterministic::reduce(cp, h, stored, folder).map(|o| (o, None))
        }
    }
}

/// Adds to a reduced spectral case what needs the later stages: its Monte
/// Carlo files when `mc_done` (every batch has a result), then its checks
/// (which read them); whether the case has checks.
fn complete(
    cp: &CasePlan,
    r: &ResolvedCase,
    outcome: &mut CaseOutcome,
    mc_done: bool,
    stored: Stored,
    folder: &StudyFolder,
) -> Result<bool> {
    if mc_done {
        let (files, notes) = monte_carlo::reduce(cp, r, stored, folder)?;
        outcome.files.extend(files);
        outcome.mc_notes = notes;
    }
    let Some((file, rows)) = spectral::checks(cp, r, folder)? else {
        return Ok(false);
    };
    outcome.files.push(file);
    outcome.checks = rows;
    Ok(true)
}

/// Whether the case's perturbation series diverges and `solver.strict` makes that an error.
fn strict_and_diverging(cp: &CasePlan, outcome: &CaseOutcome) -> bool {
    matches!(&cp.model, CaseModel::Spectral(r) if r.strict) && !outcome.warnings.is_empty()
}
