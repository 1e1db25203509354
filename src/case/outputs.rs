//! The outputs of a study resolved against its system: which observable
//! each named output reads and in which unit.

use crate::model::{Observable, Quantity, System};
use crate::study::{self, StudyDoc};

/// One output as resolved: its study name, the observable and its unit.
#[derive(Debug, Clone, PartialEq)]
pub struct NamedOutput {
    pub name: String,
    pub observable: Observable,
    pub unit: &'static str,
}

fn quantity(q: study::Quantity) -> Quantity {
    match q {
        study::Quantity::Displacement => Quantity::Displacement,
        study::Quantity::Velocity => Quantity::Velocity,
        study::Quantity::Acceleration => Quantity::Acceleration,
    }
}

/// Resolves the outputs of a validated document against its system.
pub fn outputs(doc: &StudyDoc, sys: &System) -> Vec<NamedOutput> {
    doc.outputs
        .iter()
        .map(|o| {
            let target = o
                .target()
                .expect("outputs are validated by study::load before resolution");
            let observable = match &target {
                study::OutputTarget::Dof { dof, quantity: q } => Observable::Dof {
                    dof: sys
                        .vehicle
                        .dof_index(dof)
                        .expect("output DOFs are validated against the vehicle"),
                    quantity: quantity(*q),
                },
                study::OutputTarget::BridgePoint {
                    span,
                    position,
                    quantity: q,
                } => Observable::bridge_point(sys, *span as usize - 1, *position, quantity(*q)),
                study::OutputTarget::ContactForce { wheelset } => Observable::ContactForce {
                    wheel: *wheelset as usize - 1,
                },
            };
            let unit = match (&observable, &target) {
                (_, study::OutputTarget::Dof { dof, quantity: q }) if dof.ends_with(".pitch") => {
                    match q {
                        study::Quantity::Displacement => "rad",
                        study::Quantity::Velocity => "rad/s",
                        study::Quantity::Acceleration => "rad/s^2",
                    }
                }
                (obs, _) => obs.unit(),
            };
            NamedOutput {
                name: o.name.clone(),
                observable,
                unit,
            }
        })
        .collect()
}
