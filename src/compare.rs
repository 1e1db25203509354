//! `vbi-study compare DIR`: the spectral results checked against the Monte
//! Carlo ensemble of the same case (paper §4.1). At chosen times, per output:
//! spectral σ against the MC standard deviation's χ² 99 % confidence
//! interval, spectral μ against the MC mean's Student-t 99 % interval, a
//! verdict, and the paper's sample-size rule.

use statrs::distribution::{ChiSquared, ContinuousCDF, StudentsT};
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};
use crate::store::{manifest, parquet};

/// Confidence level of the intervals.
pub const CONFIDENCE: f64 = 0.99;

/// The per-comparison level that makes `m` comparisons together hold at
/// [`CONFIDENCE`] (Bonferroni): with 100 comparisons at 99 % each, about one
/// falls outside by chance alone, so the verdict uses this level instead.
pub fn family_level(m: usize) -> f64 {
    1.0 - (1.0 - CONFIDENCE) / m.max(1) as f64
}

/// One compared output at one time.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    pub output: String,
    pub t: f64,
    pub sd_spectral: f64,
    pub sd_mc: f64,
    pub sd_interval: (f64, f64),
    pub sd_ok: bool,
    pub mean_spectral: f64,
    pub mean_mc: f64,
    pub mean_interval: (f64, f64),
    pub mean_ok: bool,
    /// Inside the family-wise (Bonferroni) intervals: what the verdict uses.
    pub sd_ok_family: bool,
    pub mean_ok_family: bool,
    /// Fraction of samples outside the spectral μ ± κσ at this time.
    pub outside: f64,
}

/// The comparison of one case.
#[derive(Debug, Clone, PartialEq)]
pub struct CaseComparison {
    pub study: String,
    pub case: String,
    pub samples: usize,
    pub rows: Vec<Row>,
    /// Paper §4.1: samples for the mean to 5 % at 95 % (`(1.96σ/0.05μ)²`),
    /// per output, at the compared time where `|μ|/σ` is largest.
    pub samples_for_mean: Vec<(String, f64)>,
    /// Paper §4.1: samples for the sd to ±5 % at 95 % (768).
    pub samples_for_sd: usize,
}

impl CaseComparison {
    /// Every comparison inside its family-wise interval: the spectral
    /// results agree with the ensemble at [`CONFIDENCE`] overall.
    pub fn passed(&self) -> bool {
        self.rows.iter().all(|r| r.sd_ok_family && r.mean_ok_family)
    }

    /// Comparisons (σ and μ) made.
    pub fn comparisons(&self) -> usize {
        2 * self.rows.len()
    }
}

/// `[s·sqrt((N−1)/χ²_{1−α/2}), s·sqrt((N−1)/χ²_{α/2})]`, the interval of σ
/// from a sample sd `s` of `n` samples.
pub fn sd_interval(s: f64, n: usize, confidence: f64) -> (f64, f64) {
    let dof = (n - 1) as f64;
    let chi = ChiSquared::new(dof).expect("n ≥ 2");
    let a = 0.5 * (1.0 - confidence);
    (
        s * (dof / chi.inverse_cdf(1.0 - a)).sqrt(),
        s * (dof / chi.inverse_cdf(a)).sqrt(),
    )
}

/// `m ± t_{1−α/2, N−1}·s/√N`.
pub fn mean_interval(m: f64, s: f64, n: usize, confidence: f64) -> (f64, f64) {
    let t = StudentsT::new(0.0, 1.0, (n - 1) as f64).expect("n ≥ 2");
    let half = t.inverse_cdf(0.5 + 0.5 * confidence) * s / (n as f64).sqrt();
    (m - half, m + half)
}

/// The smallest N with `sqrt(χ²_{0.025,N−1}/(N−1)) ≥ 0.95` and
/// `sqrt(χ²_{0.975,N−1}/(N−1)) ≤ 1.05` (paper §4.1).
pub fn samples_for_sd() -> usize {
    (2..100_000)
        .find(|&n| {
            let dof = (n - 1) as f64;
            let chi = ChiSquared::new(dof).expect("dof ≥ 1");
            (chi.inverse_cdf(0.025) / dof).sqrt() >= 0.95
                && (chi.inverse_cdf(0.975) / dof).sqrt() <= 1.05
        })
        .unwrap_or(100_000)
}

fn column<'a>(t: &'a parquet::ReadTable, name: &str, path: &Path) -> Result<&'a Vec<f64>> {
    t.floats.get(name).ok_or_else(|| Error::Corrupt {
        path: path.to_path_buf(),
        message: format!("no `{name}` column"),
    })
}

