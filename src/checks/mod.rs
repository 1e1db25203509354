//! Engineering checks of a case (study key `checks`): EN 1990 Annex A2 deck
//! vertical acceleration, car-body vertical acceleration (comfort, Table
//! A2.9) and the wheel unloading ratio ΔF/P. Each check reports per output
//! the worst `μ + κσ` of the checked quantity over the window, when it
//! happens, the margin to the limit, pass/fail, and the probability of
//! exceeding the limit at least once ([`exceedance`]); with Monte Carlo
//! results, also the fraction of samples that did (`mc_peaks.parquet`), with
//! its 99 % Wilson interval.
//!
//! Two more report an index against its limit: ride comfort (the EN 12299
//! vertical comfort index and Sperling's Wz, [`crate::comfort::index`]) and
//! fatigue (Miner damage by the EN 1993-1-9 curve, spectral and from the
//! Monte Carlo samples' rainflow counts, [`fatigue`]).
//!
//! Inputs are the case's result files, so the checks of a finished run can
//! be recomputed from the output folder alone.

pub mod exceedance;
pub mod fatigue;
pub mod rainflow;
mod ride;

use serde::{Deserialize, Serialize};
use statrs::distribution::{ContinuousCDF, Normal};
use std::path::Path;

use crate::error::Result;
use crate::stats::FrequencyGrid;
use crate::store::float::{f64_or_nan, pair_or_nan};
use crate::store::parquet::{self, Column, ReadTable, Table};
use crate::study::StudyDoc;
use crate::study::format::Checks;
use crate::study::validate::{CheckedKind, checked_outputs};
use exceedance::{Barrier, State, first_passage_probability};

/// Confidence of the Monte Carlo interval of the exceedance probability.
pub const MC_CONFIDENCE: f64 = 0.99;

/// The kinds of check.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Kind {
    DeckAcceleration,
    BodyAcceleration,
    WheelUnloading,
    /// EN 12299 vertical comfort index N_V.
    ComfortEn12299,
    /// Sperling's ride index Wz.
    ComfortSperling,
    /// Miner damage of the design passages.
    Fatigue,
}

impl Kind {
    pub fn name(self) -> &'static str {
        match self {
            Kind::DeckAcceleration => "deck_acceleration",
            Kind::BodyAcceleration => "body_acceleration",
            Kind::WheelUnloading => "wheel_unloading",
            Kind::ComfortEn12299 => "comfort_en12299",
            Kind::ComfortSperling => "comfort_sperling",
            Kind::Fatigue => "fatigue",
        }
    }

    /// Unit of the checked quantity (and of limit, worst and margin).
    pub fn unit(self) -> &'static str {
        match self {
            Kind::DeckAcceleration | Kind::BodyAcceleration => "m/s^2",
            _ => "1",
        }
    }

    /// Whether the check bounds `μ + κσ` (with an exceedance probability),
    /// rather than an index of the whole window.
    pub fn is_peak(self) -> bool {
        matches!(
            self,
            Kind::DeckAcceleration | Kind::BodyAcceleration | Kind::WheelUnloading
        )
    }
}

/// One check of one output (a row of `checks.parquet` and of the manifest;
/// NaN is written to the manifest as `null`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CheckRow {
    pub check: Kind,
    pub output: String,
    #[serde(deserialize_with = "f64_or_nan")]
    pub limit: f64,
    /// Largest `|μ| + κσ` (accelerations) or `(P − μ_F + κσ_F)/P` (unloading).
    #[serde(deserialize_with = "f64_or_nan")]
    pub worst: f64,
    /// When `worst` happens, s.
    #[serde(deserialize_with = "f64_or_nan")]
    pub t_worst: f64,
    /// `limit − worst`.
    #[serde(deserialize_with = "f64_or_nan")]
    pub margin: f64,
    pub passed: bool,
    /// Probability of exceeding the limit at least once in the window.
    #[serde(deserialize_with = "f64_or_nan")]
    pub p_exceed: f64,
    /// Static wheel load P, N (unloading only, else NaN).
    #[serde(deserialize_with = "f64_or_nan")]
    pub static_load: f64,
    /// Monte Carlo: fraction of samples that exceeded the limit, and its interval.
    pub mc_p_exceed: Option<f64>,
    #[serde(deserialize_with = "pair_or_nan")]
    pub mc_interval: Option<(f64, f64)>,
    pub mc_samples: Option<usize>,
    /// The index's class in its standard's scale (comfort checks), else empty.
    #[serde(default)]
    pub rating: String,
    /// Fatigue: the spectral damage of one passage, and the parts of it from the
    /// mean passage's cycles and from the random cycles (NaN for other checks).
    #[serde(default = "nan", deserialize_with = "f64_or_nan")]
    pub damage_per_passage: f64,
    #[serde(default = "nan", deserialize_with = "f64_or_nan")]
    pub damage_mean_part: f64,
    /// Fatigue with Monte Carlo: the samples' mean rainflow damage of one
    /// passage and its 99 % interval.
    #[serde(default)]
    pub mc_damage: Option<f64>,
    #[serde(default, deserialize_with = "pair_or_nan")]
    pub mc_damage_interval: Option<(f64, f64)>,
}

