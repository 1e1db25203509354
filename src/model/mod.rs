//! The coupled train–bridge model (docs/physics.md, "Physics in brief"):
//!
//! ```text
//! M ü + C(t) u̇ + K(t) u = Σ_i Ψ_i (k_c r_i + c_c ṙ_i) + Σ_i [0 ; g_i P_i]
//! C(t) = C_0 + c_c Σ Ψ_i Ψ_iᵀ,   K(t) = K_0 + Σ Ψ_i (k_c Ψ_iᵀ + c_c Ψ̇_iᵀ)
//! ```
//!
//! with `u = [vehicle DOFs; bridge modal coordinates q]`, `Ψ_i = [e_wi; −g_i]`,
//! `g_i = φ(x_i(t))` over all modes. Pure data and arithmetic: no I/O.
//!
//! [`operator`] evaluates the right-hand side for many independent
//! right-hand sides ("lanes") at once — frequencies of the FRF, or Monte
//! Carlo samples — sharing one real time-varying operator; [`dense`] builds
//! the same operator as matrices, for the LTI solves, the perturbation's
//! time averages and the tests; [`activity`] narrows a solve from rest to
//! the rows the train reaches.

pub mod activity;
pub mod bridge;
pub mod dense;
pub(crate) mod elements;
pub mod hslm;
pub mod internal_force;
pub mod library;
pub mod observable;
pub mod operator;
pub mod quadrature;
#[cfg(test)]
mod reference;
pub mod system;
#[cfg(test)]
pub(crate) mod testing;
pub mod vehicle;

pub use activity::Activity;
pub use bridge::{Bridge, Mode, Span};
pub use internal_force::{ForceKind, InternalForce};
pub use observable::{Observable, Quantity, Response};
pub use operator::{Configuration, Excitation};
pub use system::{Contact, System};
pub use vehicle::{ArticulatedParams, FourAxleParams, TwoAxleParams, Vehicle};
