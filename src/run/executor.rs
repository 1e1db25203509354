//! Running a run's jobs on its rayon pool, a stage at a time: largest first, each result
//! saved as it finishes, the step maps of a case tabulated once and shared
//! by its FRF jobs, and a stop that lets the jobs in flight finish — on
//! Ctrl-C, or on a failure to save (a solver failure stops only its job).

use rayon::prelude::*;
use std::collections::{HashMap, HashSet};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, OnceLock};
use std::time::Instant;

use super::interrupt;
use super::job::{self, Inputs};
use super::progress::Progress;
use super::provenance::record_of;
use super::spectral::Bounds;
use crate::error::{Error, Result};
use crate::plan::{Job, JobKind, Plan};
use crate::solve::StepMaps;
use crate::store::Checkpoints;

/// Threads to use: `--jobs`, else `SLURM_CPUS_PER_TASK`, else all cores.
pub fn default_threads() -> usize {
    std::env::var("SLURM_CPUS_PER_TASK")
        .ok()
        .and_then(|v| v.trim().parse::<usize>().ok())
        .filter(|&n| n > 0)
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
}

/// The rayon pool of a run.
pub fn worker_pool(threads: usize) -> Result<rayon::ThreadPool> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads.max(1))
        .build()
        .map_err(|e| Error::Usage(format!("cannot start {threads} worker threads: {e}")))
}

/// The step maps of a case, tabulated by the first of its FRF jobs to
/// need them and shared by the others.
type SharedMaps = Arc<OnceLock<Option<StepMaps>>>;

/// Runs a run's jobs on its pool, stage by stage, saving each result as it finishes.
pub struct Executor<'a> {
    plan: &'a Plan,
    store: &'a Checkpoints,
    bars: &'a Progress,
    pool: &'a rayon::ThreadPool,
    /// The run's jobs in all stages, for the count of those left on a stop.
    total: usize,
    done: AtomicUsize,
    timings: Mutex<HashMap<usize, f64>>,
    failures: Mutex<Vec<(usize, Error)>>,
    /// Per owner case: its maps and how many of its FRF jobs have yet to
    /// finish (the maps are dropped with the last, so a sweep holds the
    /// maps of the cases in progress only).
    maps: Mutex<HashMap<(usize, usize), (SharedMaps, usize)>>,
}

impl<'a> Executor<'a> {
    pub fn new(
        plan: &'a Plan,
        store: &'a Checkpoints,
        bars: &'a Progress,
        pool: &'a rayon::ThreadPool,
        total: usize,
    ) -> Self {
        Executor {
            plan,
            store,
            bars,
            pool,
            total,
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

    /// Runs the jobs of a stage, then stops the run (an error) if a stop
    /// was requested or a result could not be saved. A Monte Carlo batch
    /// counts its samples against its owner case's entry in `bounds`.
    pub fn run_stage(
        &self,
        jobs: &[usize],
        bounds: &HashMap<(usize, usize), Bounds>,
    ) -> Result<()> {
        self.pool.install(|| self.run_all(jobs, bounds));
        self.stop_if_interrupted()?;
        self.stop_on_io_failure()
    }

    /// Runs `jobs` (largest first, for balance; a case's FRF jobs next to
    /// each other, so few cases hold maps at once) until all are done, a
    /// stop is requested, or a job fails to save (then no new job starts).
    fn run_all(&self, jobs: &[usize], bounds: &HashMap<(usize, usize), Bounds>) {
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
            let cp = self.plan.owner(job);
            let t = Instant::now();
            let shared = self.maps_of(job);
            let inputs = Inputs {
                maps: shared
                    .as_ref()
                    .and_then(|m| m.get_or_init(|| job::maps(cp)).as_ref()),
                bounds: bounds.get(&job.owner),
            };
            let result = job::run(job, cp, inputs);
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

    /// Whether job `j` has a result: done before this run (not in `todo`), or now.
    pub fn available(&self, todo: &HashSet<usize>, j: usize) -> bool {
        !todo.contains(&j)
            || self
                .timings
                .lock()
                .expect("no panic holding timings")
                .contains_key(&j)
    }

    /// Jobs finished by this executor.
    pub fn done(&self) -> usize {
        self.done.load(Ordering::SeqCst)
    }

    /// Stops the run if a result could not be saved.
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

    /// Stops the run if Ctrl-C asked for it, saying how many jobs are left.
    fn stop_if_interrupted(&self) -> Result<()> {
        if interrupt::requested() {
            self.bars.finish();
            let done = self.done();
            return Err(Error::Interrupted {
                done,
                left: self.total - done,
            });
        }
        Ok(())
    }

    /// The solver failures' messages, and each finished job's time (s), once the workers stopped.
    pub fn finish(self) -> (Vec<String>, HashMap<usize, f64>) {
        let failures = self.failures.into_inner().expect("workers have stopped");
        let timings = self.timings.into_inner().expect("workers have stopped");
        (
            failures.into_iter().map(|f| f.1.to_string()).collect(),
            timings,
        )
    }
}