fn nan() -> f64 {
    f64::NAN
}

impl CheckRow {
    /// A row of an index check (no exceedance probability, no Monte Carlo).
    fn index(check: Kind, output: &str, limit: f64, worst: f64, rating: &str) -> Self {
        CheckRow {
            check,
            output: output.to_string(),
            limit,
            worst,
            t_worst: f64::NAN,
            margin: limit - worst,
            passed: worst <= limit,
            p_exceed: f64::NAN,
            static_load: f64::NAN,
            mc_p_exceed: None,
            mc_interval: None,
            mc_samples: None,
            rating: rating.to_string(),
            damage_per_passage: f64::NAN,
            damage_mean_part: f64::NAN,
            mc_damage: None,
            mc_damage_interval: None,
        }
    }
}

/// The requested checks as `(kind, limit, output indices)`. The study was
/// validated, so every output list resolves.
pub fn requested(doc: &StudyDoc) -> Vec<(Kind, f64, Vec<usize>)> {
    let Some(Checks {
        deck_acceleration,
        body_acceleration,
        wheel_unloading,
        ..
    }) = &doc.checks
    else {
        return Vec::new();
    };
    let outs = |listed: &Option<Vec<String>>, k| {
        checked_outputs(doc, listed.as_deref(), k).unwrap_or_default()
    };
    let mut v = Vec::new();
    if let Some(c) = deck_acceleration {
        v.push((
            Kind::DeckAcceleration,
            c.limit.unwrap_or(c.track.limit()),
            outs(&c.outputs, CheckedKind::DeckAcceleration),
        ));
    }
    if let Some(c) = body_acceleration {
        v.push((
            Kind::BodyAcceleration,
            c.limit.unwrap_or(c.level.limit()),
            outs(&c.outputs, CheckedKind::BodyAcceleration),
        ));
    }
    if let Some(c) = wheel_unloading {
        v.push((
            Kind::WheelUnloading,
            c.limit,
            outs(&c.outputs, CheckedKind::ContactForce),
        ));
    }
    v
}

fn col<'a>(t: &'a ReadTable, name: &str, path: &Path) -> Result<&'a [f64]> {
    t.floats
        .get(name)
        .map(|v| v.as_slice())
        .ok_or_else(|| crate::error::Error::Corrupt {
            path: path.to_path_buf(),
            message: format!("no `{name}` column"),
        })
}

/// Wilson score interval of a binomial proportion.
pub fn wilson_interval(hits: usize, n: usize, confidence: f64) -> (f64, f64) {
    let z = Normal::standard().inverse_cdf(0.5 + 0.5 * confidence);
    let (n, p) = (n as f64, hits as f64 / n as f64);
    let centre = (p + z * z / (2.0 * n)) / (1.0 + z * z / n);
    let half = z / (1.0 + z * z / n) * (p * (1.0 - p) / n + z * z / (4.0 * n * n)).sqrt();
    ((centre - half).max(0.0), (centre + half).min(1.0))
}

