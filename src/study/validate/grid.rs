//! The frequency band and the output time grid: positive, ordered, below
//! the limits that would only be typos, and the band below the grid's
//! Nyquist frequency.

use super::super::format::{Frequency, StudyDoc};
use super::super::keypath::path;
use super::super::number::{format_number as num, round_sig};
use super::checker::Checker;

/// Frequency points above which a study is refused as a typo (memory and
/// run time grow linearly; 10⁵ points is already far past convergence).
const MAX_POINTS: u32 = 100_000;
/// Output time steps above which a study is refused (each output stores
/// every step).
const MAX_TIME_STEPS: f64 = 1e6;

impl Checker {
    pub(super) fn frequency_and_time(&mut self, doc: &StudyDoc) {
        if let Some(f) = &doc.frequency {
            self.frequency(f);
        }
        self.time(doc);
    }

    fn frequency(&mut self, f: &Frequency) {
        self.positive(path("frequency.min_hz"), f.min_hz, "min_hz (Hz)");
        self.positive(path("frequency.max_hz"), f.max_hz, "max_hz (Hz)");
        if f.min_hz.is_finite() && f.max_hz.is_finite() && f.min_hz >= f.max_hz {
            self.fail(
                path("frequency.max_hz"),
                format!(
                    "the band needs min_hz < max_hz, got min_hz = {} Hz and max_hz = {} Hz",
                    num(f.min_hz),
                    num(f.max_hz)
                ),
            );
        }
        if f.points < 2 {
            self.fail(
                path("frequency.points"),
                format!("points must be ≥ 2, got {}", f.points),
            );
        }
        if f.points > MAX_POINTS {
            self.fail(
                path("frequency.points"),
                format!(
                    "points = {} is more than the limit of {MAX_POINTS}; σ converges long before \
                     (try 1000–4000, or `spacing: log`)",
                    f.points
                ),
            );
        }
    }

    fn time(&mut self, doc: &StudyDoc) {
        let t = &doc.time;
        self.positive(path("time.end"), t.end, "time.end (s)");
        self.positive(path("time.step"), t.step, "time.step (s)");
        if !(t.end.is_finite() && t.step.is_finite() && t.end > 0.0 && t.step > 0.0) {
            return;
        }
        if t.step >= t.end {
            self.fail(
                path("time.step"),
                format!(
                    "time.step = {} s must be less than time.end = {} s",
                    num(t.step),
                    num(t.end)
                ),
            );
        }
        let nyquist = 1.0 / (2.0 * t.step);
        if let Some(f) = &doc.frequency
            && f.max_hz.is_finite()
            && f.max_hz >= nyquist
        {
            self.fail(
                path("frequency.max_hz"),
                format!(
                    "max_hz = {} Hz is not below the Nyquist frequency 1/(2·time.step) = {} Hz of \
                     time.step = {} s; lower max_hz or make time.step smaller than \
                     1/(2·max_hz) = {} s",
                    num(f.max_hz),
                    num(nyquist),
                    num(t.step),
                    num(round_sig(1.0 / (2.0 * f.max_hz)))
                ),
            );
        }
        let steps = t.end / t.step;
        if steps > MAX_TIME_STEPS {
            self.fail(
                path("time.step"),
                format!(
                    "time.end / time.step = {} output steps is more than the limit of {}; \
                     use a longer time.step or a shorter window",
                    num(steps.round()),
                    num(MAX_TIME_STEPS)
                ),
            );
        }
        if (steps - steps.round()).abs() > 1e-6 * steps.max(1.0) {
            self.warn(format!(
                "time.end = {} s is not a whole number of time.step = {} s ({} steps); \
                 the last output time will be below time.end",
                num(t.end),
                num(t.step),
                num(steps)
            ));
        }
    }
}
