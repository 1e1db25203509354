//! One case end to end in memory: FRF chunks solved in parallel, reduced to
//! `σ(t)` and the convergence figures. The runner does the same through
//! resumable jobs; this is the library's direct path, used by tests,
//! examples and benchmarks.

use rayon::prelude::*;

use crate::model::{Observable, System};
use crate::solve::{Method, PerturbationFigures, Schedule, maps_for, solve_chunk};
use crate::stats::{FrequencyGrid, variance_share};

/// `σ_o(t_n)` at `sd[o * times + n]`, with the perturbation figures of every
/// chunk (empty for the exact method).
#[derive(Debug, Clone, PartialEq)]
pub struct Spectral {
    pub times: usize,
    pub sd: Vec<f64>,
    pub figures: Vec<PerturbationFigures>,
}

impl Spectral {
    pub fn sd(&self, output: usize, n: usize) -> f64 {
        self.sd[output * self.times + n]
    }

    pub fn series(&self, output: usize) -> &[f64] {
        &self.sd[output * self.times..(output + 1) * self.times]
    }
}

/// σ(t) of every observable for the input PSD `psd_per_hz(f)` (one-sided,
/// per Hz, temporal), chunks of `chunk` frequencies solved on rayon.
pub fn spectral_sd(
    sys: &System,
    schedule: &Schedule,
    freqs: &FrequencyGrid,
    observables: &[Observable],
    method: Method,
    psd_per_hz: impl Fn(f64) -> f64 + Sync,
    chunk: usize,
) -> Spectral {
    let maps = maps_for(sys, schedule, observables, method, &freqs.hz, true);
    let parts: Vec<(Vec<f64>, Option<PerturbationFigures>)> = freqs
        .chunks(chunk)
        .into_par_iter()
        .map(|r| {
            let f = &freqs.hz[r.clone()];
            let psd: Vec<f64> = f.iter().map(|&x| psd_per_hz(x)).collect();
            let (c, figs) = solve_chunk(sys, schedule, f, observables, method, maps.as_ref());
            (variance_share(&c, &psd, &freqs.weights[r]), figs)
        })
        .collect();
    let mut var = vec![0.0; observables.len() * schedule.grid.len()];
    let mut figures = Vec::new();
    for (share, figs) in parts {
        for (v, s) in var.iter_mut().zip(share) {
            *v += s;
        }
        figures.extend(figs);
    }
    Spectral {
        times: schedule.grid.len(),
        sd: var.into_iter().map(f64::sqrt).collect(),
        figures,
    }
}
