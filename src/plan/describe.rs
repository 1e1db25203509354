//! `vbi-study plan`: the job graph against an output folder — per case its
//! model's size and its jobs, which are done, shared with another case, or
//! would run, and why a job whose result exists under an older key would
//! re-run (the key parts that changed).

use std::collections::HashMap;
use std::fmt::Write;
use std::path::Path;

use super::graph::{CaseModel, CasePlan, Plan};
use super::job::{Job, JobKind};
use super::keys::changed_parts;
use super::pending::pending;
use crate::store::checkpoint::{Checkpoints, JobRecord, JobState, ReadOnly};
use crate::store::layout;

/// The listing of `plan` against output folder `out`.
pub fn describe(plan: &Plan, out: &Path) -> String {
    let reader = Checkpoints::inspect(&layout::vbi(out));
    let records = reader.records();
    let by_slot: HashMap<String, &JobRecord> = records
        .iter()
        .map(|r| (slot(&r.kind, &r.labels), r))
        .collect();
    let earlier = Earlier { reader, by_slot };
    let (todo, _) = pending(plan, &earlier.reader, false);
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{} stud{}, {} jobs in the graph, {} to run, {} done (output folder {})",
        plan.studies.len(),
        if plan.studies.len() == 1 { "y" } else { "ies" },
        plan.jobs.len(),
        todo.len(),
        plan.jobs.len() - todo.len(),
        out.display()
    );
    for (si, sp) in plan.studies.iter().enumerate() {
        let _ = writeln!(
            s,
            "\nstudy {} ({}): {} case(s)",
            sp.study.doc.name,
            sp.study.path.display(),
            sp.cases.len()
        );
        for (ci, cp) in sp.cases.iter().enumerate() {
            case_lines(plan, (si, ci), cp, &earlier, &mut s);
        }
    }
    s
}

/// A job of the same study, case position and chunk run before: the
/// closest earlier version of a job whose key is new.
fn slot(kind: &str, labels: &serde_json::Value) -> String {
    format!(
        "{kind}|{}|{}|{}",
        labels["study"], labels["slot"], labels["chunk"]
    )
}

/// What the output folder holds: results, and the records by slot.
struct Earlier<'a> {
    reader: ReadOnly,
    by_slot: HashMap<String, &'a JobRecord>,
}

/// The lines of case `cp` at `owner`.
fn case_lines(
    plan: &Plan,
    owner: (usize, usize),
    cp: &CasePlan,
    earlier: &Earlier,
    s: &mut String,
) {
    let r = match &cp.model {
        CaseModel::Deterministic(h) => {
            let status = match earlier.reader.state(&plan.jobs[cp.main].key) {
                JobState::Done(_) => "done",
                _ => "will run",
            };
            let _ = writeln!(
                s,
                "  case {}: deterministic history, {} DOFs, {} output times × {} substeps: {status}",
                cp.case.id,
                h.n_dofs(),
                h.grid().len(),
                h.substeps()
            );
            return;
        }
        CaseModel::Spectral(r) => r,
    };
    let _ = writeln!(
        s,
        "  case {}: {} DOFs, {} output times × {} substeps, {} frequencies in {} chunks",
        cp.case.id,
        r.system.n_dofs(),
        r.schedule.grid.len(),
        r.schedule.substeps,
        r.freqs.len(),
        cp.frf.len()
    );
    // (group, index within the group, description, status)
    let mut lines: Vec<(&str, usize, String, String)> = Vec::new();
    for j in cp.jobs() {
        let job = &plan.jobs[j];
        let (group, index, what) = match &job.kind {
            JobKind::Mean | JobKind::History => (job.kind.name(), 0, job.kind.to_string()),
            JobKind::Frf { chunk, range } => (
                "frf chunks",
                *chunk,
                format!(
                    "{} ({:.3}–{:.3} Hz)",
                    job.kind,
                    r.freqs.hz[range.start],
                    r.freqs.hz[range.end - 1]
                ),
            ),
            JobKind::MonteCarlo { batch, samples } => (
                "mc batches",
                *batch,
                format!(
                    "{} (samples {}–{})",
                    job.kind,
                    samples.start,
                    samples.end - 1
                ),
            ),
        };
        let status = if job.owner != owner {
            format!(
                "shared with case {} (identical job, computed once)",
                plan.owner(job).case.id
            )
        } else {
            status(job, earlier)
        };
        lines.push((group, index, what, status));
    }
    // Consecutive jobs of a group with the same status share one line.
    let mut i = 0;
    while i < lines.len() {
        let mut k = i + 1;
        while k < lines.len() && lines[k].0 == lines[i].0 && lines[k].3 == lines[i].3 {
            k += 1;
        }
        if k - i > 1 {
            let _ = writeln!(
                s,
                "    {} {}–{}: {}",
                lines[i].0,
                lines[i].1,
                lines[k - 1].1,
                lines[i].3
            );
        } else {
            let _ = writeln!(s, "    {}: {}", lines[i].2, lines[i].3);
        }
        i = k;
    }
}

/// Whether a case's own job is done, and if not why it would run.
fn status(job: &Job, earlier: &Earlier) -> String {
    match earlier.reader.state(&job.key) {
        JobState::Done(_) => "done".to_string(),
        JobState::Corrupt(why) => format!("will re-run: {why}"),
        JobState::Missing => match earlier.by_slot.get(&slot(job.kind.name(), &job.labels)) {
            Some(old) => format!(
                "will re-run: changed since the last run: {}",
                changed_parts(&old.parts, &job.parts).join(", ")
            ),
            None => "will run: not run yet".to_string(),
        },
    }
}
