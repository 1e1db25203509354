//! Rules of the deterministic studies: `moving_forces` (EN 1991-2 HSLM-A or
//! an axle list on the bridge modes) and `track.profile` (a measured profile
//! through the coupled model). Neither has a frequency band, an FRF solver or
//! random outputs, so those blocks are refused rather than silently ignored
//! (see `analysis.rs`).

use super::super::format::{DEFAULT_PROFILE_RUN_IN, MovingForces, Quantity, StudyDoc};
use super::super::keypath::path;
use super::super::number::format_number as num;
use super::checker::Checker;
use crate::model::hslm::{HSLM_A, HslmTrain};

impl Checker {
    pub(super) fn moving_forces(&mut self, doc: &StudyDoc, mf: &MovingForces) {
        let names = || HSLM_A.iter().map(|t| t.name).collect::<Vec<_>>().join(", ");
        match (&mf.hslm, &mf.axles) {
            (Some(name), None) => {
                if HslmTrain::by_name(name).is_none() {
                    self.fail(
                        path("moving_forces.hslm"),
                        format!(
                            "unknown HSLM-A train `{name}`; EN 1991-2 Annex E has {}",
                            names()
                        ),
                    );
                }
            }
            (None, Some(axles)) => {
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
            _ => self.fail(
                path("moving_forces"),
                format!(
                    "give exactly one of `hslm` (one of {}) and `axles` (a list of \
                     {{offset, load}})",
                    names()
                ),
            ),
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
            if o.bridge_point.is_none() {
                self.fail(
                    at,
                    format!(
                        "output `{}`: a `moving_forces` study has no vehicle, so only \
                         `bridge_point` outputs (displacement or acceleration) exist",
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

    /// A measured profile: its keys, and that it covers the wheels' path.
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
        let Some(resolved) = &t.resolved else { return };
        let Some(profile) = crate::study::profile_file::cached(&resolved.sha256) else {
            return;
        };
        let Ok((vehicle, _)) = crate::case::vehicle(doc) else {
            return;
        };
        let (v, end) = (doc.speed, doc.time.end);
        if !(v.is_finite() && v > 0.0 && end.is_finite() && run_in.is_finite() && run_in >= 0.0) {
            return;
        }
        let last = vehicle
            .wheelsets
            .iter()
            .map(|w| w.offset)
            .fold(0.0, f64::max);
        let (lo, hi) = (-v * run_in - last, v * end);
        let (first, stop) = profile.range();
        if first > lo + 1e-9 || stop < hi - 1e-9 {
            self.fail(
                path("track.profile"),
                format!(
                    "the profile {} covers x = {}..{} m, but the wheels run over x = {}..{} m \
                     ({} m/s for run_in = {} s before t = 0, the last wheelset {} m behind the \
                     first, and time.end = {} s); extend the profile or shorten run_in/time.end",
                    resolved.path,
                    num(first),
                    num(stop),
                    num(lo),
                    num(hi),
                    num(v),
                    num(run_in),
                    num(last),
                    num(end)
                ),
            );
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::check;
    use crate::study::format::{Axle, MovingForces, StudyDoc};

    fn has(doc: &StudyDoc, key: &str, fragment: &str) -> bool {
        check(doc)
            .problems
            .iter()
            .any(|f| f.key.to_string() == key && f.message.contains(fragment))
    }

    fn moving_force_doc() -> StudyDoc {
        let mut doc = crate::study::tests_support::tiny_doc();
        doc.vehicle = None;
        doc.track = None;
        doc.frequency = None;
        doc.solver = None;
        doc.outputs.retain(|o| o.bridge_point.is_some());
        doc.moving_forces = Some(MovingForces {
            hslm: Some("A4".into()),
            axles: None,
        });
        doc
    }

    #[test]
    fn a_moving_force_study_needs_no_spectral_blocks() {
        let doc = moving_force_doc();
        assert!(
            check(&doc).problems.is_empty(),
            "{:?}",
            check(&doc).problems
        );
        assert!(doc.is_deterministic());
    }

    #[test]
    fn moving_force_rules_name_the_key() {
        let mut doc = moving_force_doc();
        doc.frequency = crate::study::tests_support::tiny_doc().frequency;
        assert!(has(&doc, "frequency", "no meaning here"));
        let mut doc = moving_force_doc();
        doc.moving_forces = Some(MovingForces {
            hslm: Some("A4".into()),
            axles: Some(vec![]),
        });
        assert!(has(&doc, "moving_forces", "exactly one of `hslm`"));
        doc.moving_forces = Some(MovingForces {
            hslm: None,
            axles: Some(vec![
                Axle {
                    offset: 0.0,
                    load: 1e5,
                },
                Axle {
                    offset: -3.0,
                    load: 0.0,
                },
            ]),
        });
        assert!(has(&doc, "moving_forces.axles[1].offset", "non-decreasing"));
        assert!(has(&doc, "moving_forces.axles[1].load", "> 0"));
        let mut doc = moving_force_doc();
        doc.outputs[0].quantity = Some(crate::study::Quantity::Velocity);
        assert!(has(
            &doc,
            "outputs[0].quantity",
            "velocity is not available"
        ));
        let mut doc = moving_force_doc();
        doc.bridge.continuous = true;
        assert!(has(&doc, "bridge.continuous", "simply supported"));
        doc.vehicle = crate::study::tests_support::tiny_doc().vehicle;
        assert!(has(&doc, "vehicle", "not both"));
    }

    #[test]
    fn a_spectral_study_still_needs_its_blocks() {
        let mut doc = crate::study::tests_support::tiny_doc();
        doc.frequency = None;
        doc.solver = None;
        assert!(has(&doc, "frequency", "needs `frequency`"));
        assert!(has(&doc, "solver", "needs `solver`"));
        let mut doc = crate::study::tests_support::tiny_doc();
        doc.track = None;
        assert!(has(&doc, "track", "needs `track`"));
        let mut doc = crate::study::tests_support::tiny_doc();
        if let Some(t) = doc.track.as_mut() {
            t.spectrum = None;
            t.class = None;
        }
        assert!(has(&doc, "track.spectrum", "or `profile`"));
    }

    #[test]
    fn a_profile_refuses_spectrum_keys_and_spectral_blocks() {
        let mut doc = crate::study::tests_support::tiny_doc();
        if let Some(t) = doc.track.as_mut() {
            t.profile = Some("p.csv".into());
        }
        assert!(has(&doc, "track.spectrum", "describes a spectrum"));
        assert!(has(&doc, "track.class", "describes a spectrum"));
        assert!(has(&doc, "track.safety_factor", "describes a spectrum"));
        assert!(has(&doc, "frequency", "one deterministic time history"));
        assert!(has(&doc, "solver", "no meaning here"));
    }
}
