//! The reduction of a case: job results → μ(t), σ(t), bounds, EPSD →
//! `moments.parquet` and `epsd.parquet`.

use rayon::prelude::*;
use serde_json::json;
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};
use crate::plan::{CasePlan, Job};
use crate::solve::{Method, PerturbationFigures};
use crate::stats::{ConvergenceBand, bounds, convergence_bands, rate_statistics};
use crate::store::checkpoint::ReadOnly;
use crate::store::parquet::{Column, Table, sweep_column};
use crate::store::{Blob, Staging, sha256_hex};

/// A file written for a case, for the manifest.
#[derive(Debug, Clone, PartialEq)]
pub struct WrittenFile {
    /// Relative to the study folder.
    pub path: String,
    pub sha256: String,
    pub rows: usize,
    pub bytes: usize,
}

/// What the reduction of one case produced.
#[derive(Debug, Clone)]
pub struct CaseOutcome {
    pub files: Vec<WrittenFile>,
    /// The spectral bounds, kept for the case's Monte Carlo batches.
    pub bounds: Bounds,
    /// Monte Carlo notes (samples outside the bounds).
    pub mc_notes: Vec<String>,
    pub convergence: Vec<ConvergenceBand>,
    pub warnings: Vec<String>,
    /// The case's engineering checks (empty without `checks`).
    pub checks: Vec<crate::checks::CheckRow>,
}

pub(crate) fn array<'a>(blob: &'a Blob, name: &str, key: &str) -> Result<&'a [f64]> {
    blob.get(name).ok_or_else(|| Error::Corrupt {
        path: PathBuf::from(format!("job {key}")),
        message: format!("the job result has no `{name}` array; run with --force to recompute"),
    })
}

/// The results of `cp`'s FRF jobs in job order, read (and hash-checked) on
/// the pool: callers sum them in this order, so the same bits.
fn frf_results(cp: &CasePlan, jobs: &[Job], reader: &ReadOnly) -> Result<Vec<Blob>> {
    cp.frf
        .par_iter()
        .map(|&ji| reader.load(&jobs[ji].key))
        .collect()
}

