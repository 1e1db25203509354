//! From FRF amplitudes to statistics (docs/physics.md, "Physics in brief"): the frequency grid and its trapezoid weights, the one-sided
//! per-Hz EPSD `S_o(f,t) = 2π·|o(ω,t)|²·S_t(ω)`, the variance
//! `σ²(t) = ∫ S_o df`, the moments of the time derivative ([`rate`]), bounds
//! `μ ± κσ`, the perturbation convergence report, and the Monte Carlo
//! ensemble's moments ([`ensemble`]).

pub mod convergence;
pub mod ensemble;
pub mod grid;
pub mod rate;

pub use convergence::{ConvergenceBand, convergence_bands};
pub use ensemble::Ensemble;
pub use grid::{FrequencyGrid, Spacing};
pub use rate::{RateShares, Stencils, rate_shares, rate_statistics};

use crate::solve::FrfChunk;

/// The EPSD `|o(ω_j, t_n)|²·S(f_j)` of one chunk at the output times
/// `times` (indices), where `psd_per_hz[j]` is the temporal one-sided per-Hz
/// input PSD at the chunk's frequencies: `epsd[(o * times.len() + k) * freqs + j]`.
pub fn epsd(chunk: &FrfChunk, psd_per_hz: &[f64], times: &[usize]) -> Vec<f64> {
    let l = chunk.freqs_hz.len();
    assert_eq!(psd_per_hz.len(), l, "one PSD value per frequency");
    let mut out = Vec::with_capacity(chunk.outputs * times.len() * l);
    for o in 0..chunk.outputs {
        for &n in times {
            out.extend((0..l).map(|j| chunk.norm_sqr(o, n, j) * psd_per_hz[j]));
        }
    }
    out
}

/// This chunk's share of `σ²(t_n)`: `Σ_j w_j·|o_j|²·S(f_j)` with the global
/// trapezoid weights `weights[j]` of the chunk's frequencies,
/// `variance[o * times + n]`. Shares of all chunks add up to `σ²`.
pub fn variance_share(chunk: &FrfChunk, psd_per_hz: &[f64], weights: &[f64]) -> Vec<f64> {
    let l = chunk.freqs_hz.len();
    assert_eq!(weights.len(), l, "one weight per frequency");
    let w: Vec<f64> = weights.iter().zip(psd_per_hz).map(|(w, s)| w * s).collect();
    (0..chunk.outputs * chunk.times)
        .map(|on| {
            let (o, n) = (on / chunk.times, on % chunk.times);
            (0..l).map(|j| w[j] * chunk.norm_sqr(o, n, j)).sum()
        })
        .collect()
}

/// `μ ∓ κσ` for every sample.
pub fn bounds(mean: &[f64], sd: &[f64], kappa: f64) -> (Vec<f64>, Vec<f64>) {
    mean.iter()
        .zip(sd)
        .map(|(m, s)| (m - kappa * s, m + kappa * s))
        .unzip()
}
