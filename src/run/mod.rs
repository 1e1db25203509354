//! `vbi-study run`: load and check every study, build the job graph, run
//! the unfinished jobs on rayon workers, reduce each case to its Parquet
//! files and write the manifest. Resumable: finished jobs are checkpoints.

pub mod execute;
pub mod history;
pub mod interrupt;
pub mod progress;
pub mod reduce;
pub mod shard;
pub mod sharded;

use rayon::prelude::*;
use std::collections::HashMap;
use std::fs::{self, File};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, OnceLock};
use std::time::{Instant, SystemTime};

use crate::error::{Error, Result};
use crate::plan::{self, Job, JobKind, Plan};
use crate::solve::{Method, StepMaps};
use crate::store::checkpoint::{JobRecord, JobState, ReadOnly};
use crate::store::lock::Access;
use crate::store::manifest::{self, Manifest};
use crate::store::{self, Checkpoints, layout};
use crate::study::{self, Case, LoadedStudy};

/// Cases above which a sweep needs `--yes`.
pub const MAX_CASES_WITHOUT_YES: usize = 10_000;

/// Options of `run` (and the parts `plan` shares).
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

/// What a run did, for the end-of-run summary.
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

/// Evaluates a case's `checks` on its result files and writes `checks.parquet`.
fn checks_of(
    cp: &plan::CasePlan,
    study_dir: &Path,
    staging: &crate::store::Staging,
) -> Result<Option<(reduce::WrittenFile, Vec<crate::checks::CheckRow>)>> {
    if cp.case.doc.checks.is_none() {
        return Ok(None);
    }
    let rows = crate::checks::evaluate_case(
        &cp.case.doc,
        &cp.spectral().system.static_loads,
        &study_dir.join(&cp.case.id),
    )?;
    let meta = reduce::case_metadata(
        cp,
        vec![(
            "bounds_sigma".into(),
            crate::study::format_number(cp.spectral().bounds_sigma),
        )],
    );
    let table = crate::checks::table(&rows, &cp.case.id, &cp.case.sweep, meta);
    let file = reduce::write_table(study_dir, cp, "checks.parquet", table, staging)?;
    Ok(Some((file, rows)))
}

/// Loads, validates and expands every study before any work.
pub fn load_all(paths: &[PathBuf], yes: bool) -> Result<Vec<(LoadedStudy, Vec<Case>)>> {
    let max = if yes {
        usize::MAX
    } else {
        MAX_CASES_WITHOUT_YES
    };
    let mut out = Vec::new();
    let mut names: HashMap<String, PathBuf> = HashMap::new();
    for p in paths {
        let s = study::load(p)?;
        if let Some(other) = names.insert(s.doc.name.clone(), p.clone()) {
            return Err(Error::Usage(format!(
                "{} and {} both have `name: {}`; each study writes to its own folder, so names must differ",
                other.display(),
                p.display(),
                s.doc.name
            )));
        }
        let cases = study::expand(&s, max)?;
        out.push((s, cases));
    }
    Ok(out)
}

/// The studies' and cases' warnings, sorted, each once.
fn load_warnings(loaded: &[(LoadedStudy, Vec<Case>)]) -> Vec<String> {
    let mut out: Vec<String> = loaded
        .iter()
        .flat_map(|(s, cases)| {
            s.warnings
                .iter()
                .chain(cases.iter().flat_map(|c| &c.warnings))
                .cloned()
        })
        .collect();
    out.sort();
    out.dedup();
    out
}

/// Threads to use: `--jobs`, else `SLURM_CPUS_PER_TASK`, else all cores.
pub fn default_threads() -> usize {
    std::env::var("SLURM_CPUS_PER_TASK")
        .ok()
        .and_then(|v| v.trim().parse::<usize>().ok())
        .filter(|&n| n > 0)
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
}

/// Takes the lock of an output folder, or says who holds it.
fn lock(dir: &Path) -> Result<File> {
    store::lock::lock(&layout::lock(dir), dir, Access::Exclusive)
}

pub(crate) fn now_rfc3339() -> String {
    humantime::format_rfc3339_millis(SystemTime::now()).to_string()
}

/// Jobs that must run, with the reason of each re-run.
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

