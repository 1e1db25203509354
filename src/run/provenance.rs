//! What a run records of its work: each finished job's record, and each
//! study's manifest — its cases with their solver, jobs (timed or reused)
//! and files.

use std::collections::HashMap;
use std::time::SystemTime;

use super::deterministic;
use super::outcome::CaseOutcome;
use super::spectral;
use crate::plan::{CaseModel, CasePlan, Job, Plan, StudyPlan};
use crate::store::checkpoint::{JobRecord, JobState, ReadOnly};
use crate::store::manifest::{CaseInfo, JobInfo, JobStatus, Manifest, Program, RunInfo, StudyInfo};

/// Now, as written in records and manifests.
pub fn now_rfc3339() -> String {
    humantime::format_rfc3339_millis(SystemTime::now()).to_string()
}

/// The record of `job`, finished now after `seconds` (the store fills in
/// the result's hash and size).
pub fn record_of(job: &Job, seconds: f64) -> JobRecord {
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

/// How a run that started at `started` on `threads` threads went.
pub struct RunFacts<'a> {
    pub started: &'a str,
    pub threads: usize,
    pub jobs_computed: usize,
    pub jobs_reused: usize,
}

/// The manifest of study `sp`, whose reduced cases are `cases` and whose
/// warnings are `warnings`.
pub fn manifest(
    sp: &StudyPlan,
    run: &RunFacts,
    warnings: Vec<String>,
    cases: Vec<CaseInfo>,
) -> Manifest {
    Manifest {
        manifest_format: 1,
        study: StudyInfo {
            name: sp.study.doc.name.clone(),
            path: sp.study.path.display().to_string(),
            sha256: sp.study.sha256.clone(),
        },
        program: Program::this(),
        run: RunInfo {
            threads: run.threads,
            started: run.started.to_string(),
            finished: now_rfc3339(),
            jobs_computed: run.jobs_computed,
            jobs_reused: run.jobs_reused,
        },
        warnings,
        cases,
    }
}

/// The manifest entry of case `cp` (at `owner`): its jobs, timed from
/// `timings` when this run computed them for this case, else from their
/// records, and what its reduction produced.
pub fn case_info(
    plan: &Plan,
    reader: &ReadOnly,
    timings: &HashMap<usize, f64>,
    owner: (usize, usize),
    cp: &CasePlan,
    outcome: CaseOutcome,
) -> CaseInfo {
    let jobs = cp
        .jobs()
        .map(|j| {
            let job = &plan.jobs[j];
            let (seconds, status) = match timings.get(&j) {
                Some(s) if job.owner == owner => (*s, JobStatus::Computed),
                _ => (
                    match reader.state(&job.key) {
                        JobState::Done(rec) => rec.seconds,
                        _ => 0.0,
                    },
                    JobStatus::Reused,
                ),
            };
            JobInfo {
                kind: job.kind.name().into(),
                chunk: job.kind.chunk(),
                key: job.key.clone(),
                seconds,
                status,
            }
        })
        .collect();
    let solver = match &cp.model {
        CaseModel::Spectral(r) => spectral::solver_info(r, &outcome.convergence),
        CaseModel::Deterministic(h) => deterministic::solver_info(h),
    };
    CaseInfo {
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
        files: outcome.files,
        jobs,
        model: Some(crate::overview::overview(&cp.model, cp.case.doc.time.end)),
    }
}
