//! Monte Carlo batches of a spectral case: each batch simulates its samples
//! and reduces them to ensemble statistics ([`McBatchResult`]); the case's
//! batches combine, in batch order, into `mc.parquet` (mean, sd, the
//! fraction of samples outside the spectral bounds, the derivative's sd),
//! `mc_peaks.parquet` (every sample's extremes), `mc_paths.parquet`
//! (the sample histories the study keeps) and, with a fatigue check,
//! `mc_fatigue.parquet` (every sample's rainflow damage).

use serde_json::json;
use std::ops::Range;

use super::files::{StudyFolder, case_metadata, key_columns};
use super::results::{McBatchResult, Stored};
use super::spectral::Bounds;
use crate::case::ResolvedCase;
use crate::checks::fatigue::Fatigue;
use crate::checks::rainflow::rainflow;
use crate::error::{Error, Result};
use crate::plan::CasePlan;
use crate::solve::monte_carlo::{SampleSet, simulate};
use crate::stats::Stencils;
use crate::stats::ensemble::{self, Ensemble};
use crate::store::manifest::FileInfo;
use crate::store::parquet::{Column, Table};
use crate::study::format_number;

/// Sample histories Monte Carlo batch `batch` of case `cp` keeps for
/// `mc_paths.parquet`: the study's `monte_carlo.paths` from the first
/// batch, none from the others.
pub fn paths_kept(cp: &CasePlan, batch: usize) -> usize {
    match (&cp.case.doc.monte_carlo, batch) {
        (Some(m), 0) => m.paths as usize,
        _ => 0,
    }
}

/// Runs the samples `samples` of case `case_id` and reduces them to their
/// ensemble statistics: the moments per output and time of the values and
/// of their time derivative, the samples outside `bounds` at each time and
/// at any time, each sample's extremes per output, the first
/// `keep_paths` sample histories, and the rainflow cycles of each sample
/// of output `fatigue_output` (the fatigue check's moment).
pub fn batch(
    r: &ResolvedCase,
    samples: Range<u64>,
    bounds: &Bounds,
    keep_paths: usize,
    fatigue_output: Option<usize>,
    case_id: &str,
) -> Result<McBatchResult> {
    let mc = r
        .monte_carlo
        .as_ref()
        .expect("Monte Carlo jobs exist only for cases with a monte_carlo block");
    let obs = r.observables();
    let h = simulate(
        &r.system,
        &r.schedule,
        &obs,
        SampleSet {
            components: &mc.components,
            seed: mc.seed,
            range: samples,
        },
        mc.run_in,
        &r.weightings(),
    );
    let (times, n) = (h.times, h.samples);
    let mut values = Ensemble::empty(obs.len() * times);
    let mut rates = Ensemble::empty(obs.len() * times);
    values.count = n as f64;
    rates.count = n as f64;
    // Each sample's time derivative by the stencils of the spectral rate
    // moments (stats::rate), for an independent check of `sd_rate`.
    let stencils = Stencils::new(
        &r.schedule.grid,
        &r.system.crossing_times(r.schedule.grid.end()),
    );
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
            (values.mean[i], values.m2[i]) = ensemble::moments(vals);
            for (s, &x) in vals.iter().enumerate() {
                peak_max[o * n + s] = peak_max[o * n + s].max(x);
                peak_min[o * n + s] = peak_min[o * n + s].min(x);
                if x < bounds.lower[i] || x > bounds.upper[i] {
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
            (rates.mean[i], rates.m2[i]) = ensemble::moments(&rate);
        }
        ever[o] = out_ever.iter().filter(|&&b| b).count() as f64;
    }
    // Cycles in the output's unit, so the curve and the section apply later.
    let (mut cycles, mut cycle_counts) = (Vec::new(), Vec::new());
    if let Some(o) = fatigue_output {
        let mut path = vec![0.0; times];
        for s in 0..n {
            for (k, x) in path.iter_mut().enumerate() {
                *x = h.at(o, k)[s];
            }
            let c = rainflow(&path);
            cycle_counts.push(c.len() as f64);
            cycles.extend(c.iter().flat_map(|c| [c.range, c.count]));
        }
    }
    Ok(McBatchResult {
        outputs: obs.len(),
        times,
        values,
        rates,
        outside,
        ever_outside: ever,
        keep,
        paths,
        peak_max,
        peak_min,
        cycles,
        cycle_counts,
    })
}

