//! Progress bars (indicatif): one per study with job counts, ETA and
//! throughput, and one per case while its jobs run. Hidden when stderr is
//! not a terminal or with `--quiet`, so logs and CI output stay clean.

use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::collections::HashMap;
use std::io::IsTerminal;
use std::sync::Mutex;

use crate::plan::Plan;

/// The bars of one run.
pub struct Progress {
    multi: MultiProgress,
    studies: Vec<ProgressBar>,
    cases: Mutex<HashMap<(usize, usize), (ProgressBar, u64)>>,
    /// Pending jobs per case (the case's bar length).
    case_totals: HashMap<(usize, usize), u64>,
    case_names: HashMap<(usize, usize), String>,
}

impl Progress {
    /// The bars of the jobs `todo` of `plan`: one per study, counted per case.
    pub fn for_jobs(plan: &Plan, todo: &[usize], quiet: bool) -> Self {
        let mut per_study = vec![0u64; plan.studies.len()];
        let mut per_case: HashMap<(usize, usize), (String, u64)> = HashMap::new();
        for &j in todo {
            let job = &plan.jobs[j];
            per_study[job.owner.0] += 1;
            let id = plan.owner(job).case.id.clone();
            per_case.entry(job.owner).or_insert((id, 0)).1 += 1;
        }
        let studies: Vec<(String, u64)> = plan
            .studies
            .iter()
            .zip(&per_study)
            .map(|(s, n)| (s.study.doc.name.clone(), *n))
            .collect();
        Progress::new(quiet, &studies, per_case)
    }

    /// `studies`: (name, pending jobs); `cases`: (study, case) → (id, pending jobs).
    pub fn new(
        quiet: bool,
        studies: &[(String, u64)],
        cases: HashMap<(usize, usize), (String, u64)>,
    ) -> Self {
        let target = if quiet || !std::io::stderr().is_terminal() {
            ProgressDrawTarget::hidden()
        } else {
            ProgressDrawTarget::stderr()
        };
        let multi = MultiProgress::with_draw_target(target);
        let style = ProgressStyle::with_template(
            "{prefix:>24.bold} [{bar:30}] {pos}/{len} jobs  {per_sec}  ETA {eta}  {msg}",
        )
        .expect("a valid template")
        .progress_chars("=> ");
        let studies = studies
            .iter()
            .map(|(name, total)| {
                let bar = multi.add(ProgressBar::new(*total));
                bar.set_style(style.clone());
                bar.set_prefix(name.clone());
                bar
            })
            .collect();
        let (case_totals, case_names) = cases
            .into_iter()
            .map(|(k, (name, total))| ((k, total), (k, name)))
            .unzip();
        Progress {
            multi,
            studies,
            cases: Mutex::new(HashMap::new()),
            case_totals,
            case_names,
        }
    }

    /// A job of case `(study, case)` finished.
    pub fn job_done(&self, owner: (usize, usize)) {
        self.studies[owner.0].inc(1);
        let mut cases = self.cases.lock().expect("no panic while holding the bars");
        let total = self.case_totals.get(&owner).copied().unwrap_or(1);
        let entry = cases.entry(owner).or_insert_with(|| {
            let bar = self.multi.add(ProgressBar::new(total));
            bar.set_style(
                ProgressStyle::with_template("{prefix:>24} [{bar:30}] {pos}/{len}")
                    .expect("a valid template")
                    .progress_chars("-> "),
            );
            bar.set_prefix(self.case_names.get(&owner).cloned().unwrap_or_default());
            (bar, 0)
        });
        entry.0.inc(1);
        entry.1 += 1;
        if entry.1 >= total {
            entry.0.finish_and_clear();
            self.multi.remove(&entry.0);
        }
    }

    /// Prints a line above the bars (or plainly when they are hidden).
    pub fn println(&self, line: &str) {
        if self.multi.is_hidden() {
            eprintln!("{line}");
        } else {
            let _ = self.multi.println(line);
        }
    }

    pub fn finish(&self) {
        for b in &self.studies {
            b.finish_and_clear();
        }
        let _ = self.multi.clear();
    }
}