/// Assembles and writes the result files of `case` into `study_dir/<case id>/`.
pub fn reduce_case(
    cp: &CasePlan,
    jobs: &[Job],
    reader: &ReadOnly,
    study_dir: &Path,
    staging: &Staging,
) -> Result<CaseOutcome> {
    let r = cp.spectral();
    let times = r.schedule.grid.len();
    let n_out = r.outputs.len();
    let amplitude = r.spectrum.amplitude();

    let mean_key = &jobs[cp.mean].key;
    let mean_blob = reader.load(mean_key)?;
    let mean = array(&mean_blob, "mean", mean_key)?.to_vec();

    let te = r.epsd_times();
    let nf = r.freqs.len();
    let mut variance = vec![0.0; n_out * times];
    // λ2, E[XẊ], λ1 of the derivative (stats::rate), summed like σ².
    let mut rate = [(); 3].map(|_| vec![0.0; n_out * times]);
    let mut epsd = vec![0.0; n_out * te.len() * nf];
    let mut figures = Vec::new();
    for (&ji, blob) in cp.frf.iter().zip(frf_results(cp, jobs, reader)?) {
        let job = &jobs[ji];
        let crate::plan::JobKind::Frf { range, .. } = &job.kind else {
            unreachable!("frf jobs are FRF chunks")
        };
        for (v, s) in variance.iter_mut().zip(array(&blob, "variance", &job.key)?) {
            *v += s;
        }
        for (sum, name) in rate
            .iter_mut()
            .zip(["rate_lambda2", "rate_cross", "rate_lambda1"])
        {
            for (v, s) in sum.iter_mut().zip(array(&blob, name, &job.key)?) {
                *v += s;
            }
        }
        let e = array(&blob, "epsd", &job.key)?;
        let l = range.len();
        for o in 0..n_out {
            for k in 0..te.len() {
                let src = (o * te.len() + k) * l;
                let dst = (o * te.len() + k) * nf + range.start;
                for (d, s) in epsd[dst..dst + l].iter_mut().zip(&e[src..src + l]) {
                    *d = amplitude * s;
                }
            }
        }
        if let Method::Perturbation { order } = r.method {
            figures.push(PerturbationFigures {
                order,
                outputs: n_out,
                freqs_hz: r.freqs.hz[range.clone()].to_vec(),
                term_max: array(&blob, "term_max", &job.key)?.to_vec(),
            });
        }
    }
    let sd: Vec<f64> = variance.iter().map(|v| (amplitude * v).sqrt()).collect();
    let [l2, cross, l1] = &rate;
    let (sd_rate, (corr_rate, bandwidth)): (Vec<f64>, (Vec<f64>, Vec<f64>)) = (0..n_out * times)
        .map(|i| {
            let (s, rho, q) = rate_statistics(
                amplitude * variance[i],
                amplitude * l2[i],
                amplitude * cross[i],
                amplitude * l1[i],
            );
            (s, (rho, q))
        })
        .unzip();
    let (lower, upper) = bounds(&mean, &sd, r.bounds_sigma);
    let (lower_keep, upper_keep) = if cp.mc.is_empty() {
        (Vec::new(), Vec::new())
    } else {
        (lower.clone(), upper.clone())
    };

    let convergence = convergence_bands(&figures);
    let mut warnings = Vec::new();
    // One line per output, naming the band whose last term is largest; every
    // band's figures are in the manifest.
    for (o, out) in r.outputs.iter().enumerate() {
        let bad: Vec<&ConvergenceBand> = convergence
            .iter()
            .filter(|b| b.output == o && b.diverging)
            .collect();
        let Some(worst) = bad.iter().max_by(|a, b| {
            a.ratios
                .last()
                .unwrap_or(&0.0)
                .total_cmp(b.ratios.last().unwrap_or(&0.0))
        }) else {
            continue;
        };
        warnings.push(format!(
            "case {}: the perturbation series of output `{}` does not converge in {} of {} frequency bands \
             (worst {:.3}–{:.3} Hz: max|o_k|/max|o_0| for k = 1… = {}); its σ is not reliable — use \
             `solver.method: exact` (all figures in manifest.json)",
            cp.case.id,
            out.name,
            bad.len(),
            convergence.iter().filter(|b| b.output == o).count(),
            worst.lo_hz,
            worst.hi_hz,
            worst.ratios.iter().map(|x| format!("{x:.3}")).collect::<Vec<_>>().join(", ")
        ));
    }

    let epsd_units: serde_json::Map<String, serde_json::Value> = r
        .outputs
        .iter()
        .map(|o| (o.name.clone(), json!(format!("({})^2/Hz", o.unit))))
        .collect();

    let t_grid = r.schedule.grid.times();
    let rows = n_out * times;
    let mut moments = Table {
        columns: key_columns(cp, times),
        metadata: case_metadata(
            cp,
            vec![(
                "bounds_sigma".into(),
                crate::study::format_number(r.bounds_sigma),
            )],
        ),
    };
    debug_assert_eq!(moments.rows(), rows);
    moments.columns.extend([
        ("t".to_string(), Column::Float64(t_grid.repeat(n_out))),
        ("mean".to_string(), Column::Float64(mean)),
        ("sd".to_string(), Column::Float64(sd)),
        ("lower".to_string(), Column::Float64(lower)),
        ("upper".to_string(), Column::Float64(upper)),
        ("sd_rate".to_string(), Column::Float64(sd_rate)),
        ("corr_rate".to_string(), Column::Float64(corr_rate)),
        ("bandwidth".to_string(), Column::Float64(bandwidth)),
    ]);

    let mut epsd_table = Table {
        columns: key_columns(cp, te.len() * nf),
        metadata: case_metadata(
            cp,
            vec![(
                "epsd_units".into(),
                serde_json::Value::Object(epsd_units).to_string(),
            )],
        ),
    };
    let t_epsd: Vec<f64> = te
        .iter()
        .flat_map(|&n| std::iter::repeat_n(t_grid[n], nf))
        .collect();
    epsd_table.columns.extend([
        ("t".to_string(), Column::Float64(t_epsd.repeat(n_out))),
        (
            "f_hz".to_string(),
            Column::Float64(r.freqs.hz.repeat(n_out * te.len())),
        ),
        ("epsd".to_string(), Column::Float64(epsd)),
    ]);

    let (moments, epsd) = rayon::join(
        || write_table(study_dir, cp, "moments.parquet", moments, staging),
        || write_table(study_dir, cp, "epsd.parquet", epsd_table, staging),
    );
    let files = vec![moments?, epsd?];
    Ok(CaseOutcome {
        files,
        bounds: Bounds {
            lower: lower_keep,
            upper: upper_keep,
        },
        mc_notes: Vec::new(),
        convergence,
        warnings,
        checks: Vec::new(),
    })
}

