//! The job graph of a set of studies.
//!
//! Per case: one mean job (moving static loads on smooth track) and one FRF
//! job per chunk of the frequency grid (a contiguous slice solved
//! together); then a reduction that assembles EPSD, σ and bounds, and the
//! writes. Every job has a content key: the SHA-256 of a canonical JSON of
//! the resolved parameters it depends on, the program version and the
//! key-format version. Jobs with equal keys are one job, so sibling cases
//! that differ only in track class, safety factor or `bounds_sigma` share
//! their FRF solves (those only rescale or shift the result).

use serde_json::{Value, json};
use std::ops::Range;

use crate::case::{HistoryCase, ResolvedCase, resolve, resolve_history};
use crate::solve::Method;
use crate::store::sha256_hex;
use crate::study::{Case, LoadedStudy, StudyDoc};

/// Bumped whenever the meaning of a key's parts or of a stored result
/// changes, or its bits (4: the RK4 kernel uses fused multiply–adds; 5: the
/// exact solve runs through tabulated step maps, the same results to
/// rounding but not the same bits, so a resumed run must not mix them with
/// format 4's; 6: the maps cover strides of several output intervals, and
/// Monte Carlo samples are tabulated by a chirp-z transform, both again the
/// same to rounding only; 7: the maps' inner output rows are composed in a
/// fixed order of their own, in natural coordinates for the perturbation
/// series, where nalgebra handed products of more than five rows to
/// matrixmultiply's run-time chosen kernel: rounding again; 8: the
/// perturbation series' maps cover six output intervals instead of four,
/// rounding again, the exact solve's bits unchanged; 9: the maps carry the
/// track input at a stride's Chebyshev nodes instead of its stage times
/// and are composed from pieces of strides of 16 (exact) and 12 (series)
/// intervals: σ within 1e-13 (exact) and 1.3e-12 (series) of each
/// output's peak, rounding again; 10: the series' convergence figures are
/// maxima over every fourth output time, and its maps sum the order terms
/// before composing the rows between: σ within 5.1e-13 of itself, the
/// exact solve's bits unchanged).
pub const KEY_FORMAT: u32 = 10;

/// Samples per Monte Carlo batch.
pub const MC_BATCH: u64 = 64;
// The kept sample histories (`monte_carlo.paths`) all come from the first batch.
const _: () = assert!(MC_BATCH >= crate::study::MAX_MC_PATHS as u64);

/// Frequencies per FRF chunk: enough lanes for the vector units, small
/// enough that a chunk's state stays in cache and the chunks keep every
/// worker busy. Each chunk streams the whole set of step maps from memory
/// once: 64 frequencies (four 32-lane blocks on AVX-512) instead of 32
/// took the paper case's perturbation run from 0.96–1.08 s to 0.88–1.00 s
/// on a 2-core Xeon (BENCHMARKS.md, session 12).
pub const FRF_CHUNK: usize = 64;

/// What a job computes.
#[derive(Debug, Clone, PartialEq)]
pub enum JobKind {
    Mean,
    Frf {
        chunk: usize,
        range: Range<usize>,
    },
    /// A batch of Monte Carlo samples; runs after its case's spectral
    /// results exist (it counts samples outside their bounds).
    MonteCarlo {
        batch: usize,
        samples: Range<u64>,
    },
    /// The whole deterministic history of a `moving_forces` or `track.profile` case.
    History,
}

impl JobKind {
    pub fn name(&self) -> &'static str {
        match self {
            JobKind::Mean => "mean",
            JobKind::Frf { .. } => "frf",
            JobKind::MonteCarlo { .. } => "mc",
            JobKind::History => "history",
        }
    }
}

/// One job of the graph.
#[derive(Debug, Clone)]
pub struct Job {
    pub key: String,
    pub parts: Value,
    pub kind: JobKind,
    /// The first case that needs the job: `(study, case)` indices.
    pub owner: (usize, usize),
    /// Human-readable origin, stored in the record.
    pub labels: Value,
    /// Estimated cost (arbitrary units, proportional to flops).
    pub cost: f64,
}