/// Evaluates the study's checks on the result files in `case_dir`
/// (`moments.parquet`; `epsd.parquet` for comfort; `mc_peaks.parquet` and
/// `mc_fatigue.parquet` when present). `static_loads[i]` is the static load
/// of wheelset `i + 1`, N; `freqs` the case's frequency grid.
pub fn evaluate_case(
    doc: &StudyDoc,
    static_loads: &[f64],
    freqs: &FrequencyGrid,
    case_dir: &Path,
) -> Result<Vec<CheckRow>> {
    let Some(checks) = &doc.checks else {
        return Ok(Vec::new());
    };
    let mp = case_dir.join("moments.parquet");
    let moments = parquet::read(&mp)?;
    let mut out = peak_checks(doc, static_loads, case_dir, &moments)?;
    if let Some(c) = &checks.comfort {
        let outputs = checked_outputs(doc, c.outputs.as_deref(), CheckedKind::BodyAcceleration)
            .unwrap_or_default();
        let names: Vec<&str> = outputs
            .iter()
            .map(|&o| doc.outputs[o].name.as_str())
            .collect();
        out.extend(ride::evaluate(c, &names, freqs, &moments, case_dir)?);
    }
    if let Some(f) = fatigue::Fatigue::of(doc) {
        let name = &doc.outputs[f.output].name;
        out.push(fatigue_row(&f, name, &moments, &mp, case_dir)?);
    }
    Ok(out)
}

/// The fatigue check's row: the spectral damage from the moments and,
/// when the case has them, the Monte Carlo samples' rainflow damage.
fn fatigue_row(
    f: &fatigue::Fatigue,
    name: &str,
    moments: &ReadTable,
    mp: &Path,
    case_dir: &Path,
) -> Result<CheckRow> {
    let (t, states) = output_states(moments, mp, name, f.stress_per_moment)?;
    let (from_mean, random) = fatigue::spectral_damage(&f.curve, &t, &states);
    let per_passage = from_mean + random;
    let mut row = CheckRow::index(Kind::Fatigue, name, 1.0, per_passage * f.passages, "");
    row.damage_per_passage = per_passage;
    row.damage_mean_part = from_mean;
    let path = case_dir.join("mc_fatigue.parquet");
    if path.is_file() {
        let t = parquet::read(&path)?;
        let d = col(&t, "damage", &path)?;
        if d.len() >= 2 {
            let (mean, m2) = crate::stats::ensemble::moments(d);
            let n = d.len() as f64;
            let z = Normal::standard().inverse_cdf(0.5 + 0.5 * MC_CONFIDENCE);
            let half = z * (m2 / (n - 1.0)).sqrt() / n.sqrt();
            row.mc_damage = Some(mean);
            row.mc_damage_interval = Some(((mean - half).max(0.0), mean + half));
            row.mc_samples = Some(d.len());
        }
    }
    Ok(row)
}

/// An output's times and states (mean, σ, the rate's σ, their correlation
/// and bandwidth) from `moments.parquet`, mean and σs times `scale`.
fn output_states(
    moments: &ReadTable,
    mp: &Path,
    name: &str,
    scale: f64,
) -> Result<(Vec<f64>, Vec<State>)> {
    let rows = moments.rows_of(name);
    let column = |c: &str| -> Result<Vec<f64>> {
        let values = col(moments, c, mp)?;
        Ok(rows.iter().map(|&i| values[i]).collect())
    };
    let (t, mean, sd) = (column("t")?, column("mean")?, column("sd")?);
    let (sd_rate, rho, q) = (
        column("sd_rate")?,
        column("corr_rate")?,
        column("bandwidth")?,
    );
    let states = (0..t.len())
        .map(|k| State {
            mean: mean[k] * scale,
            sigma: sd[k] * scale,
            sigma_v: sd_rate[k] * scale,
            rho: rho[k],
            q: q[k],
        })
        .collect();
    Ok((t, states))
}

