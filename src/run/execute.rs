//! Running one job: a mean solve or one FRF chunk, into a [`Blob`].
//!
//! FRF results are stored for the unit-amplitude spectrum shape (`k·A_r = 1`),
//! so every case that differs only in class or safety factor reads the same
//! result and rescales it.

use crate::case::ResolvedCase;
use crate::error::{Error, Result};
use crate::plan::JobKind;
use crate::solve::monte_carlo::simulate;
use crate::solve::{FrfChunk, Method, StepMaps, solve_chunk, solve_mean};
use crate::stats::{Stencils, epsd, rate_shares, variance_share};
use crate::store::Blob;
use std::ops::Range;

/// Runs a mean, FRF or history job of case `cp`; an exact FRF job through
/// `maps` when given ([`crate::solve::maps_for`] of the case).
pub fn run_case_job(
    kind: &JobKind,
    cp: &crate::plan::CasePlan,
    maps: Option<&StepMaps>,
) -> Result<Blob> {
    match (kind, &cp.history) {
        (JobKind::History, Some(h)) => super::history::run_job(h, &cp.case.id),
        _ => run_job(kind, cp.spectral(), &cp.case.id, maps),
    }
}

/// Runs a job of case `case_id` (named in errors).
pub fn run_job(
    kind: &JobKind,
    r: &ResolvedCase,
    case_id: &str,
    maps: Option<&StepMaps>,
) -> Result<Blob> {
    let obs = r.observables();
    let times = r.schedule.grid.len();
    let mut blob = Blob::default();
    match kind {
        JobKind::MonteCarlo { .. } => unreachable!("Monte Carlo jobs run through run_mc_job"),
        JobKind::History => unreachable!("history jobs run through run_case_job"),
        JobKind::Mean => {
            let mean = solve_mean(&r.system, &r.schedule, &obs);
            if let Some(i) = mean.values.iter().position(|x| !x.is_finite()) {
                let (o, n) = (i / times, i % times);
                return Err(Error::Solver(format!(
                    "case {case_id}: the mean response of output `{}` is not finite at t = {} s",
                    r.outputs[o].name,
                    r.schedule.grid.time(n)
                )));
            }
            blob.push("mean", vec![obs.len(), times], mean.values);
        }
        JobKind::Frf { range, .. } => {
            let freqs = &r.freqs.hz[range.clone()];
            let (chunk, figures) = solve_chunk(&r.system, &r.schedule, freqs, &obs, r.method, maps);
            check_finite(&chunk, r, case_id)?;
            let unit = r.spectrum.unit_shape();
            let psd: Vec<f64> = freqs
                .iter()
                .map(|&f| unit.temporal_per_hz(f, r.system.speed))
                .collect();
            let weights = &r.freqs.weights[range.clone()];
            let var = variance_share(&chunk, &psd, weights);
            blob.push("variance", vec![obs.len(), times], var);
            let crossings = r.system.crossing_times(r.schedule.grid.end());
            let stencils = Stencils::new(&r.schedule.grid, &crossings);
            let rate = rate_shares(&chunk, &psd, weights, &stencils);
            blob.push("rate_lambda2", vec![obs.len(), times], rate.lambda2);
            blob.push("rate_cross", vec![obs.len(), times], rate.cross);
            blob.push("rate_lambda1", vec![obs.len(), times], rate.lambda1);
            let te = r.epsd_times();
            let l = freqs.len();
            blob.push(
                "epsd",
                vec![obs.len(), te.len(), l],
                epsd(&chunk, &psd, &te),
            );
            if let (Some(f), Method::Perturbation { order }) = (figures, r.method) {
                blob.push("term_max", vec![obs.len(), order + 1, l], f.term_max);
            }
        }
    }
    Ok(blob)
}

/// A non-finite amplitude stops the job, naming case, output, time and frequency.
fn check_finite(chunk: &FrfChunk, r: &ResolvedCase, case_id: &str) -> Result<()> {
    let l = chunk.freqs_hz.len();
    let bad = chunk
        .re
        .iter()
        .zip(&chunk.im)
        .position(|(a, b)| !a.is_finite() || !b.is_finite());
    match bad {
        None => Ok(()),
        Some(i) => {
            let (o, n, j) = (i / (chunk.times * l), (i / l) % chunk.times, i % l);
            Err(Error::Solver(format!(
                "case {case_id}: the FRF of output `{}` is not finite at t = {} s, f = {} Hz; \
                 the integration is unstable — try more `solver.substeps`",
                r.outputs[o].name,
                r.schedule.grid.time(n),
                chunk.freqs_hz[j]
            )))
        }
    }
}

