//! The parts a bridge is made of: a simply supported span's section and
//! one mode of the coupled system's bridge.

/// One simply supported span.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Span {
    /// `X_s` (m): where the span starts along the track.
    pub start: f64,
    /// `l_s` (m).
    pub length: f64,
    /// `EI_s` (N·m²).
    pub bending_stiffness: f64,
    /// `m_s` (kg/m).
    pub mass_per_length: f64,
    /// `ξ_s`, the same for every mode of the span.
    pub damping_ratio: f64,
}

/// A bridge mode in the coupled system.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mode {
    /// The span the mode lives on (simply supported spans), or `None` for a
    /// mode of the whole bridge.
    pub span: Option<usize>,
    /// Mode number (1-based): the half-wave number on a simply supported
    /// span, the rank by frequency otherwise.
    pub n: usize,
    /// `ω_n` (rad/s); `(nπ/l_s)²·sqrt(EI_s/m_s)` on a simply supported span.
    pub omega: f64,
    /// Modal mass `∫ m φ² dx` (kg); `m_s·l_s/2` on a simply supported span.
    pub mass: f64,
    /// Modal damping `2 ξ ω M` (N·s/m).
    pub damping: f64,
    /// Modal stiffness `ω² M` (N/m).
    pub stiffness: f64,
}

impl Mode {
    /// A mode of the whole bridge from its frequency, damping ratio and modal mass.
    pub fn global(n: usize, omega: f64, damping_ratio: f64, mass: f64) -> Self {
        Mode {
            span: None,
            n,
            omega,
            mass,
            damping: 2.0 * damping_ratio * omega * mass,
            stiffness: omega * omega * mass,
        }
    }
}