/// A case with its resolved model and the jobs it needs.
#[derive(Debug, Clone)]
pub struct CasePlan {
    pub case: Case,
    /// The spectral model (`None` for a deterministic case).
    pub resolved: Option<ResolvedCase>,
    /// The deterministic model (`None` for a spectral case).
    pub history: Option<HistoryCase>,
    /// Index into [`Plan::jobs`]: the mean job, or a deterministic case's history job.
    pub mean: usize,
    /// Indices into [`Plan::jobs`], in frequency order.
    pub frf: Vec<usize>,
    /// Monte Carlo batches, in sample order (empty without `monte_carlo`).
    pub mc: Vec<usize>,
}

impl CasePlan {
    /// The resolved spectral case; only called on spectral cases.
    pub fn spectral(&self) -> &ResolvedCase {
        self.resolved
            .as_ref()
            .expect("spectral code paths run on spectral cases only")
    }

    /// What the user should know before the work starts.
    pub fn warnings(&self) -> &[String] {
        self.resolved.as_ref().map_or(&[], |r| &r.warnings)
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

/// Canonical JSON (serde_json's maps are sorted) → hex SHA-256.
pub fn key_of(parts: &Value) -> String {
    sha256_hex(
        serde_json::to_string(parts)
            .expect("JSON values serialise")
            .as_bytes(),
    )
}

/// What each output observes, for a job key: its entry without `name`
/// (names label results; they do not change them).
fn output_targets(doc: &StudyDoc) -> Vec<Value> {
    doc.outputs
        .iter()
        .map(|o| {
            let mut v = serde_json::to_value(o).expect("outputs serialise");
            v.as_object_mut().map(|m| m.remove("name"));
            v
        })
        .collect()
}

fn common_parts(doc: &StudyDoc, r: &ResolvedCase) -> Value {
    let targets = output_targets(doc);
    let mut parts = json!({
        "key_format": KEY_FORMAT,
        "program": env!("CARGO_PKG_VERSION"),
        "vehicle": doc.vehicle,
        "bridge": doc.bridge,
        "speed": doc.speed,
        "time": doc.time,
        "substeps": r.schedule.substeps,
        "outputs": targets,
    });
    // Only when present, so that the keys of single-vehicle studies stay as they were.
    if let Some(train) = &doc.train {
        parts["train"] = json!(train);
    }
    parts
}

fn mean_parts(doc: &StudyDoc, r: &ResolvedCase) -> Value {
    let mut p = common_parts(doc, r);
    p["job"] = json!("mean");
    p["gravity"] = json!(doc.gravity);
    p
}

fn frf_parts(doc: &StudyDoc, r: &ResolvedCase, range: &Range<usize>) -> Value {
    let mut p = common_parts(doc, r);
    p["job"] = json!("frf");
    p["method"] = match r.method {
        Method::Exact => json!("exact"),
        Method::Perturbation { order } => json!({ "perturbation": order }),
    };
    p["frequency"] = json!(doc.frequency);
    p["chunk"] = json!([range.start, range.end]);
    p["spectrum_shape"] = r.spectrum.shape_key();
    p["epsd_stride"] = json!(r.epsd_stride);
    p
}

fn mc_parts(doc: &StudyDoc, r: &ResolvedCase, samples: &Range<u64>) -> Value {
    let mut p = common_parts(doc, r);
    p["job"] = json!("mc");
    p["gravity"] = json!(doc.gravity);
    // The bounds that samples are counted against depend on all of these.
    p["frequency"] = json!(doc.frequency);
    p["track"] = json!(doc.track);
    p["bounds_sigma"] = json!(doc.bounds_sigma);
    p["method"] = json!(doc.solver);
    p["monte_carlo"] = json!(doc.monte_carlo);
    p["samples"] = json!([samples.start, samples.end]);
    // Results with per-sample extremes (`peak_max`, `peak_min`).
    p["mc_result"] = json!(2);
    p
}

fn history_parts(doc: &StudyDoc, h: &HistoryCase) -> Value {
    let targets = output_targets(doc);
    let mut p = json!({
        "key_format": KEY_FORMAT,
        "program": env!("CARGO_PKG_VERSION"),
        "job": "history",
        "bridge": doc.bridge,
        "speed": doc.speed,
        "time": doc.time,
        "outputs": targets,
    });
    match h {
        HistoryCase::MovingForces(m) => {
            p["offsets"] = json!(m.offsets);
            p["loads"] = json!(m.loads);
        }
        HistoryCase::Profile(pc) => {
            let t = doc.track();
            // The profile by content, not by path: moving the folder keeps the key.
            p["profile_sha256"] = json!(t.resolved.as_ref().map(|r| &r.sha256));
            p["run_in"] = json!(pc.run_in);
            p["substeps"] = json!(pc.schedule.substeps);
            p["gravity"] = json!(doc.gravity);
            p["vehicle"] = json!(doc.vehicle);
            if let Some(train) = &doc.train {
                p["train"] = json!(train);
            }
        }
    }
    p
}

/// Builds the graph of already loaded and expanded studies.
pub fn build(studies: Vec<(LoadedStudy, Vec<Case>)>) -> Plan {
    let mut jobs: Vec<Job> = Vec::new();
    let mut by_key: std::collections::HashMap<String, usize> = Default::default();
    let mut add = |job: Job| -> usize {
        *by_key.entry(job.key.clone()).or_insert_with(|| {
            jobs.push(job);
            jobs.len() - 1
        })
    };
    let mut plans = Vec::new();
    for (si, (study, cases)) in studies.into_iter().enumerate() {
        let mut case_plans = Vec::new();
        for (ci, case) in cases.into_iter().enumerate() {
            if case.doc.is_deterministic() {
                let h = resolve_history(&case.doc);
                let parts = history_parts(&case.doc, &h);
                let cost = (h.grid().len() * h.substeps().max(1) * h.n_dofs()) as f64;
                let job = add(Job {
                    key: key_of(&parts),
                    parts,
                    kind: JobKind::History,
                    owner: (si, ci),
                    labels: json!({ "study": study.doc.name, "case": case.id, "slot": ci, "chunk": null }),
                    cost,
                });
                case_plans.push(CasePlan {
                    case,
                    resolved: None,
                    history: Some(h),
                    mean: job,
                    frf: Vec::new(),
                    mc: Vec::new(),
                });
                continue;
            }
            let r = resolve(&case.doc);
            let steps = (r.schedule.total_substeps() * r.system.n_dofs()) as f64;
            let labels = |chunk: Option<usize>| json!({ "study": study.doc.name, "case": case.id, "slot": ci, "chunk": chunk });
            let parts = mean_parts(&case.doc, &r);
            let mean = add(Job {
                key: key_of(&parts),
                parts,
                kind: JobKind::Mean,
                owner: (si, ci),
                labels: labels(None),
                cost: steps,
            });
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
                    add(Job {
                        key: key_of(&parts),
                        parts,
                        kind: JobKind::Frf { chunk, range },
                        owner: (si, ci),
                        labels: labels(Some(chunk)),
                        cost,
                    })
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
                    mc.push(add(Job {
                        key: key_of(&parts),
                        parts,
                        kind: JobKind::MonteCarlo { batch, samples },
                        owner: (si, ci),
                        labels: json!({ "study": study.doc.name, "case": case.id, "slot": ci, "chunk": batch }),
                        cost,
                    }));
                }
            }
            case_plans.push(CasePlan {
                case,
                resolved: Some(r),
                history: None,
                mean,
                frf,
                mc,
            });
        }
        plans.push(StudyPlan {
            study,
            cases: case_plans,
        });
    }
    Plan {
        studies: plans,
        jobs,
    }
}

/// Which top-level parts differ between two key-part objects (for "why
/// would this job re-run").
pub fn changed_parts(old: &Value, new: &Value) -> Vec<String> {
    let (Some(o), Some(n)) = (old.as_object(), new.as_object()) else {
        return vec!["everything".into()];
    };
    let mut keys: Vec<&String> = o.keys().chain(n.keys()).collect();
    keys.sort();
    keys.dedup();
    keys.into_iter()
        .filter(|k| o.get(*k) != n.get(*k))
        .map(|k| k.to_string())
        .collect()
}
