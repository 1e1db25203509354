//! Building the graph: each case resolved into its model, cut into jobs
//! (the mean, one FRF job per chunk of the frequency grid, Monte Carlo
//! batches; or one history job), each job keyed and costed, and jobs with
//! equal keys merged into one.

use serde_json::{Value, json};
use std::collections::HashMap;

use super::graph::{CaseModel, CasePlan, Plan, StudyPlan};
use super::job::{Job, JobKind};
use super::keys::{frf_parts, history_parts, key_of, mc_parts, mean_parts};
use crate::case::{resolve, resolve_history};
use crate::solve::Method;
use crate::study::{Case, LoadedStudy};

/// Samples per Monte Carlo batch.
pub const MC_BATCH: u64 = 64;
// The kept sample histories (`monte_carlo.paths`) all come from the first batch.
const _: () = assert!(MC_BATCH >= crate::study::MAX_MC_PATHS as u64);

/// Frequencies per FRF chunk: enough lanes for the vector units, small
/// enough that a chunk's state stays in cache and the chunks keep every
/// worker busy. Each chunk streams the whole set of step maps from memory
/// once, so a chunk of 64 frequencies (four 32-lane blocks on AVX-512)
/// reads the maps half as often as one of 32.
pub const FRF_CHUNK: usize = 64;

/// Builds the graph of already loaded and expanded studies.
pub fn build(studies: Vec<(LoadedStudy, Vec<Case>)>) -> Plan {
    let mut jobs = Jobs::default();
    let studies = studies
        .into_iter()
        .enumerate()
        .map(|(si, (study, cases))| {
            let cases = cases
                .into_iter()
                .enumerate()
                .map(|(ci, case)| {
                    let owner = (si, ci);
                    if case.doc.is_deterministic() {
                        deterministic(&mut jobs, &study, owner, case)
                    } else {
                        spectral(&mut jobs, &study, owner, case)
                    }
                })
                .collect();
            StudyPlan { study, cases }
        })
        .collect();
    Plan {
        studies,
        jobs: jobs.list,
    }
}

/// The graph's jobs so far, one per key.
#[derive(Default)]
struct Jobs {
    list: Vec<Job>,
    by_key: HashMap<String, usize>,
}

impl Jobs {
    /// Adds a job of case `case` (at `owner`) with key parts `parts`: its
    /// index, the earlier job's when one has the same key.
    fn add(
        &mut self,
        study: &LoadedStudy,
        owner: (usize, usize),
        case: &Case,
        kind: JobKind,
        parts: Value,
        cost: f64,
    ) -> usize {
        let key = key_of(&parts);
        let labels = json!({ "study": study.doc.name, "case": case.id, "slot": owner.1, "chunk": kind.chunk() });
        *self.by_key.entry(key.clone()).or_insert_with(|| {
            self.list.push(Job {
                key,
                parts,
                kind,
                owner,
                labels,
                cost,
            });
            self.list.len() - 1
        })
    }
}

/// A `moving_forces` or `track.profile` case: one history job.
fn deterministic(
    jobs: &mut Jobs,
    study: &LoadedStudy,
    owner: (usize, usize),
    case: Case,
) -> CasePlan {
    let h = resolve_history(&case.doc);
    let parts = history_parts(&case.doc, &h);
    let cost = (h.grid().len() * h.substeps().max(1) * h.n_dofs()) as f64;
    let main = jobs.add(study, owner, &case, JobKind::History, parts, cost);
    CasePlan {
        case,
        model: CaseModel::Deterministic(h),
        main,
        frf: Vec::new(),
        mc: Vec::new(),
    }
}

/// A spectral case: the mean, its FRF chunks and its Monte Carlo batches.
fn spectral(jobs: &mut Jobs, study: &LoadedStudy, owner: (usize, usize), case: Case) -> CasePlan {
    let r = resolve(&case.doc);
    let steps = (r.schedule.total_substeps() * r.system.n_dofs()) as f64;
    let parts = mean_parts(&case.doc, &r);
    let main = jobs.add(study, owner, &case, JobKind::Mean, parts, steps);
    let order_factor = match r.method {
        Method::Exact => 1.0,
        Method::Perturbation { order } => (order + 1) as f64 * 1.5,
    };
    let frf = r
        .freqs
        .chunks(FRF_CHUNK)
        .into_iter()
        .enumerate()
        .map(|(chunk, range)| {
            let parts = frf_parts(&case.doc, &r, &range);
            let cost = steps * 2.0 * range.len() as f64 * order_factor;
            jobs.add(
                study,
                owner,
                &case,
                JobKind::Frf { chunk, range },
                parts,
                cost,
            )
        })
        .collect();
    let mut mc = Vec::new();
    if let Some(m) = &case.doc.monte_carlo {
        let total = u64::from(m.samples);
        for (batch, start) in (0..total).step_by(MC_BATCH as usize).enumerate() {
            let samples = start..(start + MC_BATCH).min(total);
            let parts = mc_parts(&case.doc, &r, &samples);
            let run_in_steps = (m.run_in / case.doc.time.step).round();
            let cost = (steps
                + run_in_steps * r.schedule.substeps as f64 * r.system.n_dofs() as f64)
                * (samples.end - samples.start) as f64;
            let kind = JobKind::MonteCarlo { batch, samples };
            mc.push(jobs.add(study, owner, &case, kind, parts, cost));
        }
    }
    CasePlan {
        case,
        model: CaseModel::Spectral(r),
        main,
        frf,
        mc,
    }
}