/// A case's batches combined in batch order, so the result does not
/// depend on which thread ran which batch.
struct Combined {
    values: Ensemble,
    rates: Ensemble,
    /// Samples outside the bounds per output and time, and at some time per output.
    outside: Vec<f64>,
    ever: Vec<f64>,
    /// Per output, every sample's largest and smallest value in sample order.
    peaks: Vec<(Vec<f64>, Vec<f64>)>,
    /// The first batch's kept histories.
    paths: Vec<f64>,
    /// Every sample's rainflow cycles `(range, count)` of the fatigue
    /// check's output, and how many each sample has, in sample order.
    cycles: Vec<f64>,
    cycle_counts: Vec<f64>,
}

impl Combined {
    fn of(cp: &CasePlan, r: &ResolvedCase, stored: Stored) -> Result<Self> {
        let points = r.outputs.len() * r.schedule.grid.len();
        let n_out = r.outputs.len();
        let mut c = Combined {
            values: Ensemble::empty(points),
            rates: Ensemble::empty(points),
            outside: vec![0.0; points],
            ever: vec![0.0; n_out],
            peaks: vec![(Vec::new(), Vec::new()); n_out],
            paths: Vec::new(),
            cycles: Vec::new(),
            cycle_counts: Vec::new(),
        };
        for &j in &cp.mc {
            let b: McBatchResult = stored.load(j)?;
            c.values.merge(&b.values);
            c.rates.merge(&b.rates);
            for (o, x) in c.outside.iter_mut().zip(&b.outside) {
                *o += x;
            }
            for (e, x) in c.ever.iter_mut().zip(&b.ever_outside) {
                *e += x;
            }
            let nb = b.samples();
            for (o, p) in c.peaks.iter_mut().enumerate() {
                p.0.extend_from_slice(&b.peak_max[o * nb..(o + 1) * nb]);
                p.1.extend_from_slice(&b.peak_min[o * nb..(o + 1) * nb]);
            }
            c.cycles.extend_from_slice(&b.cycles);
            c.cycle_counts.extend_from_slice(&b.cycle_counts);
            if c.paths.is_empty() {
                c.paths = b.paths;
            }
        }
        Ok(c)
    }
}

/// Combines the Monte Carlo batches of case `cp` (model `r`) and writes its
/// Monte Carlo files; with the notes of how many samples left the bounds.
pub fn reduce(
    cp: &CasePlan,
    r: &ResolvedCase,
    stored: Stored,
    folder: &StudyFolder,
) -> Result<(Vec<FileInfo>, Vec<String>)> {
    let c = Combined::of(cp, r, stored)?;
    let count = c.values.count;
    let names: Vec<String> = r.outputs.iter().map(|o| o.name.clone()).collect();
    let notes = names
        .iter()
        .zip(&c.ever)
        .map(|(n, e)| {
            format!(
                "case {}: {e} of {count} Monte Carlo samples of `{n}` leave μ ± {}σ at some time",
                cp.case.id, r.bounds_sigma
            )
        })
        .collect();
    let mut files = vec![folder.write(cp, "mc.parquet", mc_table(cp, r, &names, &c))?];
    let meta = || case_metadata(cp, vec![("samples".into(), format!("{count}"))]);
    let peaks = Table {
        columns: peaks_columns(cp, r, &c),
        metadata: meta(),
    };
    files.push(folder.write(cp, "mc_peaks.parquet", peaks)?);
    if let Some(columns) = paths_columns(cp, r, &c.paths) {
        let paths = Table {
            columns,
            metadata: meta(),
        };
        files.push(folder.write(cp, "mc_paths.parquet", paths)?);
    }
    if let Some(f) = Fatigue::of(&cp.case.doc) {
        let mut at = 0;
        let per_sample: Vec<f64> = c
            .cycle_counts
            .iter()
            .map(|&k| {
                let (from, to) = (at, at + 2 * k as usize);
                at = to;
                f.damage_of_cycles(&c.cycles[from..to])
            })
            .collect();
        let damage = Table {
            columns: damage_columns(cp, &r.outputs[f.output].name, &per_sample),
            metadata: meta(),
        };
        files.push(folder.write(cp, "mc_fatigue.parquet", damage)?);
    }
    Ok((files, notes))
}