/// The checks of `μ + κσ` against a limit.
fn peak_checks(
    doc: &StudyDoc,
    static_loads: &[f64],
    case_dir: &Path,
    moments: &ReadTable,
) -> Result<Vec<CheckRow>> {
    let wanted = requested(doc);
    if wanted.is_empty() {
        return Ok(Vec::new());
    }
    let mp = case_dir.join("moments.parquet");
    let peaks_path = case_dir.join("mc_peaks.parquet");
    let peaks = if peaks_path.is_file() {
        Some(parquet::read(&peaks_path)?)
    } else {
        None
    };
    let kappa = doc.bounds_sigma;
    let mut out = Vec::new();
    for (kind, limit, outputs) in wanted {
        for o in outputs {
            let name = &doc.outputs[o].name;
            let (t, states) = output_states(moments, &mp, name, 1.0)?;
            let (mean, sd): (Vec<f64>, Vec<f64>) = states.iter().map(|s| (s.mean, s.sigma)).unzip();
            // Unloading works on the force: F < P(1 − limit) ⇔ ΔF/P > limit.
            let (p_static, barriers) = match kind {
                Kind::WheelUnloading => {
                    let w = doc.outputs[o].contact_force.unwrap_or(1) as usize - 1;
                    let p = static_loads[w];
                    (
                        p,
                        vec![Barrier {
                            level: p * (1.0 - limit),
                            upper: false,
                        }],
                    )
                }
                _ => (
                    f64::NAN,
                    vec![
                        Barrier {
                            level: limit,
                            upper: true,
                        },
                        Barrier {
                            level: -limit,
                            upper: false,
                        },
                    ],
                ),
            };
            let value = |k: usize| match kind {
                Kind::WheelUnloading => (p_static - mean[k] + kappa * sd[k]) / p_static,
                _ => mean[k].abs() + kappa * sd[k],
            };
            let (k_worst, worst) = (0..t.len())
                .map(|k| (k, value(k)))
                .fold((0, f64::NEG_INFINITY), |a, b| if b.1 > a.1 { b } else { a });
            let p_exceed = first_passage_probability(&t, &states, &barriers);
            let (mut mc_p, mut mc_i, mut mc_n) = (None, None, None);
            if let Some(pk) = &peaks {
                let pp = &peaks_path;
                let r = pk.rows_of(name);
                let (mx, mn) = (col(pk, "max", pp)?, col(pk, "min", pp)?);
                let hits = r
                    .iter()
                    .filter(|&&i| {
                        barriers.iter().any(|b| {
                            if b.upper {
                                mx[i] > b.level
                            } else {
                                mn[i] < b.level
                            }
                        })
                    })
                    .count();
                if !r.is_empty() {
                    mc_p = Some(hits as f64 / r.len() as f64);
                    mc_i = Some(wilson_interval(hits, r.len(), MC_CONFIDENCE));
                    mc_n = Some(r.len());
                }
            }
            out.push(CheckRow {
                check: kind,
                output: name.clone(),
                limit,
                worst,
                t_worst: t.get(k_worst).copied().unwrap_or(f64::NAN),
                margin: limit - worst,
                passed: worst <= limit,
                p_exceed,
                static_load: p_static,
                mc_p_exceed: mc_p,
                mc_interval: mc_i,
                mc_samples: mc_n,
                ..CheckRow::index(kind, name, limit, worst, "")
            });
        }
    }
    Ok(out)
}

/// `checks.parquet`: one row per check and output, with `case` and the
/// swept keys first like every table of a case.
pub fn table(
    rows: &[CheckRow],
    case: &str,
    sweep: &[(String, serde_json::Value)],
    metadata: Vec<(String, String)>,
) -> Table {
    let n = rows.len();
    let mut columns = vec![("case".to_string(), Column::repeated_string(case, n))];
    for (k, v) in sweep {
        columns.push((k.clone(), parquet::sweep_column(v, n)));
    }
    let dict = |f: &dyn Fn(&CheckRow) -> String| Column::strings(rows.iter().map(f));
    let float = |f: &dyn Fn(&CheckRow) -> f64| Column::Float64(rows.iter().map(f).collect());
    columns.extend([
        ("check".to_string(), dict(&|r| r.check.name().to_string())),
        ("output".to_string(), dict(&|r| r.output.clone())),
        ("unit".to_string(), dict(&|r| r.check.unit().to_string())),
        ("limit".to_string(), float(&|r| r.limit)),
        ("worst".to_string(), float(&|r| r.worst)),
        ("t_worst".to_string(), float(&|r| r.t_worst)),
        ("margin".to_string(), float(&|r| r.margin)),
        (
            "passed".to_string(),
            Column::Boolean(rows.iter().map(|r| r.passed).collect()),
        ),
        ("p_exceed".to_string(), float(&|r| r.p_exceed)),
        ("static_load".to_string(), float(&|r| r.static_load)),
    ]);
    columns.extend(estimate(
        rows,
        ["mc_p_exceed", "mc_p_lo", "mc_p_hi"],
        &|r| (r.mc_p_exceed, r.mc_interval),
    ));
    columns.extend([
        ("rating".to_string(), dict(&|r| r.rating.clone())),
        (
            "damage_per_passage".to_string(),
            float(&|r| r.damage_per_passage),
        ),
        (
            "damage_mean_part".to_string(),
            float(&|r| r.damage_mean_part),
        ),
    ]);
    columns.extend(estimate(
        rows,
        ["mc_damage_per_passage", "mc_damage_lo", "mc_damage_hi"],
        &|r| (r.mc_damage, r.mc_damage_interval),
    ));
    Table { columns, metadata }
}

