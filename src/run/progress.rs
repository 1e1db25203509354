//! Progress bars (indicatif): one per study with job counts and ETA, and
//! one per case (named `study/case`) while its jobs run. The bars take the
//! terminal's width (never wrap); the ETA is the mean time per finished job
//! times the jobs left, shown once a job has finished (the jobs of a case
//! differ in cost, so a moving estimate jumps). Hidden when stderr is not a
//! terminal or with `--quiet`, so logs and CI output stay clean.

use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressState, ProgressStyle};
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
            let id = format!(
                "{}/{}",
                plan.studies[job.owner.0].study.doc.name,
                plan.owner(job).case.id
            );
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
            "{prefix:.bold} [{wide_bar}] {pos}/{len} jobs  ETA {steady_eta}",
        )
        .expect("a valid template")
        .with_key("steady_eta", steady_eta)
        .progress_chars("=> ");
        let studies = studies
            .iter()
            .map(|(name, total)| {
                let bar = multi.add(ProgressBar::new(*total));
                bar.set_style(style.clone());
                bar.set_prefix(fit(name));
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
                ProgressStyle::with_template("{prefix} [{wide_bar}] {pos}/{len}")
                    .expect("a valid template")
                    .progress_chars("-> "),
            );
            bar.set_prefix(fit(self.case_names.get(&owner).map_or("", |s| s.as_str())));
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

/// The widest prefix: a bar keeps at least half of an 80-column line.
const PREFIX: usize = 32;

/// `name` in at most [`PREFIX`] characters, padded so bars line up; a long
/// name keeps its end (a case id's distinguishing part), marked by `…`.
fn fit(name: &str) -> String {
    let n = name.chars().count();
    if n <= PREFIX {
        format!("{name:>PREFIX$}")
    } else {
        let tail: String = name.chars().skip(n - (PREFIX - 1)).collect();
        format!("…{tail}")
    }
}

/// The time left at the mean rate so far; `–` before the first job ends.
fn steady_eta(state: &ProgressState, w: &mut dyn std::fmt::Write) {
    let (pos, len) = (state.pos(), state.len().unwrap_or(0));
    if pos == 0 {
        let _ = w.write_str("–");
        return;
    }
    let left = state.elapsed().as_secs_f64() * len.saturating_sub(pos) as f64 / pos as f64;
    let _ = write!(w, "{}", duration_text(left));
}

/// `7s`, `2m 05s`, `1h 02m`.
fn duration_text(secs: f64) -> String {
    let s = secs.round() as u64;
    match s {
        0..60 => format!("{s}s"),
        60..3600 => format!("{}m {:02}s", s / 60, s % 60),
        _ => format!("{}h {:02}m", s / 3600, (s % 3600) / 60),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn prefixes_fit_and_keep_the_distinguishing_end() {
        assert_eq!(fit("paper").chars().count(), PREFIX);
        let long = "speed-sweep/speed=100__bridge.spans.0.length=30";
        let f = fit(long);
        assert_eq!(f.chars().count(), PREFIX);
        assert!(f.starts_with('…') && f.ends_with("length=30"), "{f}");
    }

    #[test]
    fn durations_read_as_people_write_them() {
        assert_eq!(duration_text(7.4), "7s");
        assert_eq!(duration_text(125.0), "2m 05s");
        assert_eq!(duration_text(3720.0), "1h 02m");
    }
}
