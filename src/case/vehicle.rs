//! The vehicle or train of a study: the model's vehicles built from the
//! file's blocks, and the contact under each wheelset. The builder is the one
//! authority on a train's structure (one kind per entry, presets, gaps), so
//! `check.rs` asks it rather than repeating its rules.

use crate::model::{self, Contact, FourAxleParams, Vehicle};
use crate::study::{self, StudyDoc};

/// The model parameters of a study's vehicle block.
pub fn four_axle_params(v: &study::Vehicle) -> FourAxleParams {
    FourAxleParams {
        body_mass: v.body.mass,
        body_pitch_inertia: v.body.pitch_inertia,
        bogie_mass: v.bogie.mass,
        bogie_pitch_inertia: v.bogie.pitch_inertia,
        wheelset_mass: v.wheelset.mass,
        primary_stiffness: v.primary.stiffness,
        primary_damping: v.primary.damping,
        secondary_stiffness: v.secondary.stiffness,
        secondary_damping: v.secondary.damping,
        half_bogie_distance: v.half_bogie_distance,
        half_axle_distance: v.half_axle_distance,
    }
}

fn contact(c: &study::SpringDamper) -> Contact {
    Contact {
        stiffness: c.stiffness,
        damping: c.damping,
    }
}

/// Why a `vehicle`/`train` cannot be built: the key and the message.
#[derive(Debug, Clone, PartialEq)]
pub struct VehicleError {
    pub key: String,
    pub message: String,
}

