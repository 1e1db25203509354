//! Sharding a job graph: which jobs shard `I` of `N` runs, and the shard
//! index of a Slurm array task.
//!
//! The graph has two stages. Spectral jobs (mean and FRF chunks) depend on
//! nothing; a Monte Carlo batch counts its samples against its case's
//! μ ± κσ bounds, so it needs every spectral job of that case. Each stage is
//! split on its own (a two-stage Slurm array: the `mc` array starts after
//! the `spectral` array), so both stages keep every shard busy.

use std::cmp::Ordering;
use std::collections::BinaryHeap;
use std::fmt;

use crate::error::{Error, Result};
use crate::plan::{JobKind, Plan};

/// Slurm's default `MaxArraySize` is 1001 (task ids 0…1000).
pub const MAX_SHARDS: usize = 1000;

/// Shard `index` of `count` (0-based, `index < count`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

/// Which jobs of a shard run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Stage {
    /// Mean and FRF jobs.
    Spectral,
    /// Monte Carlo batches (their cases' spectral jobs must exist).
    Mc,
    /// Spectral, then Monte Carlo batches whose cases' spectral jobs all exist.
    All,
}

impl Stage {
    pub fn name(self) -> &'static str {
        match self {
            Stage::Spectral => "spectral",
            Stage::Mc => "mc",
            Stage::All => "all",
        }
    }
}

/// Parses `--shard I/N` (0-based) or `--shard slurm` (from the array task's
/// environment, read through `env`).
pub fn parse(arg: &str, env: impl Fn(&str) -> Option<String>) -> Result<Shard> {
    if arg == "slurm" {
        return from_slurm(env);
    }
    let bad = || {
        Error::Usage(format!(
            "--shard {arg}: expected I/N with 0 ≤ I < N ≤ {MAX_SHARDS} (e.g. --shard 0/4), or `slurm` inside a Slurm array task"
        ))
    };
    let (i, n) = arg.split_once('/').ok_or_else(bad)?;
    let index: usize = i.trim().parse().map_err(|_| bad())?;
    let count: usize = n.trim().parse().map_err(|_| bad())?;
    if count == 0 || count > MAX_SHARDS || index >= count {
        return Err(bad());
    }
    Ok(Shard { index, count })
}

/// The shard of a Slurm array task: `(ID − MIN) / STEP` of `COUNT`, so
/// `--array=1-8` and `--array=0-15:2` give shards 0…7 of 8 (the task id
/// itself is not the index).
pub fn from_slurm(env: impl Fn(&str) -> Option<String>) -> Result<Shard> {
    let var = |name: &str, default: Option<usize>| -> Result<usize> {
        match env(name) {
            Some(v) => v.trim().parse().map_err(|_| {
                Error::Usage(format!(
                    "--shard slurm: {name}={v:?} is not a non-negative integer"
                ))
            }),
            None => default.ok_or_else(|| {
                Error::Usage(format!(
                    "--shard slurm: {name} is not set; it is set inside a Slurm array task \
                     (sbatch --array=…). Outside Slurm use --shard I/N"
                ))
            }),
        }
    };
    let id = var("SLURM_ARRAY_TASK_ID", None)?;
    let min = var("SLURM_ARRAY_TASK_MIN", None)?;
    let count = var("SLURM_ARRAY_TASK_COUNT", None)?;
    let step = var("SLURM_ARRAY_TASK_STEP", Some(1))?.max(1);
    let offset = id.checked_sub(min).filter(|o| o % step == 0);
    match offset.map(|o| o / step) {
        Some(index) if index < count && count <= MAX_SHARDS => Ok(Shard { index, count }),
        _ => Err(Error::Usage(format!(
            "--shard slurm: task {id} of an array starting at {min} with step {step} and {count} task(s) \
             is not one of shards 0…{}; submit the array as --array=0-{}",
            count.saturating_sub(1),
            count.saturating_sub(1)
        ))),
    }
}

/// Whether a job belongs to a stage's partition.
pub fn in_stage(kind: &JobKind, stage: Stage) -> bool {
    match stage {
        Stage::Spectral => !kind.is_monte_carlo(),
        Stage::Mc => kind.is_monte_carlo(),
        Stage::All => true,
    }
}

