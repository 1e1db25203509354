//! The outputs of a study resolved against its system: which observable
//! each named output reads and in which unit.

use crate::comfort::Weighting;
use crate::model::{Bridge, ForceKind, InternalForce, Observable, Quantity, System};
use crate::study::{self, StudyDoc};

/// One output as resolved: its study name, the observable, its unit and
/// the frequency weighting its values pass through.
#[derive(Debug, Clone, PartialEq)]
pub struct NamedOutput {
    pub name: String,
    pub observable: Observable,
    pub unit: &'static str,
    pub weighting: Option<Weighting>,
}

/// What a study quantity is in the model: a time derivative of a
/// displacement, or an internal force of the bridge.
pub enum Resolved {
    Kinematic(Quantity),
    Force(ForceKind),
}

pub fn resolve_quantity(q: study::Quantity) -> Resolved {
    match q {
        study::Quantity::Displacement => Resolved::Kinematic(Quantity::Displacement),
        study::Quantity::Velocity => Resolved::Kinematic(Quantity::Velocity),
        study::Quantity::Acceleration => Resolved::Kinematic(Quantity::Acceleration),
        study::Quantity::BendingMoment => Resolved::Force(ForceKind::BendingMoment),
        study::Quantity::ShearForce => Resolved::Force(ForceKind::ShearForce),
    }
}

const VALIDATED: &str = "internal-force outputs are validated against the bridge by case::check";

/// The internal force a validated output target names (with the bridge's
/// modes from DOF `first_dof` on), or `None` for a kinematic output.
pub fn internal_force(
    bridge: &Bridge,
    first_dof: usize,
    target: &study::OutputTarget,
) -> Option<InternalForce> {
    let force = match target {
        study::OutputTarget::BridgePoint {
            span,
            position,
            quantity,
        } => match resolve_quantity(*quantity) {
            Resolved::Force(kind) => {
                InternalForce::section(bridge, first_dof, *span as usize - 1, *position, kind)
            }
            Resolved::Kinematic(_) => return None,
        },
        study::OutputTarget::SupportReaction { support } => {
            InternalForce::reaction(bridge, first_dof, *support as usize - 1)
        }
        _ => return None,
    };
    Some(force.expect(VALIDATED))
}

/// The observable of a validated output target.
pub fn observable(sys: &System, target: &study::OutputTarget) -> Observable {
    if let Some(f) = internal_force(&sys.bridge, sys.mode_dof(0), target) {
        return Observable::Internal(Box::new(f));
    }
    match target {
        study::OutputTarget::Dof { dof, quantity } => Observable::Dof {
            dof: sys
                .vehicle
                .dof_index(dof)
                .expect("output DOFs are validated against the vehicle"),
            quantity: kinematic(*quantity),
        },
        study::OutputTarget::BridgePoint {
            span,
            position,
            quantity,
        } => Observable::bridge_point(sys, *span as usize - 1, *position, kinematic(*quantity)),
        study::OutputTarget::ContactForce { wheelset } => Observable::ContactForce {
            wheel: *wheelset as usize - 1,
        },
        study::OutputTarget::SupportReaction { .. } => unreachable!("an internal force"),
    }
}

fn kinematic(q: study::Quantity) -> Quantity {
    match resolve_quantity(q) {
        Resolved::Kinematic(q) => q,
        Resolved::Force(_) => unreachable!("forces are resolved as internal forces"),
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
            let observable = observable(sys, &target);
            let unit = match (&observable, &target) {
                (_, study::OutputTarget::Dof { dof, quantity: q }) if dof.ends_with(".pitch") => {
                    match q {
                        study::Quantity::Velocity => "rad/s",
                        study::Quantity::Acceleration => "rad/s^2",
                        _ => "rad",
                    }
                }
                (obs, _) => obs.unit(),
            };
            NamedOutput {
                name: o.name.clone(),
                observable,
                unit,
                weighting: o.weighting,
            }
        })
        .collect()
}
