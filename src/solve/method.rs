//! How the time-dependent FRF is computed ([`Method`]), and how each
//! method's step maps are laid out ([`Method::map_layout`]).

use super::step_map::MapLayout;

/// How the time-dependent FRF is computed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    /// Integrate the time-varying equations themselves.
    Exact,
    /// The perturbation series up to this order (paper Eqs. 15–18).
    Perturbation { order: usize },
}

/// Output steps between the output times whose order terms the
/// perturbation series' convergence figures take their maxima over (with
/// the last output time). Between them the maps make only each output's
/// sum, reading every state once instead of once per order. Every fourth
/// step moves the band ratios by under half a per cent against every step,
/// with the same diverging flags (BENCHMARKS.md).
pub const TERMS_EVERY: usize = 4;

/// Output intervals per map of the exact solve. A map over several
/// intervals costs the same state product per lane as one, its inputs are
/// the stride's Chebyshev nodes, and the output times inside it are read
/// from the state at its start and those inputs, a few rows each; past
/// about 20 intervals the inner output rows, which read every node, cost
/// more than the state products saved (BENCHMARKS.md).
const EXACT_STRIDE: usize = 16;

/// Output intervals the exact solve's tabulation runs through RK4 at a
/// time: a stride's map is composed from its pieces' maps, so that the
/// tabulation's lanes (one per wheel and stage time of a piece) do not
/// grow with the stride.
const EXACT_PIECE: usize = 4;

/// The perturbation series' stride and piece (see [`EXACT_STRIDE`],
/// [`EXACT_PIECE`]): its state part, dense over every order's states, is a
/// larger share of the work, and composing its pieces costs more.
const SERIES_STRIDE: usize = 12;
const SERIES_PIECE: usize = 6;

// The strides' starts are among the output times the figures read.
const _: () = assert!(SERIES_STRIDE.is_multiple_of(TERMS_EVERY));

/// The perturbation series' maps, of any order.
pub(crate) const SERIES_LAYOUT: MapLayout = MapLayout {
    stride: SERIES_STRIDE,
    piece: SERIES_PIECE,
    terms_every: TERMS_EVERY,
};

impl Method {
    /// How this method's step maps are laid out: what the tabulation builds
    /// them with and the cost model costs them at.
    pub fn map_layout(self) -> MapLayout {
        match self {
            Method::Exact => MapLayout {
                stride: EXACT_STRIDE,
                piece: EXACT_PIECE,
                terms_every: 1,
            },
            Method::Perturbation { .. } => SERIES_LAYOUT,
        }
    }
}