/// The μ ± κσ bounds of a case from its stored mean and FRF results, with
/// the arithmetic of [`reduce_case`] (same order, so the same bits): what a
/// shard's Monte Carlo batches count against without the case's files.
pub fn case_bounds(cp: &CasePlan, jobs: &[Job], reader: &ReadOnly) -> Result<Bounds> {
    let r = cp.spectral();
    let mean_key = &jobs[cp.mean].key;
    let mean_blob = reader.load(mean_key)?;
    let mean = array(&mean_blob, "mean", mean_key)?;
    let mut variance = vec![0.0; r.outputs.len() * r.schedule.grid.len()];
    for (&ji, blob) in cp.frf.iter().zip(frf_results(cp, jobs, reader)?) {
        let key = &jobs[ji].key;
        for (v, s) in variance.iter_mut().zip(array(&blob, "variance", key)?) {
            *v += s;
        }
    }
    let amplitude = r.spectrum.amplitude();
    let sd: Vec<f64> = variance.iter().map(|v| (amplitude * v).sqrt()).collect();
    let (lower, upper) = bounds(mean, &sd, r.bounds_sigma);
    Ok(Bounds { lower, upper })
}

/// The spectral moments a case's Monte Carlo batches are compared with.
#[derive(Debug, Clone, PartialEq)]
pub struct Bounds {
    pub lower: Vec<f64>,
    pub upper: Vec<f64>,
}

/// Adds a batch of `nb` samples (means `mb`, squared deviations `m2b`) to
/// running statistics of `count` samples, exactly (Chan, Golub & LeVeque's
/// pairwise update).
fn combine(mean: &mut [f64], m2: &mut [f64], count: f64, mb: &[f64], m2b: &[f64], nb: f64) {
    let total = count + nb;
    for i in 0..mean.len() {
        let delta = mb[i] - mean[i];
        mean[i] += delta * nb / total;
        m2[i] += m2b[i] + delta * delta * count * nb / total;
    }
}

