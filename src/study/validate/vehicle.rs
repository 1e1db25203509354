//! The numbers of a `vehicle` or of each `train` entry: masses, inertias,
//! springs and the axle spacing. The train's structure (one kind per entry,
//! presets, gaps) is the model builder's to judge, in `case::check`.

use super::super::format::{RigidBody, SpringDamper, StudyDoc, Vehicle};
use super::super::keypath::{KeyPath, path};
use super::super::number::format_number as num;
use super::checker::Checker;

impl Checker {
    pub(super) fn vehicle(&mut self, doc: &StudyDoc) {
        if let Some(v) = &doc.vehicle {
            self.four_axle(&path("vehicle"), v);
        }
        for (i, e) in doc.train.iter().flatten().enumerate() {
            let at = path("train").index(i);
            if let Some(v) = &e.vehicle {
                self.four_axle(&at.key("vehicle"), v);
            }
            if let Some(c) = &e.contact {
                self.spring_damper(&at.key("contact"), c);
            }
            if let Some(w) = &e.two_axle {
                let at = at.key("two_axle");
                self.rigid_body(&at.key("body"), &w.body);
                self.positive(at.key("wheelset").key("mass"), w.wheelset.mass, "mass (kg)");
                self.spring_damper(&at.key("suspension"), &w.suspension);
                self.spring_damper(&at.key("contact"), &w.contact);
                self.positive(
                    at.key("half_wheelbase"),
                    w.half_wheelbase,
                    "half wheelbase (m)",
                );
            }
            if let Some(w) = &e.articulated {
                let at = at.key("articulated");
                if !(1..=30).contains(&w.bodies) {
                    self.fail(
                        at.key("bodies"),
                        format!("bodies must be from 1 to 30, got {}", w.bodies),
                    );
                }
                self.rigid_body(&at.key("body"), &w.body);
                self.rigid_body(&at.key("bogie"), &w.bogie);
                self.positive(at.key("wheelset").key("mass"), w.wheelset.mass, "mass (kg)");
                for (key, sd) in [
                    ("primary", &w.primary),
                    ("secondary", &w.secondary),
                    ("contact", &w.contact),
                ] {
                    self.spring_damper(&at.key(key), sd);
                }
                self.axle_spacing(&at, w.half_bogie_distance, w.half_axle_distance);
            }
        }
    }

    fn spring_damper(&mut self, at: &KeyPath, sd: &SpringDamper) {
        self.positive(at.key("stiffness"), sd.stiffness, "stiffness (N/m)");
        self.non_negative(at.key("damping"), sd.damping, "damping (N·s/m)");
    }

    fn rigid_body(&mut self, at: &KeyPath, body: &RigidBody) {
        self.positive(at.key("mass"), body.mass, "mass (kg)");
        self.positive(
            at.key("pitch_inertia"),
            body.pitch_inertia,
            "pitch inertia (kg·m²)",
        );
    }

    fn four_axle(&mut self, at: &KeyPath, v: &Vehicle) {
        for (key, body) in [("body", &v.body), ("bogie", &v.bogie)] {
            self.rigid_body(&at.key(key), body);
        }
        self.positive(at.key("wheelset").key("mass"), v.wheelset.mass, "mass (kg)");
        for (key, sd) in [
            ("primary", &v.primary),
            ("secondary", &v.secondary),
            ("contact", &v.contact),
        ] {
            self.spring_damper(&at.key(key), sd);
        }
        self.axle_spacing(at, v.half_bogie_distance, v.half_axle_distance);
    }

    /// `a`, `b` positive and `b < a`.
    fn axle_spacing(&mut self, at: &KeyPath, a: f64, b: f64) {
        self.positive(
            at.key("half_bogie_distance"),
            a,
            "half bogie distance a (m)",
        );
        self.positive(at.key("half_axle_distance"), b, "half axle distance b (m)");
        if a.is_finite() && b.is_finite() && a > 0.0 && b > 0.0 && b >= a {
            self.fail(
                at.key("half_axle_distance"),
                format!(
                    "half_axle_distance b = {} m must be less than half_bogie_distance a = {} m \
                     (otherwise the wheelsets of the two bogies overlap)",
                    num(b),
                    num(a)
                ),
            );
        }
    }
}