/// Compares one case folder holding `moments.parquet` and `mc.parquet`.
pub fn compare_case(study: &str, dir: &Path, times: usize) -> Result<CaseComparison> {
    let (mp, cp) = (dir.join("moments.parquet"), dir.join("mc.parquet"));
    let m = parquet::read(&mp)?;
    let c = parquet::read(&cp)?;
    let samples: usize = c
        .metadata
        .get("samples")
        .and_then(|s| s.parse::<f64>().ok())
        .map(|x| x as usize)
        .filter(|&n| n >= 2)
        .ok_or_else(|| Error::Corrupt {
            path: cp.clone(),
            message: "no `samples` count (≥ 2) in the metadata".into(),
        })?;
    let outputs = m.strings.get("output").cloned().unwrap_or_default();
    let (t, mu, sd) = (
        column(&m, "t", &mp)?,
        column(&m, "mean", &mp)?,
        column(&m, "sd", &mp)?,
    );
    let (ct, cmu, csd, cout) = (
        column(&c, "t", &cp)?,
        column(&c, "mean", &cp)?,
        column(&c, "sd", &cp)?,
        column(&c, "outside", &cp)?,
    );
    if ct.len() != t.len() {
        return Err(Error::Corrupt {
            path: cp,
            message: "the Monte Carlo table does not match the moments table".into(),
        });
    }
    let mut names: Vec<String> = Vec::new();
    for o in &outputs {
        if !names.contains(o) {
            names.push(o.clone());
        }
    }
    let per = t.len() / names.len().max(1);
    let end = t[per - 1];
    let mut rows = Vec::new();
    let mut for_mean = Vec::new();
    let family = family_level(2 * times * names.len());
    for (o, name) in names.iter().enumerate() {
        let mut best = (0.0f64, f64::INFINITY);
        for k in 1..=times {
            let target = end * k as f64 / times as f64;
            let n = (0..per)
                .min_by(|&a, &b| {
                    (t[o * per + a] - target)
                        .abs()
                        .total_cmp(&(t[o * per + b] - target).abs())
                })
                .expect("a non-empty grid");
            let i = o * per + n;
            let inside = |x: f64, (lo, hi): (f64, f64)| x >= lo && x <= hi;
            let sd_family = sd_interval(csd[i], samples, family);
            let mean_family = mean_interval(cmu[i], csd[i], samples, family);
            let sd_interval = sd_interval(csd[i], samples, CONFIDENCE);
            let mean_interval = mean_interval(cmu[i], csd[i], samples, CONFIDENCE);
            rows.push(Row {
                sd_ok_family: inside(sd[i], sd_family),
                mean_ok_family: inside(mu[i], mean_family),
                output: name.clone(),
                t: t[i],
                sd_spectral: sd[i],
                sd_mc: csd[i],
                sd_interval,
                sd_ok: sd[i] >= sd_interval.0 && sd[i] <= sd_interval.1,
                mean_spectral: mu[i],
                mean_mc: cmu[i],
                mean_interval,
                mean_ok: mu[i] >= mean_interval.0 && mu[i] <= mean_interval.1,
                outside: cout[i],
            });
            if sd[i] > 0.0 && mu[i] != 0.0 {
                let need = (1.96 * sd[i] / (0.05 * mu[i])).powi(2);
                if mu[i].abs() / sd[i] > best.0 {
                    best = (mu[i].abs() / sd[i], need);
                }
            }
        }
        for_mean.push((name.clone(), best.1));
    }
    Ok(CaseComparison {
        study: study.into(),
        case: dir
            .file_name()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default(),
        samples,
        rows,
        samples_for_mean: for_mean,
        samples_for_sd: samples_for_sd(),
    })
}

/// Every case of every study under `dir` that has Monte Carlo results.
pub fn case_dirs(dir: &Path) -> Result<Vec<(String, PathBuf)>> {
    let mut out = Vec::new();
    for study in manifest::study_dirs(dir)? {
        let name = study
            .file_name()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        let mut cases: Vec<PathBuf> = std::fs::read_dir(&study)
            .map_err(|e| Error::io(format!("reading {}", study.display()), e))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.join("mc.parquet").is_file() && p.join("moments.parquet").is_file())
            .collect();
        cases.sort();
        out.extend(cases.into_iter().map(|c| (name.clone(), c)));
    }
    Ok(out)
}

