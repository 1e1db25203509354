//! The graph's shape: studies, their cases with the model each is solved
//! with, and each case's jobs as indices into the graph's one list of jobs
//! (a job shared by several cases is listed once).

use std::iter;

use super::job::Job;
use crate::case::{HistoryCase, ResolvedCase};
use crate::study::{Case, LoadedStudy};

/// The model a case is solved with.
#[derive(Debug, Clone)]
// Both models are large and a plan holds one per case: boxing either saves nothing.
#[allow(clippy::large_enum_variant)]
pub enum CaseModel {
    /// Random track irregularity: a mean, FRF chunks and Monte Carlo batches.
    Spectral(ResolvedCase),
    /// `moving_forces` or `track.profile`: one history job.
    Deterministic(HistoryCase),
}

impl CaseModel {
    /// What the user should know before the work starts.
    pub fn warnings(&self) -> &[String] {
        match self {
            CaseModel::Spectral(r) => &r.warnings,
            CaseModel::Deterministic(_) => &[],
        }
    }

    /// `(name, unit)` of every output, in study order.
    pub fn output_units(&self) -> Vec<(String, &'static str)> {
        match self {
            CaseModel::Spectral(r) => r.outputs.iter().map(|o| (o.name.clone(), o.unit)).collect(),
            CaseModel::Deterministic(h) => h.outputs(),
        }
    }
}

/// A case with its model and the jobs it needs.
#[derive(Debug, Clone)]
pub struct CasePlan {
    pub case: Case,
    pub model: CaseModel,
    /// Index into [`Plan::jobs`] of the case's main job: the mean response
    /// of a spectral case, the whole history of a deterministic one (its
    /// only job).
    pub main: usize,
    /// FRF chunks, in frequency order (empty for a deterministic case).
    pub frf: Vec<usize>,
    /// Monte Carlo batches, in sample order (empty without `monte_carlo`).
    pub mc: Vec<usize>,
}

impl CasePlan {
    /// The jobs whose results the case's reduction reads: all but its
    /// Monte Carlo batches.
    pub fn reduced_jobs(&self) -> impl Iterator<Item = usize> + '_ {
        iter::once(self.main).chain(self.frf.iter().copied())
    }

    /// Every job of the case: main, FRF chunks, Monte Carlo batches.
    pub fn jobs(&self) -> impl Iterator<Item = usize> + '_ {
        self.reduced_jobs().chain(self.mc.iter().copied())
    }
}

/// A study and its cases.
#[derive(Debug, Clone)]
pub struct StudyPlan {
    pub study: LoadedStudy,
    pub cases: Vec<CasePlan>,
}

/// The whole graph.
#[derive(Debug, Clone)]
pub struct Plan {
    pub studies: Vec<StudyPlan>,
    pub jobs: Vec<Job>,
}

impl Plan {
    /// The case that owns job `job`.
    pub fn owner(&self, job: &Job) -> &CasePlan {
        &self.studies[job.owner.0].cases[job.owner.1]
    }
}
