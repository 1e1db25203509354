//! The top-level scalar keys: the study's name (it names the output folder)
//! and the numbers every analysis uses — speed, gravity, bounds_sigma.

use super::super::format::StudyDoc;
use super::super::keypath::path;
use super::super::number::format_number as num;
use super::checker::Checker;

/// Faster than any train (540 km/h): warned, not refused.
const FAST_SPEED: f64 = 150.0;

impl Checker {
    pub(super) fn name(&mut self, doc: &StudyDoc) {
        let ok = !doc.name.is_empty()
            && doc
                .name
                .bytes()
                .all(|b| b.is_ascii_lowercase() || b.is_ascii_digit() || b == b'_' || b == b'-');
        if !ok {
            self.fail(
                path("name"),
                format!(
                    "study name `{}` must match [a-z0-9_-]+ (it names the output folder)",
                    doc.name
                ),
            );
        }
    }

    pub(super) fn scalars(&mut self, doc: &StudyDoc) {
        self.positive(path("speed"), doc.speed, "speed (m/s)");
        if doc.speed.is_finite() && doc.speed > FAST_SPEED {
            self.warn(format!(
                "speed = {} m/s ({} km/h) is faster than any train; is it in m/s?",
                num(doc.speed),
                num((doc.speed * 3.6).round())
            ));
        }
        self.positive(path("gravity"), doc.gravity, "gravity (m/s²)");
        self.positive(path("bounds_sigma"), doc.bounds_sigma, "bounds_sigma");
    }
}