/// The vehicle (or train) of a study and the contact under each wheelset.
pub fn vehicle(doc: &StudyDoc) -> Result<(Vehicle, Vec<Contact>), VehicleError> {
    let fail = |key: String, message: String| Err(VehicleError { key, message });
    match (&doc.vehicle, &doc.train) {
        (Some(v), None) => {
            let vehicle = Vehicle::four_axle(&four_axle_params(v));
            let contacts = vec![contact(&v.contact); vehicle.wheelsets.len()];
            Ok((vehicle, contacts))
        }
        (None, Some(entries)) => {
            if entries.is_empty() {
                return fail("train".into(), "a train needs at least one vehicle".into());
            }
            let (mut vehicles, mut gaps, mut contacts) = (Vec::new(), Vec::new(), Vec::new());
            for (i, e) in entries.iter().enumerate() {
                let at = |k: &str| format!("train[{i}].{k}");
                let kinds = [
                    e.preset.is_some(),
                    e.vehicle.is_some(),
                    e.two_axle.is_some(),
                    e.articulated.is_some(),
                ];
                if kinds.iter().filter(|&&k| k).count() != 1 {
                    return fail(
                        format!("train[{i}]"),
                        "give exactly one of `preset` (a library vehicle), `vehicle` (explicit \
                         four-axle parameters), `two_axle` and `articulated`"
                            .into(),
                    );
                }
                if e.contact.is_some() && e.preset.is_none() {
                    return fail(
                        at("contact"),
                        "`contact` overrides a preset's contact; an explicit vehicle gives it \
                         inside its own block"
                            .into(),
                    );
                }
                // A consist is several cars with their own gaps; a vehicle one car.
                let mut cars: Vec<(Vehicle, f64)> = Vec::new();
                let (v, c) = if let Some(w) = &e.two_axle {
                    let p = model::TwoAxleParams {
                        body_mass: w.body.mass,
                        body_pitch_inertia: w.body.pitch_inertia,
                        wheelset_mass: w.wheelset.mass,
                        suspension_stiffness: w.suspension.stiffness,
                        suspension_damping: w.suspension.damping,
                        half_wheelbase: w.half_wheelbase,
                    };
                    (Vehicle::two_axle(&p), contact(&w.contact))
                } else if let Some(w) = &e.articulated {
                    let p = model::ArticulatedParams {
                        bodies: w.bodies as usize,
                        body_mass: w.body.mass,
                        body_pitch_inertia: w.body.pitch_inertia,
                        bogie_mass: w.bogie.mass,
                        bogie_pitch_inertia: w.bogie.pitch_inertia,
                        wheelset_mass: w.wheelset.mass,
                        primary_stiffness: w.primary.stiffness,
                        primary_damping: w.primary.damping,
                        secondary_stiffness: w.secondary.stiffness,
                        secondary_damping: w.secondary.damping,
                        half_bogie_distance: w.half_bogie_distance,
                        half_axle_distance: w.half_axle_distance,
                    };
                    (Vehicle::articulated(&p), contact(&w.contact))
                } else if let Some(v) = &e.vehicle {
                    (
                        Vehicle::four_axle(&four_axle_params(v)),
                        contact(&v.contact),
                    )
                } else {
                    let name = e.preset.as_deref().unwrap_or_default();
                    let library = model::library::preset;
                    match (library(name), model::library::consist(name)) {
                        (Some(p), _) => {
                            (p.vehicle(), e.contact.as_ref().map_or(p.contact, contact))
                        }
                        (None, Some(k)) => {
                            let first = library(k.cars[0].0).expect("consists name presets");
                            for &(car, gap) in &k.cars[1..] {
                                let v = library(car).expect("consists name presets").vehicle();
                                cars.push((v, gap));
                            }
                            (
                                first.vehicle(),
                                e.contact.as_ref().map_or(first.contact, contact),
                            )
                        }
                        (None, None) => {
                            return fail(
                                at("preset"),
                                format!(
                                    "unknown vehicle preset `{name}`; the library has: {}",
                                    model::library::all_names().join(", ")
                                ),
                            );
                        }
                    }
                };
                cars.insert(0, (v, 0.0));
                let count = e.count.unwrap_or(1);
                if count == 0 {
                    return fail(at("count"), "count must be ≥ 1".into());
                }
                for k in 0..count {
                    let first = vehicles.is_empty();
                    let gap = match e.gap {
                        Some(g) if g.is_finite() && g > 0.0 => g,
                        Some(g) => {
                            return fail(
                                at("gap"),
                                format!("gap (m) must be a finite number > 0, got {g}"),
                            );
                        }
                        None if first => 0.0,
                        None => {
                            let why = if k > 0 {
                                "it repeats (count > 1)"
                            } else {
                                "a vehicle runs in front of it"
                            };
                            return fail(
                                at("gap"),
                                format!(
                                    "`gap` is required here because {why}: the distance (m) from \
                                     the last wheelset of the vehicle in front to this one's first"
                                ),
                            );
                        }
                    };
                    for (j, (v, inner)) in cars.iter().enumerate() {
                        contacts.extend(std::iter::repeat_n(c, v.wheelsets.len()));
                        vehicles.push(v.clone());
                        gaps.push(if j == 0 { gap } else { *inner });
                    }
                }
            }
            Ok((Vehicle::train(&vehicles, &gaps), contacts))
        }
        (Some(_), Some(_)) => fail(
            "train".into(),
            "give either `vehicle` (one four-axle vehicle) or `train`, not both".into(),
        ),
        (None, None) => fail(
            "vehicle".into(),
            "the study needs a `vehicle` (one four-axle vehicle) or a `train` (a list of vehicles)"
                .into(),
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::study::TrainEntry;
    use crate::study::tests_support::tiny_doc;

    fn entry(preset: &str, gap: Option<f64>, count: Option<u32>) -> TrainEntry {
        let mut e: TrainEntry =
            serde_json::from_value(serde_json::json!({ "preset": preset })).expect("a train entry");
        e.gap = gap;
        e.count = count;
        e
    }

    /// `preset: ice3_8car` is the unit written car by car, and `count: 2`
    /// couples two units `gap` apart.
    #[test]
    fn a_consist_is_its_cars_written_out() {
        let mut doc = tiny_doc();
        doc.vehicle = None;
        doc.train = Some(vec![entry("ice3_8car", None, None)]);
        let (unit, contacts) = vehicle(&doc).expect("a valid train");
        let k = model::library::consist("ice3_8car").unwrap();
        doc.train = Some(
            k.cars
                .iter()
                .enumerate()
                .map(|(i, (name, gap))| entry(name, (i > 0).then_some(*gap), None))
                .collect(),
        );
        let (by_hand, _) = vehicle(&doc).expect("a valid train");
        assert_eq!(unit, by_hand);
        assert_eq!(contacts.len(), 32);
        doc.train = Some(vec![entry("ice3_8car", Some(7.02), Some(2))]);
        let (two, _) = vehicle(&doc).expect("a valid train");
        assert_eq!(two.wheelsets.len(), 64);
        assert!((two.wheelbase() - (2.0 * unit.wheelbase() + 7.02)).abs() < 1e-9);
        doc.train = Some(vec![entry("ice3_8car", None, Some(2))]);
        let e = vehicle(&doc).unwrap_err();
        assert_eq!(e.key, "train[0].gap");
        doc.train = Some(vec![entry("nope", None, None)]);
        assert!(vehicle(&doc).unwrap_err().message.contains("ice3_8car"));
    }
}
