//! Tabulated step maps: the harmonic-input solves as one linear map per
//! stride of output steps, shared by every frequency.
//!
//! Classical RK4 applied to `ẏ = A(t) y + B(t) p(t)` over the substeps of an
//! output interval `[t_n, t_{n+1}]` is linear in the state at `t_n` and in
//! the input at the interval's stage times `τ_j`:
//!
//! ```text
//! y_{n+1} = Φ_n y_n + Σ_j Γ_{n,j} p(τ_j)
//! ```
//!
//! `A(t)`, `B(t)` are real and the same for every frequency, so `Φ_n`, `Γ_n`
//! are tabulated once per case, by RK4 itself on unit states and unit
//! inputs, over strides of several output intervals (with the output rows
//! at the output times inside), the input taken at a few Chebyshev nodes of
//! the stride. Every frequency's step is then a sparse–dense product that
//! runs at the machine's multiply–add rate, and gives RK4's result to
//! rounding for the input interpolated at the nodes, itself within `1e-15`
//! of the input up to the band's top. Only the wheel–rail contact carries
//! the track, so one input per wheel and time suffices (the response to
//! `r_i = 1`, driven by `p_i = (1 + jω c_c/k_c) r_i`).
//!
//! The files:
//!
//! * `maps.rs` — [`StepMaps`] and running them over a chunk's lanes;
//! * `layout.rs` — a method's [`MapLayout`], strides, nodes, padding;
//! * `tabulate.rs` — tabulating a `Tabulable` system's maps;
//! * `compose.rs` — the dense arithmetic of the tabulation;
//! * `packed.rs` — the maps packed for the stepping kernel, their tiles;
//! * `cost.rs` — whether the maps pay (`tabulation_pays`), from
//!   each method's `MapCost`;
//! * `nodes.rs`, `block_basis.rs`, `product.rs` — Chebyshev nodes of a
//!   stride, the block basis of the perturbation series' averaged system,
//!   and the fixed-order matrix product it is made with.

mod block_basis;
mod compose;
pub(crate) mod cost;
mod layout;
mod maps;
mod nodes;
mod packed;
mod product;
pub(crate) mod tabulate;

pub use layout::{MapLayout, band_top};
pub use maps::StepMaps;
