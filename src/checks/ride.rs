//! The comfort check's evaluation on a case's files: each unweighted
//! car-body acceleration's EPSD (`epsd.parquet`) and mean
//! (`moments.parquet`) give the `W_b`-weighted mean square for the EN 12299
//! index and the record's band variances for Sperling's Wz
//! ([`crate::comfort::index`] holds the definitions).

use std::path::Path;

use super::{CheckRow, Kind, col};
use crate::comfort::index::{
    band_powers, en12299_rating, en12299_vertical, sperling_rating, sperling_wz, third_octave_bands,
};
use crate::comfort::{Filter, Weighting};
use crate::error::{Error, Result};
use crate::stats::FrequencyGrid;
use crate::store::parquet::{self, ReadTable};
use crate::study::format::ComfortCheck;

/// One output's EPSD: its times and `S(f_j, t_k)` at `epsd[k][j]`.
struct Epsd {
    t: Vec<f64>,
    values: Vec<Vec<f64>>,
}

fn read_epsd(table: &ReadTable, path: &Path, output: &str, freqs: &FrequencyGrid) -> Result<Epsd> {
    let rows = table.rows_of(output);
    let (t, f, s) = (
        col(table, "t", path)?,
        col(table, "f_hz", path)?,
        col(table, "epsd", path)?,
    );
    let nf = freqs.hz.len();
    let corrupt = |message: String| Error::Corrupt {
        path: path.to_path_buf(),
        message,
    };
    if !rows.len().is_multiple_of(nf) || rows.is_empty() {
        return Err(corrupt(format!(
            "output `{output}` has {} EPSD rows, not a multiple of the {nf} frequencies",
            rows.len()
        )));
    }
    let mut e = Epsd {
        t: Vec::new(),
        values: Vec::new(),
    };
    for block in rows.chunks(nf) {
        for (j, &i) in block.iter().enumerate() {
            if (f[i] - freqs.hz[j]).abs() > 1e-9 * freqs.hz[j] {
                return Err(corrupt(format!(
                    "output `{output}`: EPSD frequency {} Hz where the study's grid has {} Hz",
                    f[i], freqs.hz[j]
                )));
            }
        }
        e.t.push(t[block[0]]);
        e.values.push(block.iter().map(|&i| s[i]).collect());
    }
    Ok(e)
}

/// The comfort rows (EN 12299 and Sperling) of each output in `outputs`.
pub fn evaluate(
    check: &ComfortCheck,
    outputs: &[&str],
    freqs: &FrequencyGrid,
    moments: &ReadTable,
    case_dir: &Path,
) -> Result<Vec<CheckRow>> {
    let ep = case_dir.join("epsd.parquet");
    let epsd_table = parquet::read(&ep)?;
    let mp = case_dir.join("moments.parquet");
    let limit = check.limit.unwrap_or(check.level.limit());
    let mut rows = Vec::new();
    for &name in outputs {
        let e = read_epsd(&epsd_table, &ep, name, freqs)?;
        let r = moments.rows_of(name);
        let (t_all, m_all) = (col(moments, "t", &mp)?, col(moments, "mean", &mp)?);
        let t: Vec<f64> = r.iter().map(|&i| t_all[i]).collect();
        let mean: Vec<f64> = r.iter().map(|&i| m_all[i]).collect();
        let dt = if t.len() > 1 { t[1] - t[0] } else { 1.0 };

        // EN 12299: W_b-weighted mean square μ_w² + σ_w² on the moments'
        // grid, the mean through the digital W_b filter from rest (as the
        // weighted outputs' mean is), σ_w² = Σ_j w_j |W_b(f_j)|² S(f_j, t)
        // at the EPSD times, linear between them and held after the last.
        let mut weighted_mean = mean.clone();
        Filter::new(Weighting::Wb, dt).apply(&mut weighted_mean);
        let gains: Vec<f64> = freqs
            .hz
            .iter()
            .zip(&freqs.weights)
            .map(|(&f, &w)| w * Weighting::Wb.power(f))
            .collect();
        let var_at: Vec<f64> = e
            .values
            .iter()
            .map(|s| gains.iter().zip(s).map(|(g, s)| g * s).sum())
            .collect();
        let mean_square: Vec<f64> = t
            .iter()
            .zip(&weighted_mean)
            .map(|(&x, m)| m * m + interpolate(&e.t, &var_at, x))
            .collect();
        let n = en12299_vertical(&t, &mean_square);
        let mut row = CheckRow::index(Kind::ComfortEn12299, name, limit, n, en12299_rating(n));
        // The classes are N < bound.
        row.passed = n < limit;
        rows.push(row);

        // Sperling: the record's band variances, the time-averaged EPSD plus
        // the mean's periodogram.
        let bands = third_octave_bands();
        let edges: Vec<(f64, f64)> = bands.iter().map(|b| (b.1, b.2)).collect();
        let mut variance = band_powers(&mean, dt, &edges);
        let averaged = time_average(&e, t[t.len() - 1]);
        for ((&f, &w), g) in freqs.hz.iter().zip(&freqs.weights).zip(&averaged) {
            if let Some(b) = edges.iter().position(|&(lo, hi)| f >= lo && f < hi) {
                variance[b] += w * g;
            }
        }
        let wz = sperling_wz(&bands, &variance);
        rows.push(CheckRow::index(
            Kind::ComfortSperling,
            name,
            check.sperling_limit,
            wz,
            sperling_rating(wz),
        ));
    }
    Ok(rows)
}

/// `y` at `x` from samples `(xs, ys)`: linear between them, held beyond.
fn interpolate(xs: &[f64], ys: &[f64], x: f64) -> f64 {
    let j = xs.partition_point(|&s| s <= x);
    if j == 0 {
        return ys[0];
    }
    if j == xs.len() {
        return ys[j - 1];
    }
    let u = (x - xs[j - 1]) / (xs[j] - xs[j - 1]);
    ys[j - 1] + u * (ys[j] - ys[j - 1])
}

/// The EPSD averaged over the window from its first time to `end` per
/// frequency: the trapezoid rule between its times, the last one held to
/// `end` (when `epsd.every` does not divide the window).
fn time_average(e: &Epsd, end: f64) -> Vec<f64> {
    let (n, nf) = (e.t.len(), e.values[0].len());
    let span = end - e.t[0];
    if n == 1 || span <= 0.0 {
        return e.values[0].clone();
    }
    let mut avg = vec![0.0; nf];
    for k in 1..n {
        let h = 0.5 * (e.t[k] - e.t[k - 1]) / span;
        for (a, (x, y)) in avg.iter_mut().zip(e.values[k - 1].iter().zip(&e.values[k])) {
            *a += h * (x + y);
        }
    }
    let tail = (end - e.t[n - 1]).max(0.0) / span;
    for (a, x) in avg.iter_mut().zip(&e.values[n - 1]) {
        *a += tail * x;
    }
    avg
}