/// `mc_fatigue.parquet`'s columns: `output, sample, damage` (one passage's
/// rainflow damage of every sample).
fn damage_columns(cp: &CasePlan, output: &str, damage: &[f64]) -> Vec<(String, Column)> {
    let n = damage.len();
    let mut columns = vec![("case".to_string(), Column::repeated_string(&cp.case.id, n))];
    for (k, v) in &cp.case.sweep {
        columns.push((k.clone(), crate::store::parquet::sweep_column(v, n)));
    }
    columns.extend([
        ("output".to_string(), Column::repeated_string(output, n)),
        (
            "sample".to_string(),
            Column::Float64((0..n).map(|s| s as f64).collect()),
        ),
        ("damage".to_string(), Column::Float64(damage.to_vec())),
    ]);
    columns
}

/// `mc.parquet`: `output, t, mean, sd` as docs/outputs.md describes, plus `outside`,
/// the fraction of samples outside the spectral `μ ± κσ` at that time, and
/// `sd_rate`, the standard deviation of the samples' time derivative.
fn mc_table(cp: &CasePlan, r: &ResolvedCase, names: &[String], c: &Combined) -> Table {
    let (times, n_out) = (r.schedule.grid.len(), r.outputs.len());
    let count = c.values.count;
    let mc = r
        .monte_carlo
        .as_ref()
        .expect("a case with Monte Carlo jobs has the block");
    let ever: serde_json::Map<String, serde_json::Value> = names
        .iter()
        .zip(&c.ever)
        .map(|(n, e)| (n.clone(), json!(e / count)))
        .collect();
    let mut columns = key_columns(cp, times);
    columns.extend([
        (
            "t".to_string(),
            Column::Float64(r.schedule.grid.times().repeat(n_out)),
        ),
        ("mean".to_string(), Column::Float64(c.values.mean.clone())),
        ("sd".to_string(), Column::Float64(c.values.sd())),
        (
            "outside".to_string(),
            Column::Float64(c.outside.iter().map(|x| x / count).collect()),
        ),
        ("sd_rate".to_string(), Column::Float64(c.rates.sd())),
    ]);
    Table {
        columns,
        metadata: case_metadata(
            cp,
            vec![
                ("samples".into(), format!("{count}")),
                ("seed".into(), mc.seed.to_string()),
                ("run_in".into(), format_number(mc.run_in)),
                ("components".into(), mc.components.omega.len().to_string()),
                ("bounds_sigma".into(), format_number(r.bounds_sigma)),
                (
                    "outside_ever".into(),
                    serde_json::Value::Object(ever).to_string(),
                ),
            ],
        ),
    }
}

/// `mc_peaks.parquet`'s columns: every sample's extremes per output.
fn peaks_columns(cp: &CasePlan, r: &ResolvedCase, c: &Combined) -> Vec<(String, Column)> {
    let per = c.values.count as usize;
    let mut columns = key_columns(cp, per);
    let sample: Vec<f64> = (0..per).map(|s| s as f64).collect();
    columns.extend([
        (
            "sample".to_string(),
            Column::Float64(sample.repeat(r.outputs.len())),
        ),
        (
            "max".to_string(),
            Column::Float64(c.peaks.iter().flat_map(|p| p.0.clone()).collect()),
        ),
        (
            "min".to_string(),
            Column::Float64(c.peaks.iter().flat_map(|p| p.1.clone()).collect()),
        ),
    ]);
    columns
}

/// `mc_paths.parquet`'s columns, long rows output, sample, t from
/// `paths[(o * times + k) * keep + p]`; `None` when no history is kept.
fn paths_columns(cp: &CasePlan, r: &ResolvedCase, paths: &[f64]) -> Option<Vec<(String, Column)>> {
    let (times, n_out) = (r.schedule.grid.len(), r.outputs.len());
    let keep = paths.len() / (n_out * times).max(1);
    if keep == 0 {
        return None;
    }
    let t_grid = r.schedule.grid.times();
    let mut columns = key_columns(cp, keep * times);
    let mut sample = Vec::with_capacity(n_out * keep * times);
    let mut t = Vec::with_capacity(sample.capacity());
    let mut value = Vec::with_capacity(sample.capacity());
    for o in 0..n_out {
        for p in 0..keep {
            for (k, &tk) in t_grid.iter().enumerate() {
                sample.push(p as f64);
                t.push(tk);
                value.push(paths[(o * times + k) * keep + p]);
            }
        }
    }
    columns.extend([
        ("sample".to_string(), Column::Float64(sample)),
        ("t".to_string(), Column::Float64(t)),
        ("value".to_string(), Column::Float64(value)),
    ]);
    Some(columns)
}