/// `vbi-study compare DIR`: every case with Monte Carlo results compared
/// at `times` times, its table printed; a mismatch error naming the cases
/// whose spectral results fall outside the intervals.
pub fn compare_dir(dir: &Path, times: usize) -> Result<()> {
    if times == 0 {
        return Err(Error::Usage("--times must be at least 1".into()));
    }
    let cases = case_dirs(dir)?;
    if cases.is_empty() {
        return Err(Error::Usage(format!(
            "{} holds no case with Monte Carlo results; add a `monte_carlo` block to a study and run it",
            dir.display()
        )));
    }
    let mut failed = Vec::new();
    for (study, case) in cases {
        let c = compare_case(&study, &case, times)?;
        println!("{}", render(&c));
        if !c.passed() {
            failed.push(format!("{}/{}", c.study, c.case));
        }
    }
    if failed.is_empty() {
        println!(
            "spectral and Monte Carlo results agree: every compared value inside its interval \
             at {:.0} % for all comparisons together",
            100.0 * CONFIDENCE
        );
        Ok(())
    } else {
        Err(Error::Mismatch(format!(
            "spectral results outside the Monte Carlo intervals (family-wise {:.0} %) in: {}",
            100.0 * CONFIDENCE,
            failed.join(", ")
        )))
    }
}

/// `ok` inside the 99 % interval; `out` outside it but inside the
/// family-wise one (expected now and then); `OUT` a disagreement.
fn verdict(ok: bool, family: bool) -> &'static str {
    match (ok, family) {
        (true, _) => "ok",
        (false, true) => "out",
        (false, false) => "OUT",
    }
}

/// The table printed by `compare`.
pub fn render(c: &CaseComparison) -> String {
    let mut s = format!(
        "{} / {} — {} Monte Carlo samples, {:.0} % intervals\n",
        c.study,
        c.case,
        c.samples,
        100.0 * CONFIDENCE
    );
    s += &format!(
        "{:<12} {:>7} {:>12} {:>12} {:>27} {:>5}  {:>12} {:>12} {:>27} {:>5} {:>8}\n",
        "output",
        "t (s)",
        "σ spectral",
        "sd MC",
        "χ² interval",
        "",
        "μ spectral",
        "mean MC",
        "t interval",
        "",
        "outside"
    );
    for r in &c.rows {
        s += &format!(
            "{:<12} {:>7.3} {:>12.5e} {:>12.5e} [{:>12.5e}, {:>12.5e}] {:>5}  {:>12.5e} {:>12.5e} [{:>12.5e}, {:>12.5e}] {:>5} {:>7.3}%\n",
            r.output,
            r.t,
            r.sd_spectral,
            r.sd_mc,
            r.sd_interval.0,
            r.sd_interval.1,
            verdict(r.sd_ok, r.sd_ok_family),
            r.mean_spectral,
            r.mean_mc,
            r.mean_interval.0,
            r.mean_interval.1,
            verdict(r.mean_ok, r.mean_ok_family),
            100.0 * r.outside
        );
    }
    let out = c
        .rows
        .iter()
        .map(|r| usize::from(!r.sd_ok) + usize::from(!r.mean_ok))
        .sum::<usize>();
    s += &format!(
        "{out} of {} comparisons outside their {:.0} % interval (by chance alone about {:.1}); \
         verdict at {:.0} % for all together (Bonferroni: each at {:.3} %): {}\n",
        c.comparisons(),
        100.0 * CONFIDENCE,
        (1.0 - CONFIDENCE) * c.comparisons() as f64,
        100.0 * CONFIDENCE,
        100.0 * family_level(c.comparisons()),
        if c.passed() { "agree" } else { "DISAGREE" }
    );
    s += &format!(
        "sample size (paper §4.1): the sd to ±5 % at 95 % needs N ≥ {}; the mean to 5 % at 95 % needs N ≥ {}\n",
        c.samples_for_sd,
        c.samples_for_mean
            .iter()
            .map(|(n, v)| format!("{v:.0} ({n})"))
            .collect::<Vec<_>>()
            .join(", ")
    );
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn family_level_is_bonferroni_and_widens_the_intervals() {
        assert!((family_level(100) - 0.9999).abs() < 1e-15);
        assert_eq!(family_level(1), CONFIDENCE);
        let (lo, hi) = sd_interval(1.0, 2000, CONFIDENCE);
        let (flo, fhi) = sd_interval(1.0, 2000, family_level(112));
        assert!(flo < lo && fhi > hi);
        // 99 % of σ from 2000 samples: about ±4 % (2.576/sqrt(2·2000)).
        assert!((hi - 1.0 - 0.042).abs() < 0.003, "{hi}");
    }
}