/// Runs studies end to end.
pub fn run(paths: &[PathBuf], opts: &RunOptions) -> Result<Summary> {
    let t0 = Instant::now();
    let started = now_rfc3339();
    let loaded = load_all(paths, opts.yes)?;
    let mut summary = Summary {
        studies: loaded.len(),
        cases: loaded.iter().map(|s| s.1.len()).sum(),
        ..Default::default()
    };
    summary.warnings = load_warnings(&loaded);
    for w in &summary.warnings {
        eprintln!("warning: {w}");
    }

    fs::create_dir_all(&opts.out).map_err(|e| {
        Error::io(
            format!("creating the output folder {}", opts.out.display()),
            e,
        )
    })?;
    let _lock = lock(&opts.out)?;
    let store = Checkpoints::open(&layout::vbi(&opts.out))?;
    let reader = store.reader();
    let plan = plan::build(loaded);
    let mut resolution_warnings: Vec<&String> = plan
        .studies
        .iter()
        .flat_map(|s| s.cases.iter().flat_map(|c| c.warnings()))
        .collect();
    resolution_warnings.sort();
    resolution_warnings.dedup();
    for w in resolution_warnings {
        eprintln!("warning: {w}");
    }
    let (todo, notes) = pending(&plan, &reader, opts.force);
    for n in &notes {
        eprintln!("note: {n}");
    }
    if opts.merge && !todo.is_empty() {
        return Err(sharded::missing_jobs(&plan, &todo, paths, &opts.out));
    }
    summary.jobs_total = plan.jobs.len();
    summary.jobs_skipped = plan.jobs.len() - todo.len();

    let bars = progress_for(&plan, &todo, opts.quiet);
    let pool = worker_pool(opts.threads)?;
    let is_mc = |j: &usize| matches!(plan.jobs[*j].kind, JobKind::MonteCarlo { .. });
    let (mc_todo, spectral_todo): (Vec<usize>, Vec<usize>) = todo.iter().copied().partition(is_mc);
    let exec = Executor::new(&plan, &store, &bars);

    // Phase 1: mean and FRF jobs.
    pool.install(|| {
        exec.run_all(&spectral_todo, |job, cp, maps| {
            execute::run_case_job(&job.kind, cp, maps)
        })
    });
    exec.stop_if_interrupted(todo.len())?;
    exec.stop_on_io_failure()?;

    // Reduce every case whose jobs all have results.
    let todo_set: std::collections::HashSet<usize> = todo.iter().copied().collect();
    let mut outcomes: Vec<Vec<Option<reduce::CaseOutcome>>> = Vec::new();
    for sp in &plan.studies {
        let study_dir = opts.out.join(&sp.study.doc.name);
        let reduced: Vec<Result<Option<reduce::CaseOutcome>>> = pool.install(|| {
            sp.cases
                .par_iter()
                .map(|cp| {
                    let mut needs = std::iter::once(cp.mean).chain(cp.frf.iter().copied());
                    if !needs.all(|j| exec.available(&todo_set, j)) {
                        return Ok(None);
                    }
                    if cp.history.is_some() {
                        return history::reduce_case(
                            cp,
                            &plan.jobs,
                            &reader,
                            &study_dir,
                            store.staging(),
                        )
                        .map(Some);
                    }
                    reduce::reduce_case(cp, &plan.jobs, &reader, &study_dir, store.staging())
                        .map(Some)
                })
                .collect()
        });
        outcomes.push(reduced.into_iter().collect::<Result<_>>()?);
    }

    // Phase 2: Monte Carlo batches, counted against their case's bounds.
    let bounds_of = |job: &Job| {
        outcomes[job.owner.0][job.owner.1]
            .as_ref()
            .map(|o| &o.bounds)
    };
    let mc_ready: Vec<usize> = mc_todo
        .into_iter()
        .filter(|&j| bounds_of(&plan.jobs[j]).is_some())
        .collect();
    pool.install(|| {
        exec.run_all(&mc_ready, |job, cp, _| {
            let JobKind::MonteCarlo { batch, samples } = &job.kind else {
                unreachable!("phase 2 runs Monte Carlo jobs only")
            };
            let b = bounds_of(job).expect("filtered above");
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
    let have: std::collections::HashSet<usize> = (0..plan.jobs.len())
        .filter(|&j| exec.available(&todo_set, j))
        .collect();
    let mut failures = exec.failures.into_inner().expect("workers have stopped");
    let timings = exec.timings.into_inner().expect("workers have stopped");
    let mut solver_errors: Vec<String> = failures.drain(..).map(|f| f.1.to_string()).collect();

    for (si, (sp, study_outcomes)) in plan.studies.iter().zip(outcomes).enumerate() {
        let study_dir = opts.out.join(&sp.study.doc.name);
        let mut cases_info = Vec::new();
        let mut study_warnings = sp.study.warnings.clone();
        for (ci, (cp, outcome)) in sp.cases.iter().zip(study_outcomes).enumerate() {
            let Some(mut outcome) = outcome else { continue };
            if !cp.mc.is_empty() && cp.mc.iter().all(|j| have.contains(j)) {
                let (files, notes) =
                    reduce::reduce_mc(cp, &plan.jobs, &reader, &study_dir, store.staging())?;
                outcome.files.extend(files);
                outcome.mc_notes = notes;
            }
            let checks = checks_of(cp, &study_dir, store.staging())?;
            if let Some((file, rows)) = checks {
                outcome.files.push(file);
                summary.checks.push(crate::checks::render(
                    &sp.study.doc.name,
                    &cp.case.id,
                    &rows,
                ));
                outcome.checks = rows;
            }
            for w in &outcome.warnings {
                bars.println(&format!("warning: {w}"));
            }
            if cp.resolved.as_ref().is_some_and(|r| r.strict) && !outcome.warnings.is_empty() {
                solver_errors.push(format!(
                    "case {}: the perturbation series diverges and `solver.strict` is set",
                    cp.case.id
                ));
            }
            study_warnings.extend(cp.case.warnings.iter().cloned());
            study_warnings.extend(outcome.warnings.iter().cloned());
            cases_info.push(case_info(&plan, &reader, &timings, (si, ci), cp, outcome));
        }
        study_warnings.sort();
        study_warnings.dedup();
        let manifest = Manifest {
            manifest_format: 1,
            study: manifest::StudyInfo {
                name: sp.study.doc.name.clone(),
                path: sp.study.path.display().to_string(),
                sha256: sp.study.sha256.clone(),
            },
            program: manifest::Program::this(),
            run: manifest::RunInfo {
                threads: opts.threads,
                started: started.clone(),
                finished: now_rfc3339(),
                jobs_computed: summary.jobs_run,
                jobs_reused: summary.jobs_skipped,
            },
            warnings: study_warnings,
            cases: cases_info,
        };
        store
            .staging()
            .write(&layout::manifest(&study_dir), &manifest.to_json())?;
        summary.study_dirs.push(study_dir);
    }
    summary.seconds = t0.elapsed().as_secs_f64();
    if !solver_errors.is_empty() {
        return Err(Error::Solver(solver_errors.join("\n")));
    }
    Ok(summary)
}

/// The step maps of a case, tabulated by the first of its FRF jobs to
/// need them and shared by the others.
type SharedMaps = Arc<OnceLock<Option<StepMaps>>>;

/// Runs jobs on the current rayon pool, saving each result as it finishes.
struct Executor<'a> {
    plan: &'a Plan,
    store: &'a Checkpoints,
    bars: &'a progress::Progress,
    done: AtomicUsize,
    timings: Mutex<HashMap<usize, f64>>,
    failures: Mutex<Vec<(usize, Error)>>,
    /// Per owner case: its maps and how many of its FRF jobs have yet to
    /// finish (the maps are dropped with the last, so a sweep holds the
    /// maps of the cases in progress only).
    maps: Mutex<HashMap<(usize, usize), (SharedMaps, usize)>>,
}

impl<'a> Executor<'a> {
    fn new(plan: &'a Plan, store: &'a Checkpoints, bars: &'a progress::Progress) -> Self {
        Executor {
            plan,
            store,
            bars,
            done: AtomicUsize::new(0),
            timings: Mutex::new(HashMap::new()),
            failures: Mutex::new(Vec::new()),
            maps: Mutex::new(HashMap::new()),
        }
    }

    /// The shared maps of FRF job `job`'s case (`None` for other jobs),
    /// counting the job as a user until [`Self::release_maps`].
    fn maps_of(&self, job: &Job) -> Option<SharedMaps> {
        let all = self.maps.lock().expect("no panic holding the maps");
        all.get(&job.owner)
            .filter(|_| matches!(job.kind, JobKind::Frf { .. }))
            .map(|(m, _)| m.clone())
    }

    /// Counts one of `job`'s case's FRF jobs as finished with the maps.
    fn release_maps(&self, job: &Job) {
        if !matches!(job.kind, JobKind::Frf { .. }) {
            return;
        }
        let mut all = self.maps.lock().expect("no panic holding the maps");
        if let Some((_, users)) = all.get_mut(&job.owner) {
            *users -= 1;
            if *users == 0 {
                all.remove(&job.owner);
            }
        }
    }

    /// Runs `jobs` (largest first, for balance; a case's FRF jobs next to
    /// each other, so few cases hold maps at once) until all are done, a
    /// stop is requested, or a job fails (then no new job starts). `work`
    /// gets the job's case's step maps for an exact FRF job when the case
    /// takes them ([`crate::solve::maps_for`]).
    fn run_all(
        &self,
        jobs: &[usize],
        work: impl Fn(&Job, &plan::CasePlan, Option<&StepMaps>) -> Result<crate::store::Blob> + Sync,
    ) {
        let is_frf = |j: usize| matches!(self.plan.jobs[j].kind, JobKind::Frf { .. });
        // Sort key: an FRF job takes its case's largest chunk cost, so the
        // smaller last chunk stays with its case.
        let mut group_cost: HashMap<(usize, usize), f64> = HashMap::new();
        {
            let mut maps = self.maps.lock().expect("no panic holding the maps");
            for &j in jobs.iter().filter(|&&j| is_frf(j)) {
                let job = &self.plan.jobs[j];
                let c = group_cost.entry(job.owner).or_insert(0.0);
                *c = c.max(job.cost);
                maps.entry(job.owner)
                    .or_insert_with(|| (Arc::new(OnceLock::new()), 0))
                    .1 += 1;
            }
        }
        let key = |j: usize| {
            let job = &self.plan.jobs[j];
            match is_frf(j) {
                true => (group_cost[&job.owner], Some(job.owner)),
                false => (job.cost, None),
            }
        };
        let mut order = jobs.to_vec();
        order.sort_by(|&a, &b| {
            let (ka, kb) = (key(a), key(b));
            kb.0.total_cmp(&ka.0).then(ka.1.cmp(&kb.1))
        });
        order.par_iter().for_each(|&j| {
            // A solver failure stops only its own job; an I/O failure (disk
            // full, folder gone) stops every job not yet started.
            let job = &self.plan.jobs[j];
            if interrupt::requested() || self.io_failure().is_some() {
                self.release_maps(job);
                return;
            }
            let cp = &self.plan.studies[job.owner.0].cases[job.owner.1];
            let t = Instant::now();
            let shared = self.maps_of(job);
            let maps = shared.as_ref().and_then(|m| {
                m.get_or_init(|| {
                    let r = cp.spectral();
                    crate::solve::maps_for(
                        &r.system,
                        &r.schedule,
                        &r.observables(),
                        r.method,
                        &r.freqs.hz,
                        true,
                    )
                })
                .as_ref()
            });
            let result = work(job, cp, maps);
            self.release_maps(job);
            let result = result.and_then(|blob| {
                let seconds = t.elapsed().as_secs_f64();
                self.store.save(record_of(job, seconds), &blob)?;
                Ok(seconds)
            });
            match result {
                Ok(seconds) => {
                    self.timings
                        .lock()
                        .expect("no panic holding timings")
                        .insert(j, seconds);
                    self.done.fetch_add(1, Ordering::SeqCst);
                    self.bars.job_done(job.owner);
                }
                Err(e) => self
                    .failures
                    .lock()
                    .expect("no panic holding failures")
                    .push((j, e)),
            }
        });
    }

    /// The first failure that is not the solver's (the run must stop).
    fn io_failure(&self) -> Option<String> {
        self.failures
            .lock()
            .expect("no panic holding failures")
            .iter()
            .find(|(_, e)| !matches!(e, Error::Solver(_)))
            .map(|(_, e)| e.to_string())
    }

    /// Whether job `j` has a result: done before this run, or now.
    fn available(&self, todo: &std::collections::HashSet<usize>, j: usize) -> bool {
        !todo.contains(&j)
            || self
                .timings
                .lock()
                .expect("no panic holding timings")
                .contains_key(&j)
    }

    fn stop_on_io_failure(&self) -> Result<()> {
        match self.io_failure() {
            Some(e) => {
                self.bars.finish();
                Err(Error::io(
                    "saving job results (jobs that finished are kept: free space or fix the folder, then run again to resume)",
                    std::io::Error::other(e),
                ))
            }
            None => Ok(()),
        }
    }

    fn stop_if_interrupted(&self, total: usize) -> Result<()> {
        if interrupt::requested() {
            self.bars.finish();
            let done = self.done.load(Ordering::SeqCst);
            return Err(Error::Interrupted {
                done,
                left: total - done,
            });
        }
        Ok(())
    }
}

fn record_of(job: &Job, seconds: f64) -> JobRecord {
    JobRecord {
        key: job.key.clone(),
        kind: job.kind.name().into(),
        labels: job.labels.clone(),
        parts: job.parts.clone(),
        result_sha256: String::new(),
        result_bytes: 0,
        seconds,
        finished_at: now_rfc3339(),
    }
}

fn case_info(
    plan: &Plan,
    reader: &ReadOnly,
    timings: &HashMap<usize, f64>,
    owner: (usize, usize),
    cp: &plan::CasePlan,
    outcome: reduce::CaseOutcome,
) -> manifest::CaseInfo {
    let jobs = std::iter::once(cp.mean)
        .chain(cp.frf.iter().copied())
        .chain(cp.mc.iter().copied())
        .map(|j| {
            let job = &plan.jobs[j];
            let (seconds, status) = match timings.get(&j) {
                Some(s) if job.owner == owner => (*s, manifest::JobStatus::Computed),
                _ => (
                    match reader.state(&job.key) {
                        JobState::Done(rec) => rec.seconds,
                        _ => 0.0,
                    },
                    manifest::JobStatus::Reused,
                ),
            };
            manifest::JobInfo {
                kind: job.kind.name().into(),
                chunk: match &job.kind {
                    JobKind::Frf { chunk, .. } => Some(*chunk),
                    JobKind::MonteCarlo { batch, .. } => Some(*batch),
                    JobKind::Mean | JobKind::History => None,
                },
                key: job.key.clone(),
                seconds,
                status,
            }
        })
        .collect();
    let solver = match &cp.history {
        Some(h) => history::solver_info(h),
        None => spectral_solver_info(cp.spectral(), &outcome),
    };
    manifest::CaseInfo {
        id: cp.case.id.clone(),
        sweep: cp.case.sweep.iter().cloned().collect(),
        parameters: serde_json::to_value(&cp.case.doc).expect("a study document serialises"),
        solver,
        checks: outcome.checks,
        warnings: outcome
            .warnings
            .into_iter()
            .chain(outcome.mc_notes)
            .collect(),
        files: outcome
            .files
            .into_iter()
            .map(|f| manifest::FileInfo {
                path: f.path,
                sha256: f.sha256,
                rows: f.rows,
                bytes: f.bytes,
            })
            .collect(),
        jobs,
    }
}

fn spectral_solver_info(
    r: &crate::case::ResolvedCase,
    outcome: &reduce::CaseOutcome,
) -> manifest::SolverInfo {
    let (method, order) = match r.method {
        Method::Exact => ("exact".to_string(), None),
        Method::Perturbation { order } => ("perturbation".to_string(), Some(order)),
    };
    {
        manifest::SolverInfo {
            method,
            order,
            strict: r.strict,
            substeps: r.schedule.substeps,
            internal_step_s: r.schedule.grid.step / r.schedule.substeps as f64,
            integrator: "classical RK4 on a crossing-aware grid".into(),
            convergence_every_s: order
                .map(|_| crate::solve::perturbation::TERMS_EVERY as f64 * r.schedule.grid.step),
            convergence: outcome
                .convergence
                .iter()
                .map(|b| manifest::BandInfo {
                    output: r.outputs[b.output].name.clone(),
                    lo_hz: b.lo_hz,
                    hi_hz: b.hi_hz,
                    ratios: b.ratios.clone(),
                    diverging: b.diverging,
                })
                .collect(),
        }
    }
}

/// Re-exported for `plan`/`status`, which read without locking.
pub fn reader_of(out: &Path) -> ReadOnly {
    Checkpoints::inspect(&layout::vbi(out))
}

/// Progress bars for the jobs `todo` of `plan`: one per study, counted per case.
pub(crate) fn progress_for(plan: &Plan, todo: &[usize], quiet: bool) -> progress::Progress {
    let mut per_study = vec![0u64; plan.studies.len()];
    let mut per_case: HashMap<(usize, usize), (String, u64)> = HashMap::new();
    for &j in todo {
        let owner = plan.jobs[j].owner;
        per_study[owner.0] += 1;
        let id = plan.studies[owner.0].cases[owner.1].case.id.clone();
        per_case.entry(owner).or_insert((id, 0)).1 += 1;
    }
    let studies: Vec<(String, u64)> = plan
        .studies
        .iter()
        .zip(&per_study)
        .map(|(s, n)| (s.study.doc.name.clone(), *n))
        .collect();
    progress::Progress::new(quiet, &studies, per_case)
}

/// The rayon pool of a run.
pub(crate) fn worker_pool(threads: usize) -> Result<rayon::ThreadPool> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads.max(1))
        .build()
        .map_err(|e| Error::Usage(format!("cannot start {threads} worker threads: {e}")))
}