/// Jobs `jobs` of `plan` by stage: (spectral, Monte Carlo), each in the given order.
pub fn by_stage(plan: &Plan, jobs: &[usize]) -> (Vec<usize>, Vec<usize>) {
    jobs.iter()
        .partition(|&&j| in_stage(&plan.jobs[j].kind, Stage::Spectral))
}

/// The shard of every job of `plan` (indices into `plan.jobs`). Each stage
/// is split on its own by [`balance`], so the assignment depends only on
/// the graph (never on which jobs are done) and every shard agrees on it.
pub fn assign(plan: &Plan, count: usize) -> Vec<usize> {
    let mut out = vec![0; plan.jobs.len()];
    for stage in [Stage::Spectral, Stage::Mc] {
        let ids: Vec<usize> = (0..plan.jobs.len())
            .filter(|&j| in_stage(&plan.jobs[j].kind, stage))
            .collect();
        let items: Vec<(f64, &str)> = ids
            .iter()
            .map(|&j| (plan.jobs[j].cost, plan.jobs[j].key.as_str()))
            .collect();
        for (&j, s) in ids.iter().zip(balance(&items, count)) {
            out[j] = s;
        }
    }
    out
}

/// Longest-processing-time list scheduling: jobs by decreasing cost (ties by
/// key, so the order does not depend on the graph's order), each to the
/// least-loaded shard (ties to the lowest index). Every shard's load is at
/// most the mean load plus the largest job, and at most 4/3 of the best
/// possible makespan (Graham 1969, "Bounds on multiprocessing timing
/// anomalies").
pub fn balance(jobs: &[(f64, &str)], count: usize) -> Vec<usize> {
    #[derive(PartialEq)]
    struct Load(f64, usize);
    impl Eq for Load {}
    impl PartialOrd for Load {
        fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
            Some(self.cmp(other))
        }
    }
    impl Ord for Load {
        // Reversed: BinaryHeap is a max-heap and the least load must come first.
        fn cmp(&self, other: &Self) -> Ordering {
            other.0.total_cmp(&self.0).then(other.1.cmp(&self.1))
        }
    }
    let count = count.max(1);
    let mut order: Vec<usize> = (0..jobs.len()).collect();
    order.sort_by(|&a, &b| {
        jobs[b]
            .0
            .total_cmp(&jobs[a].0)
            .then(jobs[a].1.cmp(jobs[b].1))
    });
    let mut heap: BinaryHeap<Load> = (0..count).map(|s| Load(0.0, s)).collect();
    let mut out = vec![0; jobs.len()];
    for j in order {
        let Load(load, s) = heap.pop().expect("count ≥ 1 shards");
        out[j] = s;
        heap.push(Load(load + jobs[j].0, s));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashMap;

    fn env(vars: &[(&str, &str)]) -> impl Fn(&str) -> Option<String> {
        let m: HashMap<String, String> = vars
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect();
        move |k| m.get(k).cloned()
    }

    fn array(ids: impl Iterator<Item = usize>, min: usize, step: usize) -> Vec<Shard> {
        let ids: Vec<usize> = ids.collect();
        let count = ids.len().to_string();
        ids.iter()
            .map(|id| {
                let (id, min, step) = (id.to_string(), min.to_string(), step.to_string());
                from_slurm(env(&[
                    ("SLURM_ARRAY_TASK_ID", &id),
                    ("SLURM_ARRAY_TASK_MIN", &min),
                    ("SLURM_ARRAY_TASK_STEP", &step),
                    ("SLURM_ARRAY_TASK_COUNT", &count),
                ]))
                .unwrap()
            })
            .collect()
    }

    #[test]
    fn slurm_arrays_map_onto_shards_zero_to_count() {
        let want: Vec<Shard> = (0..8).map(|index| Shard { index, count: 8 }).collect();
        // --array=1-8: task ids 1…8; using the id as the index would skip 0 and overflow at 8.
        assert_eq!(array(1..=8, 1, 1), want);
        // --array=0-15:2: ids 0, 2, …, 14.
        assert_eq!(array((0..=15).step_by(2), 0, 2), want);
        assert_eq!(array(0..8, 0, 1), want);
    }

    #[test]
    fn slurm_env_errors_name_the_variable() {
        let e = from_slurm(env(&[])).unwrap_err().to_string();
        assert!(e.contains("SLURM_ARRAY_TASK_ID is not set"), "{e}");
        let e = from_slurm(env(&[
            ("SLURM_ARRAY_TASK_ID", "3"),
            ("SLURM_ARRAY_TASK_MIN", "0"),
            ("SLURM_ARRAY_TASK_COUNT", "x"),
        ]))
        .unwrap_err()
        .to_string();
        assert!(e.contains("SLURM_ARRAY_TASK_COUNT=\"x\""), "{e}");
        // A task id off the step's grid.
        let e = from_slurm(env(&[
            ("SLURM_ARRAY_TASK_ID", "3"),
            ("SLURM_ARRAY_TASK_MIN", "0"),
            ("SLURM_ARRAY_TASK_STEP", "2"),
            ("SLURM_ARRAY_TASK_COUNT", "8"),
        ]))
        .unwrap_err();
        assert_eq!(e.exit_code(), crate::error::ExitCode::BadInput);
        // STEP is optional (1).
        let s = from_slurm(env(&[
            ("SLURM_ARRAY_TASK_ID", "5"),
            ("SLURM_ARRAY_TASK_MIN", "2"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
        ]))
        .unwrap();
        assert_eq!(s, Shard { index: 3, count: 4 });
    }

    #[test]
    fn shard_arguments_parse_or_say_what_is_valid() {
        let none = |_: &str| None;
        assert_eq!(parse("2/4", none).unwrap(), Shard { index: 2, count: 4 });
        for bad in ["4/4", "1/0", "a/4", "3", "-1/4", "0/1001", ""] {
            let e = parse(bad, none).unwrap_err();
            assert!(e.to_string().contains("expected I/N"), "{bad}: {e}");
            assert_eq!(e.exit_code(), crate::error::ExitCode::BadInput);
        }
    }

    #[test]
    fn balance_is_deterministic_complete_and_balanced_by_cost() {
        // Costs spread over three orders of magnitude, like FRF chunks next to MC batches.
        let keys: Vec<String> = (0..97).map(|i| format!("k{i:03}")).collect();
        let jobs: Vec<(f64, &str)> = keys
            .iter()
            .enumerate()
            .map(|(i, k)| {
                (
                    1.0 + ((i * 37) % 101) as f64 * if i % 5 == 0 { 10.0 } else { 1.0 },
                    k.as_str(),
                )
            })
            .collect();
        for n in [1, 2, 4, 7, 97, 150] {
            let a = balance(&jobs, n);
            assert_eq!(a, balance(&jobs, n), "deterministic");
            // The input order does not matter: the same job goes to the same shard.
            let mut rev = jobs.clone();
            rev.reverse();
            let b = balance(&rev, n);
            for i in 0..jobs.len() {
                assert_eq!(a[i], b[jobs.len() - 1 - i]);
            }
            assert!(
                a.iter().all(|&s| s < n),
                "each job in exactly one valid shard"
            );
            let mut load = vec![0.0; n];
            for (j, &s) in a.iter().enumerate() {
                load[s] += jobs[j].0;
            }
            let total: f64 = jobs.iter().map(|j| j.0).sum();
            let biggest = jobs.iter().map(|j| j.0).fold(0.0, f64::max);
            let max = load.iter().copied().fold(0.0, f64::max);
            assert!(
                max <= total / n as f64 + biggest + 1e-9,
                "n = {n}: {load:?}"
            );
            // Round-robin by count, the naive split, is worse here.
            if n == 4 {
                let mut rr = vec![0.0; n];
                for (j, job) in jobs.iter().enumerate() {
                    rr[j % n] += job.0;
                }
                let rr_max = rr.iter().copied().fold(0.0, f64::max);
                assert!(max < rr_max, "LPT {max} vs round-robin {rr_max}");
                assert!(max <= 1.01 * total / n as f64, "{load:?}");
            }
        }
    }
}