/// Combines the Monte Carlo batches of a case (in batch order, so the
/// result does not depend on which thread ran which batch) and writes
/// `mc.parquet`: `output, t, mean, sd` per the contract, plus `outside`,
/// the fraction of samples outside the spectral `μ ± κσ` at that time, and
/// `sd_rate`, the standard deviation of the samples' time derivative.
pub fn reduce_mc(
    cp: &CasePlan,
    jobs: &[Job],
    reader: &ReadOnly,
    study_dir: &Path,
    staging: &Staging,
) -> Result<(Vec<WrittenFile>, Vec<String>)> {
    let r = cp.spectral();
    let times = r.schedule.grid.len();
    let n_out = r.outputs.len();
    let (mut count, mut mean, mut m2) =
        (0.0f64, vec![0.0; n_out * times], vec![0.0; n_out * times]);
    let (mut rate_mean, mut rate_m2) = (vec![0.0; n_out * times], vec![0.0; n_out * times]);
    let mut outside = vec![0.0; n_out * times];
    let mut ever = vec![0.0; n_out];
    // Per output, every sample's extremes in sample order; the kept histories.
    let mut peaks: Vec<(Vec<f64>, Vec<f64>)> = vec![(Vec::new(), Vec::new()); n_out];
    let mut paths: Vec<f64> = Vec::new();
    for &ji in &cp.mc {
        let key = &jobs[ji].key;
        let blob = reader.load(key)?;
        let nb = array(&blob, "count", key)?[0];
        let (mb, m2b) = (array(&blob, "mean", key)?, array(&blob, "m2", key)?);
        combine(&mut mean, &mut m2, count, mb, m2b, nb);
        let (rb, r2b) = (
            array(&blob, "rate_mean", key)?,
            array(&blob, "rate_m2", key)?,
        );
        combine(&mut rate_mean, &mut rate_m2, count, rb, r2b, nb);
        let total = count + nb;
        for (o, b) in outside.iter_mut().zip(array(&blob, "outside", key)?) {
            *o += b;
        }
        for (e, b) in ever.iter_mut().zip(array(&blob, "ever_outside", key)?) {
            *e += b;
        }
        let (hi, lo) = (
            array(&blob, "peak_max", key)?,
            array(&blob, "peak_min", key)?,
        );
        let nbu = nb as usize;
        for (o, p) in peaks.iter_mut().enumerate() {
            p.0.extend_from_slice(&hi[o * nbu..(o + 1) * nbu]);
            p.1.extend_from_slice(&lo[o * nbu..(o + 1) * nbu]);
        }
        if paths.is_empty() {
            paths = array(&blob, "paths", key)?.to_vec();
        }
        count = total;
    }
    let sd: Vec<f64> = m2.iter().map(|x| (x / (count - 1.0)).sqrt()).collect();
    let sd_rate: Vec<f64> = rate_m2.iter().map(|x| (x / (count - 1.0)).sqrt()).collect();
    let fraction: Vec<f64> = outside.iter().map(|x| x / count).collect();
    let mc = r
        .monte_carlo
        .as_ref()
        .expect("a case with Monte Carlo jobs has the block");
    let names: Vec<String> = r.outputs.iter().map(|o| o.name.clone()).collect();
    let ever_map: serde_json::Map<String, serde_json::Value> = names
        .iter()
        .zip(&ever)
        .map(|(n, e)| (n.clone(), json!(e / count)))
        .collect();
    let mut columns = key_columns(cp, times);
    columns.extend([
        (
            "t".to_string(),
            Column::Float64(r.schedule.grid.times().repeat(n_out)),
        ),
        ("mean".to_string(), Column::Float64(mean)),
        ("sd".to_string(), Column::Float64(sd)),
        ("outside".to_string(), Column::Float64(fraction)),
        ("sd_rate".to_string(), Column::Float64(sd_rate)),
    ]);
    let table = Table {
        columns,
        metadata: case_metadata(
            cp,
            vec![
                ("samples".into(), format!("{count}")),
                ("seed".into(), mc.seed.to_string()),
                ("run_in".into(), crate::study::format_number(mc.run_in)),
                ("components".into(), mc.components.omega.len().to_string()),
                (
                    "bounds_sigma".into(),
                    crate::study::format_number(r.bounds_sigma),
                ),
                (
                    "outside_ever".into(),
                    serde_json::Value::Object(ever_map).to_string(),
                ),
            ],
        ),
    };
    let mut files = vec![write_table(study_dir, cp, "mc.parquet", table, staging)?];
    let meta = || case_metadata(cp, vec![("samples".into(), format!("{count}"))]);

    let per = count as usize;
    let mut columns = key_columns(cp, per);
    let sample: Vec<f64> = (0..per).map(|s| s as f64).collect();
    columns.extend([
        ("sample".to_string(), Column::Float64(sample.repeat(n_out))),
        (
            "max".to_string(),
            Column::Float64(peaks.iter().flat_map(|p| p.0.clone()).collect()),
        ),
        (
            "min".to_string(),
            Column::Float64(peaks.iter().flat_map(|p| p.1.clone()).collect()),
        ),
    ]);
    let table = Table {
        columns,
        metadata: meta(),
    };
    files.push(write_table(
        study_dir,
        cp,
        "mc_peaks.parquet",
        table,
        staging,
    )?);

    // `paths[(o * times + k) * keep + p]` → long rows output, sample, t.
    let keep = paths.len() / (n_out * times).max(1);
    if keep > 0 {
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
        let table = Table {
            columns,
            metadata: meta(),
        };
        files.push(write_table(
            study_dir,
            cp,
            "mc_paths.parquet",
            table,
            staging,
        )?);
    }
    let notes = names
        .iter()
        .zip(&ever)
        .map(|(n, e)| {
            format!(
                "case {}: {e} of {count} Monte Carlo samples of `{n}` leave μ ± {}σ at some time",
                cp.case.id, r.bounds_sigma
            )
        })
        .collect();
    Ok((files, notes))
}