/// Three columns of a Monte Carlo estimate and its interval, NaN where absent.
#[allow(clippy::type_complexity)]
fn estimate(
    rows: &[CheckRow],
    names: [&str; 3],
    of: &dyn Fn(&CheckRow) -> (Option<f64>, Option<(f64, f64)>),
) -> [(String, Column); 3] {
    let pick = |f: &dyn Fn(Option<f64>, Option<(f64, f64)>) -> Option<f64>| {
        Column::Float64(
            rows.iter()
                .map(|r| {
                    let (v, i) = of(r);
                    f(v, i).unwrap_or(f64::NAN)
                })
                .collect(),
        )
    };
    [
        (names[0].to_string(), pick(&|v, _| v)),
        (names[1].to_string(), pick(&|_, i| i.map(|i| i.0))),
        (names[2].to_string(), pick(&|_, i| i.map(|i| i.1))),
    ]
}

/// The terminal line of a comfort or fatigue row.
fn render_index(r: &CheckRow) -> String {
    let verdict = if r.passed { "PASS" } else { "FAIL" };
    match r.check {
        Kind::Fatigue => {
            let mc = match (r.mc_damage, r.mc_damage_interval) {
                (Some(d), Some((lo, hi))) => format!(
                    "; Monte Carlo rainflow {d:.3e} per passage, 99 % [{lo:.3e}, {hi:.3e}], spectral/MC {:.2}",
                    r.damage_per_passage / d
                ),
                _ => String::new(),
            };
            format!(
                "  {:<18} {:<12} damage {:.3e} for the design passages, limit {}: {verdict} ({:.3e} per passage, {:.3e} from the mean passage's cycles){mc}\n",
                r.check.name(),
                r.output,
                r.worst,
                r.limit,
                r.damage_per_passage,
                r.damage_mean_part,
            )
        }
        _ => format!(
            "  {:<18} {:<12} {} {:.3}, limit {}: {verdict} ({})\n",
            r.check.name(),
            r.output,
            if r.check == Kind::ComfortSperling {
                "Wz"
            } else {
                "N_V"
            },
            r.worst,
            r.limit,
            r.rating
        ),
    }
}

/// A short pass/fail table for the terminal.
pub fn render(study: &str, case: &str, rows: &[CheckRow]) -> String {
    let mut s = format!("checks {study}/{case}:\n");
    for r in rows {
        if !r.check.is_peak() {
            s.push_str(&render_index(r));
            continue;
        }
        let mc = match (r.mc_p_exceed, r.mc_interval) {
            (Some(p), Some((lo, hi))) => format!(" (Monte Carlo {p:.3}, 99 % [{lo:.3}, {hi:.3}])"),
            _ => String::new(),
        };
        s.push_str(&format!(
            "  {:<18} {:<12} worst μ+κσ {:>9.4} at t = {:.3} s, limit {:.4} {}: {} (margin {:+.4}); P(exceed in window) = {:.3}{}\n",
            r.check.name(),
            r.output,
            r.worst,
            r.t_worst,
            r.limit,
            r.check.unit(),
            if r.passed { "PASS" } else { "FAIL" },
            r.margin,
            r.p_exceed,
            mc
        ));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wilson_interval_brackets_the_proportion() {
        let (lo, hi) = wilson_interval(40, 400, 0.99);
        assert!(lo < 0.1 && hi > 0.1 && lo > 0.06 && hi < 0.15, "{lo} {hi}");
        let (lo, hi) = wilson_interval(0, 100, 0.99);
        assert_eq!(lo, 0.0);
        assert!(hi > 0.0 && hi < 0.1);
    }
}
