//! Rules of the deterministic studies: `moving_forces` (EN 1991-2 HSLM-A or
//! an axle list on the bridge modes) and `track.profile` (a measured profile
//! through the coupled model). Neither has a frequency band, an FRF solver or
//! random outputs, so those blocks are refused rather than silently ignored
//! (see `analysis.rs`). The HSLM train names and whether a profile covers the
//! wheels' path need the model and are checked in `case::check`.

use super::super::format::{DEFAULT_PROFILE_RUN_IN, MovingForces, Quantity, StudyDoc};
use super::super::keypath::path;
use super::super::number::format_number as num;
use super::checker::Checker;

impl Checker {
    pub(super) fn moving_forces(&mut self, doc: &StudyDoc, mf: &MovingForces) {
        if let (None, Some(axles)) = (&mf.hslm, &mf.axles) {
            if axles.is_empty() {
                self.fail(path("moving_forces.axles"), "the axle list is empty");
            }
            for (i, a) in axles.iter().enumerate() {
                let at = path("moving_forces.axles").index(i);
                self.positive(at.key("load"), a.load, "load (N)");
                let prev = if i == 0 { 0.0 } else { axles[i - 1].offset };
                let ok = a.offset.is_finite()
                    && if i == 0 {
                        a.offset == 0.0
                    } else {
                        a.offset >= prev
                    };
                if !ok {
                    self.fail(
                        at.key("offset"),
                        format!(
                            "offset is the distance (m) behind the leading axle: 0 for the \
                             first axle, then non-decreasing in running order; got {} after {}",
                            num(a.offset),
                            num(prev)
                        ),
                    );
                }
            }
        }
        let b = &doc.bridge;
        if b.continuous || b.modes_file.is_some() {
            self.fail(
                path(if b.continuous {
                    "bridge.continuous"
                } else {
                    "bridge.modes_file"
                }),
                "the closed-form moving-force solution is for simply supported spans; remove \
                 `continuous`/`modes_file` or use a vehicle",
            );
        }
        for (i, s) in b.spans.iter().enumerate() {
            if s.damping_ratio == Some(0.0) {
                self.fail(
                    path("bridge.spans").index(i).key("damping_ratio"),
                    "moving forces need damping_ratio > 0 (an undamped mode forced at its \
                     natural frequency has no bounded response)",
                );
            }
        }
        for (i, o) in doc.outputs.iter().enumerate() {
            let at = path("outputs").index(i);
            if o.bridge_point.is_none() && o.support_reaction.is_none() {
                self.fail(
                    at,
                    format!(
                        "output `{}`: a `moving_forces` study has no vehicle, so only \
                         `bridge_point` outputs (displacement, acceleration, bending_moment, \
                         shear_force) and `support_reaction` exist",
                        o.name
                    ),
                );
            } else if o.quantity == Some(Quantity::Velocity) {
                self.fail(
                    at.key("quantity"),
                    format!(
                        "output `{}`: the moving-force solution reports displacement and \
                         acceleration; velocity is not available",
                        o.name
                    ),
                );
            }
        }
    }

    /// A measured profile: its keys and its run-in.
    pub(super) fn profile(&mut self, doc: &StudyDoc) {
        let t = doc.track.as_ref().expect("called for a profile study");
        let name = t.profile.as_deref().unwrap_or_default();
        for (key, present) in [
            ("track.spectrum", t.spectrum.is_some()),
            ("track.class", t.class.is_some()),
            ("track.file", t.file.is_some()),
            ("track.safety_factor", t.safety_factor != 0.25),
        ] {
            if present {
                self.fail(
                    path(key),
                    format!(
                        "`{key}` describes a spectrum; a measured `profile` is used as given — \
                         remove it"
                    ),
                );
            }
        }
        if name.trim().is_empty() {
            self.fail(path("track.profile"), "`profile` is empty; give a CSV path");
        }
        let run_in = t.run_in.unwrap_or(DEFAULT_PROFILE_RUN_IN);
        self.non_negative(path("track.run_in"), run_in, "run_in (s)");
    }
}

#[cfg(test)]
mod tests {
    use super::super::check;
    use crate::study::tests_support::{has, tiny_doc};

    #[test]
    fn a_spectral_study_still_needs_its_blocks() {
        let mut doc = tiny_doc();
        doc.frequency = None;
        doc.solver = None;
        assert!(has(&check(&doc), "frequency", "needs `frequency`"));
        assert!(has(&check(&doc), "solver", "needs `solver`"));
        let mut doc = tiny_doc();
        doc.track = None;
        assert!(has(&check(&doc), "track", "needs `track`"));
        let mut doc = tiny_doc();
        if let Some(t) = doc.track.as_mut() {
            t.spectrum = None;
            t.class = None;
        }
        assert!(has(&check(&doc), "track.spectrum", "or `profile`"));
    }

    #[test]
    fn a_profile_refuses_spectrum_keys_and_spectral_blocks() {
        let mut doc = tiny_doc();
        if let Some(t) = doc.track.as_mut() {
            t.profile = Some("p.csv".into());
        }
        assert!(has(&check(&doc), "track.spectrum", "describes a spectrum"));
        assert!(has(&check(&doc), "track.class", "describes a spectrum"));
        assert!(has(
            &check(&doc),
            "track.safety_factor",
            "describes a spectrum"
        ));
        assert!(has(
            &check(&doc),
            "frequency",
            "one deterministic time history"
        ));
        assert!(has(&check(&doc), "solver", "no meaning here"));
    }
}