/// Sample histories Monte Carlo batch `batch` of case `cp` keeps for
/// `mc_paths.parquet`: the study's `monte_carlo.paths` from the first
/// batch, none from the others.
pub fn paths_kept(cp: &crate::plan::CasePlan, batch: usize) -> usize {
    match (&cp.case.doc.monte_carlo, batch) {
        (Some(m), 0) => m.paths as usize,
        _ => 0,
    }
}

/// Runs a batch of Monte Carlo samples and reduces it to its ensemble
/// statistics: count, mean and sum of squared deviations per output and
/// time, the same of the time derivative (combined across batches exactly,
/// by Chan's formula), the number of
/// samples outside the spectral bounds `[lower, upper]` at each time and at
/// any time, each sample's largest and smallest value per output, and the
/// first `keep_paths` sample histories.
pub fn run_mc_job(
    samples: Range<u64>,
    r: &ResolvedCase,
    lower: &[f64],
    upper: &[f64],
    keep_paths: usize,
    case_id: &str,
) -> Result<Blob> {
    let mc = r
        .monte_carlo
        .as_ref()
        .expect("Monte Carlo jobs exist only for cases with a monte_carlo block");
    let obs = r.observables();
    let h = simulate(
        &r.system,
        &r.schedule,
        &obs,
        &mc.components,
        mc.seed,
        samples,
        mc.run_in,
    );
    let (times, n) = (h.times, h.samples);
    let mut mean = vec![0.0; obs.len() * times];
    let mut m2 = vec![0.0; obs.len() * times];
    // Each sample's time derivative by the stencils of the spectral rate
    // moments (stats::rate), for an independent check of `sd_rate`.
    let stencils = Stencils::new(
        &r.schedule.grid,
        &r.system.crossing_times(r.schedule.grid.end()),
    );
    let mut rate_mean = vec![0.0; obs.len() * times];
    let mut rate_m2 = vec![0.0; obs.len() * times];
    let mut rate = vec![0.0; n];
    let mut outside = vec![0.0; obs.len() * times];
    let mut ever = vec![0.0; obs.len()];
    let keep = keep_paths.min(n);
    let mut paths = vec![0.0; obs.len() * times * keep];
    // Per-sample extremes over the window, for exceedance probabilities of any limit.
    let mut peak_max = vec![f64::NEG_INFINITY; obs.len() * n];
    let mut peak_min = vec![f64::INFINITY; obs.len() * n];
    for o in 0..obs.len() {
        let mut out_ever = vec![false; n];
        for k in 0..times {
            let vals = h.at(o, k);
            if let Some(s) = vals.iter().position(|x| !x.is_finite()) {
                return Err(Error::Solver(format!(
                    "case {case_id}: Monte Carlo sample {} of output `{}` is not finite at t = {} s",
                    s,
                    r.outputs[o].name,
                    r.schedule.grid.time(k)
                )));
            }
            let i = o * times + k;
            let m = vals.iter().sum::<f64>() / n as f64;
            mean[i] = m;
            m2[i] = vals.iter().map(|x| (x - m) * (x - m)).sum();
            for (s, &x) in vals.iter().enumerate() {
                peak_max[o * n + s] = peak_max[o * n + s].max(x);
                peak_min[o * n + s] = peak_min[o * n + s].min(x);
                if x < lower[i] || x > upper[i] {
                    outside[i] += 1.0;
                    out_ever[s] = true;
                }
            }
            for (p, &x) in vals[..keep].iter().enumerate() {
                paths[(o * times + k) * keep + p] = x;
            }
            let (first, weights) = &stencils.at[k];
            rate.fill(0.0);
            for (p, &c) in weights.iter().enumerate() {
                for (d, &x) in rate.iter_mut().zip(h.at(o, first + p)) {
                    *d += c * x;
                }
            }
            let m = rate.iter().sum::<f64>() / n as f64;
            rate_mean[i] = m;
            rate_m2[i] = rate.iter().map(|x| (x - m) * (x - m)).sum();
        }
        ever[o] = out_ever.iter().filter(|&&b| b).count() as f64;
    }
    let mut blob = Blob::default();
    blob.push("count", vec![1], vec![n as f64]);
    blob.push("mean", vec![obs.len(), times], mean);
    blob.push("m2", vec![obs.len(), times], m2);
    blob.push("rate_mean", vec![obs.len(), times], rate_mean);
    blob.push("rate_m2", vec![obs.len(), times], rate_m2);
    blob.push("outside", vec![obs.len(), times], outside);
    blob.push("ever_outside", vec![obs.len()], ever);
    blob.push("paths", vec![obs.len(), times, keep], paths);
    blob.push("peak_max", vec![obs.len(), n], peak_max);
    blob.push("peak_min", vec![obs.len(), n], peak_min);
    Ok(blob)
}