/// The leading columns of every table of a case: `case`, one column per
/// swept key, and `output` (each output's `per_output` rows contiguous).
pub(crate) fn key_columns(cp: &CasePlan, per_output: usize) -> Vec<(String, Column)> {
    let outputs = output_units(cp);
    let rows = outputs.len() * per_output;
    let mut cols = vec![(
        "case".to_string(),
        Column::repeated_string(&cp.case.id, rows),
    )];
    for (k, v) in &cp.case.sweep {
        cols.push((k.clone(), sweep_column(v, rows)));
    }
    cols.push((
        "output".to_string(),
        Column::Dictionary {
            keys: (0..outputs.len())
                .flat_map(|o| std::iter::repeat_n(o as i32, per_output))
                .collect(),
            values: outputs.iter().map(|o| o.0.clone()).collect(),
        },
    ));
    cols
}

/// `(name, unit)` of every output of a spectral or deterministic case.
fn output_units(cp: &CasePlan) -> Vec<(String, &'static str)> {
    match &cp.history {
        Some(h) => h.outputs(),
        None => cp
            .spectral()
            .outputs
            .iter()
            .map(|o| (o.name.clone(), o.unit))
            .collect(),
    }
}

/// The key-value metadata every table of a case carries (program, study,
/// case, the unit of every output), then `extra`.
pub(crate) fn case_metadata(cp: &CasePlan, extra: Vec<(String, String)>) -> Vec<(String, String)> {
    let units: serde_json::Map<String, serde_json::Value> = output_units(cp)
        .into_iter()
        .map(|(name, unit)| (name, json!(unit)))
        .collect();
    let mut m = vec![
        (
            "vbi_study.version".to_string(),
            env!("CARGO_PKG_VERSION").to_string(),
        ),
        ("vbi_study.study".to_string(), cp.case.doc.name.clone()),
        ("vbi_study.case".to_string(), cp.case.id.clone()),
        (
            "units".to_string(),
            serde_json::Value::Object(units).to_string(),
        ),
    ];
    m.extend(extra);
    m
}

/// Encodes a table and writes it atomically into the case's folder.
pub(crate) fn write_table(
    study_dir: &Path,
    cp: &CasePlan,
    name: &str,
    table: Table,
    staging: &Staging,
) -> Result<WrittenFile> {
    let rows = table.rows();
    let bytes = table.to_parquet()?;
    staging.write(&study_dir.join(&cp.case.id).join(name), &bytes)?;
    Ok(WrittenFile {
        path: format!("{}/{name}", cp.case.id),
        sha256: sha256_hex(&bytes),
        rows,
        bytes: bytes.len(),
    })
}
