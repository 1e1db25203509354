//! The irregularity spectrum of a random analysis: its family, class, table
//! file and safety factor.

use super::super::format::{Spectrum, StudyDoc, TrackClass};
use super::super::keypath::path;
use super::super::number::format_number as num;
use super::checker::Checker;

/// The spectrum's name as written in study files.
fn spectrum_name(s: Spectrum) -> &'static str {
    match s {
        Spectrum::Fra => "fra",
        Spectrum::GermanLow => "german_low",
        Spectrum::GermanHigh => "german_high",
        Spectrum::Sncf => "sncf",
        Spectrum::Iso8608 => "iso8608",
        Spectrum::Table => "table",
    }
}

impl Checker {
    pub(super) fn track(&mut self, doc: &StudyDoc) {
        let t = doc.track();
        let Some(spectrum) = t.spectrum else { return };
        let class_key = path("track.class");
        if t.run_in.is_some() {
            self.fail(
                path("track.run_in"),
                "`run_in` belongs to a measured `profile`; a spectrum's Monte Carlo run-in is \
                 `monte_carlo.run_in`",
            );
        }
        let wants = match spectrum {
            Spectrum::Fra => Some("a number from 1 to 6"),
            Spectrum::Iso8608 => Some("one of A, B, C, D, E, F, G, H"),
            Spectrum::Sncf => Some("`good` or `poor`"),
            Spectrum::GermanLow | Spectrum::GermanHigh | Spectrum::Table => None,
        };
        let family = spectrum_name(spectrum);
        match (&t.class, wants) {
            (None, Some(w)) => self.fail(
                class_key,
                format!("the {family} spectrum needs `class`: {w}"),
            ),
            (Some(c), None) => self.fail(
                class_key,
                format!("the {family} spectrum has no classes; remove `class: {c}`"),
            ),
            (Some(c), Some(w)) => {
                let ok = match (spectrum, c) {
                    (Spectrum::Fra, TrackClass::Number(n)) => (1..=6).contains(n),
                    (Spectrum::Iso8608, TrackClass::Name(n)) => {
                        n.len() == 1 && "ABCDEFGH".contains(n.as_str())
                    }
                    (Spectrum::Sncf, TrackClass::Name(n)) => n == "good" || n == "poor",
                    _ => false,
                };
                if !ok {
                    let msg = match (spectrum, c) {
                        (Spectrum::Fra, TrackClass::Number(n)) => {
                            format!("track class must be from 1 to 6, got {n}")
                        }
                        _ => format!("the {family} spectrum's class must be {w}, got `{c}`"),
                    };
                    self.fail(class_key, msg);
                }
            }
            (None, None) => {}
        }
        match (spectrum, &t.file) {
            (Spectrum::Table, None) => self.fail(
                path("track.file"),
                "the table spectrum needs `file`: a CSV path relative to the study file, \
                 with the columns omega_rad_per_m and psd_m2_per_rad_per_m",
            ),
            (Spectrum::Table, Some(f)) if f.trim().is_empty() => {
                self.fail(path("track.file"), "`file` is empty; give a CSV path")
            }
            (Spectrum::Table, Some(_)) | (_, None) => {}
            (_, Some(_)) => self.fail(
                path("track.file"),
                format!("`file` is read by the table spectrum only; remove it for {family}"),
            ),
        }
        let k = t.safety_factor;
        if !(k.is_finite() && k > 0.0 && k <= 1.0) {
            self.fail(
                path("track.safety_factor"),
                format!("safety_factor must be in (0, 1], got {}", num(k)),
            );
        } else if k < 0.25 {
            self.warn(format!(
                "track.safety_factor = {} is below the usual range 0.25–1.0",
                num(k)
            ));
        }
    }
}
