//! What a study can ask for: a DOF, a bridge point or a contact force, as
//! displacement, velocity or acceleration, or an internal force of the
//! bridge (docs/physics.md).

use super::internal_force::InternalForce;
use super::operator::Configuration;
use super::system::System;

/// Every lane's response at one output time, rows of `lanes` lanes: the
/// state `u`, `v`, its accelerations `a` and the dynamic contact forces
/// (`forces[i * lanes + l]`), in the wheels' configuration `cfg`.
#[derive(Debug, Clone, Copy)]
pub struct Response<'a> {
    pub u: &'a [f64],
    pub v: &'a [f64],
    pub a: &'a [f64],
    pub forces: &'a [f64],
    pub lanes: usize,
    pub cfg: &'a Configuration,
}

/// Which time derivative of a displacement-like output.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Quantity {
    Displacement,
    Velocity,
    Acceleration,
}

impl Quantity {
    /// SI unit of this derivative of a displacement in metres.
    pub fn unit(self) -> &'static str {
        match self {
            Quantity::Displacement => "m",
            Quantity::Velocity => "m/s",
            Quantity::Acceleration => "m/s^2",
        }
    }
}

/// A resolved output: indices into the coupled system, ready to evaluate.
#[derive(Debug, Clone, PartialEq)]
pub enum Observable {
    /// A coupled-system DOF (vehicle DOFs only are exposed by studies).
    Dof { dof: usize, quantity: Quantity },
    /// Bridge deflection `w(x) = Σ φ_n(x)·q_n` at a point of a span: the
    /// span's modes from `first` with shapes `shapes`.
    BridgePoint {
        first: usize,
        shapes: Vec<f64>,
        quantity: Quantity,
    },
    /// Wheel–rail contact force of a wheelset (compression positive).
    ContactForce { wheel: usize },
    /// Bending moment, shear or support reaction of the bridge.
    Internal(Box<InternalForce>),
}

impl Observable {
    /// A bridge point at `fraction` of span `span`'s length (0-based span).
    pub fn bridge_point(sys: &System, span: usize, fraction: f64, quantity: Quantity) -> Self {
        let s = &sys.bridge.spans[span];
        let (first, n) = sys.bridge.touched(span);
        let (mut g, mut gp) = (vec![0.0; n], vec![0.0; n]);
        sys.bridge
            .shapes_on(span, s.start + fraction * s.length, &mut g, &mut gp);
        Observable::BridgePoint {
            first: sys.mode_dof(first),
            shapes: g,
            quantity,
        }
    }

    /// SI unit of the output.
    pub fn unit(&self) -> &'static str {
        match self {
            Observable::Dof { quantity, .. } | Observable::BridgePoint { quantity, .. } => {
                quantity.unit()
            }
            Observable::ContactForce { .. } => "N",
            Observable::Internal(f) => f.kind.unit(),
        }
    }

    /// Evaluates the output for every lane of `r` into `out`.
    /// `static_loads` adds `P_i` to contact forces (the mean problem).
    pub fn evaluate(&self, sys: &System, r: Response<'_>, static_loads: bool, out: &mut [f64]) {
        let Response {
            u,
            v,
            a,
            forces,
            lanes,
            cfg,
        } = r;
        let pick = |q: Quantity| match q {
            Quantity::Displacement => u,
            Quantity::Velocity => v,
            Quantity::Acceleration => a,
        };
        match self {
            Observable::Dof { dof, quantity } => {
                out.copy_from_slice(&pick(*quantity)[dof * lanes..(dof + 1) * lanes]);
            }
            Observable::BridgePoint {
                first,
                shapes,
                quantity,
            } => {
                let x = pick(*quantity);
                out.fill(0.0);
                for (k, &g) in shapes.iter().enumerate() {
                    let d = first + k;
                    for (o, &xi) in out.iter_mut().zip(&x[d * lanes..(d + 1) * lanes]) {
                        *o += g * xi;
                    }
                }
            }
            Observable::ContactForce { wheel } => {
                let p = if static_loads {
                    sys.static_loads[*wheel]
                } else {
                    0.0
                };
                for (o, &f) in out
                    .iter_mut()
                    .zip(&forces[wheel * lanes..(wheel + 1) * lanes])
                {
                    *o = f + p;
                }
            }
            Observable::Internal(f) => {
                f.modal_part(u, lanes, out);
                for (i, w) in cfg.wheels.iter().enumerate() {
                    let weight = f.wheel_weight(w);
                    if weight == 0.0 {
                        continue;
                    }
                    let p = if static_loads {
                        sys.static_loads[i]
                    } else {
                        0.0
                    };
                    for (o, &q) in out.iter_mut().zip(&forces[i * lanes..(i + 1) * lanes]) {
                        *o = weight.mul_add(q + p, *o);
                    }
                }
            }
        }
    }
}

/// Every output of `observables` for every lane of `r` into
/// `rows[o * lanes + l]` ([`Observable::evaluate`]).
pub fn evaluate_all(
    observables: &[Observable],
    sys: &System,
    r: Response<'_>,
    static_loads: bool,
    rows: &mut [f64],
) {
    let lanes = r.lanes;
    for (o, obs) in observables.iter().enumerate() {
        obs.evaluate(sys, r, static_loads, &mut rows[o * lanes..(o + 1) * lanes]);
    }
}
