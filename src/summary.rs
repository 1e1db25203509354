//! `vbi-study summary DIR`: per study, case and output, the numbers an
//! engineer reads first — the peak over the window of `|μ| + κσ` (the
//! larger of `upper` and `−lower`) and when, the peak σ and the peak `|μ|`
//! and when; for a deterministic case, the peak `|x|` and when. Written to
//! `DIR/<study>/summary.parquet` (SI, swept keys as columns) and printed as
//! a table, CSV or Markdown.

use std::fmt::Write;
use std::path::{Path, PathBuf};

use crate::error::Result;
use crate::plot::load::pick;
use crate::plot::units::shown;
use crate::plot::{self, Case, Filter};
use crate::store::manifest::Manifest;
use crate::store::parquet::{Column, Table};

/// How `summary` prints.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Style {
    /// Aligned columns, display units (mm, kN).
    Table,
    /// Comma-separated, SI units as in the files.
    Csv,
    /// A Markdown table, display units.
    Markdown,
}

/// One output of one case.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    pub case: String,
    pub sweep: serde_json::Map<String, serde_json::Value>,
    pub output: String,
    /// SI unit of the output.
    pub unit: String,
    /// κ of the bounds (NaN for a deterministic case).
    pub kappa: f64,
    /// `max_t (|μ| + κσ)` and its time (deterministic: `max_t |x|`).
    pub peak: (f64, f64),
    /// `max_t σ` and its time (NaN for a deterministic case).
    pub peak_sd: (f64, f64),
    /// `max_t |μ|` and its time (deterministic: `max_t |x|`).
    pub peak_mean: (f64, f64),
}

/// The largest value of `v` and the first time `t` it is reached; NaNs for
/// an empty series.
fn arg_max(t: &[f64], v: impl Iterator<Item = f64>) -> (f64, f64) {
    let mut best = (f64::NAN, f64::NAN);
    for (x, &tk) in v.zip(t) {
        if best.0.is_nan() || x > best.0 {
            best = (x, tk);
        }
    }
    best
}

/// The rows of one case.
pub fn case_rows(case: &Case) -> Vec<Row> {
    let h = case.head();
    h.outputs
        .iter()
        .map(|out| {
            let unit = h.units.get(out).cloned().unwrap_or_default();
            let row = |kappa, peak, peak_sd, peak_mean| Row {
                case: h.case.clone(),
                sweep: h.sweep.clone(),
                output: out.clone(),
                unit: unit.clone(),
                kappa,
                peak,
                peak_sd,
                peak_mean,
            };
            match case {
                Case::Spectral(d) => {
                    let r = d.moments.rows_of(out);
                    let t = pick(&d.moments, "t", &r);
                    let (mean, sd) = (pick(&d.moments, "mean", &r), pick(&d.moments, "sd", &r));
                    let (lo, up) = (pick(&d.moments, "lower", &r), pick(&d.moments, "upper", &r));
                    row(
                        d.kappa,
                        arg_max(&t, up.iter().zip(&lo).map(|(u, l)| u.max(-l))),
                        arg_max(&t, sd.iter().copied()),
                        arg_max(&t, mean.iter().map(|m| m.abs())),
                    )
                }
                Case::History(d) => {
                    let r = d.history.rows_of(out);
                    let t = pick(&d.history, "t", &r);
                    let v = pick(&d.history, "value", &r);
                    let peak = arg_max(&t, v.iter().map(|x| x.abs()));
                    row(f64::NAN, peak, (f64::NAN, f64::NAN), peak)
                }
            }
        })
        .collect()
}

/// The rows of every case of the study in `study_dir`, in manifest order.
pub fn study_rows(study_dir: &Path, m: &Manifest, filter: &Filter) -> Result<Vec<Row>> {
    let mut out = Vec::new();
    plot::for_each_case(study_dir, m, filter, |case| {
        out.extend(case_rows(case));
        Ok(())
    })?;
    Ok(out)
}

/// `summary.parquet` of a study's rows.
pub fn table(study: &str, rows: &[Row]) -> Table {
    let dict = |f: &dyn Fn(&Row) -> &str| Column::strings(rows.iter().map(f));
    let mut columns = vec![("case".to_string(), dict(&|r| r.case.as_str()))];
    // Swept keys as columns, in the first case's order, typed as in the
    // other result files (numbers Float64, booleans Boolean, else strings).
    let swept: Vec<String> = rows
        .first()
        .map(|r| r.sweep.keys().cloned().collect())
        .unwrap_or_default();
    for key in &swept {
        let value = |r: &Row| r.sweep.get(key).cloned().unwrap_or_default();
        let col = match value(&rows[0]) {
            serde_json::Value::Number(_) => Column::Float64(
                rows.iter()
                    .map(|r| value(r).as_f64().unwrap_or(f64::NAN))
                    .collect(),
            ),
            serde_json::Value::Bool(_) => Column::Boolean(
                rows.iter()
                    .map(|r| value(r).as_bool().unwrap_or_default())
                    .collect(),
            ),
            _ => Column::strings(rows.iter().map(|r| crate::study::format_value(&value(r)))),
        };
        columns.push((key.clone(), col));
    }
    columns.push(("output".into(), dict(&|r| r.output.as_str())));
    columns.push(("unit".into(), dict(&|r| r.unit.as_str())));
    let f = |g: &dyn Fn(&Row) -> f64| Column::Float64(rows.iter().map(g).collect());
    // κ is a column already when it is swept.
    if !swept.iter().any(|k| k == "bounds_sigma") {
        columns.push(("bounds_sigma".to_string(), f(&|r| r.kappa)));
    }
    columns.extend([
        ("peak".to_string(), f(&|r| r.peak.0)),
        ("t_peak".into(), f(&|r| r.peak.1)),
        ("peak_sd".into(), f(&|r| r.peak_sd.0)),
        ("t_peak_sd".into(), f(&|r| r.peak_sd.1)),
        ("peak_mean".into(), f(&|r| r.peak_mean.0)),
        ("t_peak_mean".into(), f(&|r| r.peak_mean.1)),
    ]);
    let units: serde_json::Map<String, serde_json::Value> = rows
        .iter()
        .map(|r| (r.output.clone(), serde_json::Value::from(r.unit.clone())))
        .collect();
    Table {
        columns,
        metadata: vec![
            (
                "vbi_study.version".into(),
                env!("CARGO_PKG_VERSION").to_string(),
            ),
            ("vbi_study.study".into(), study.to_string()),
            ("units".into(), serde_json::Value::Object(units).to_string()),
        ],
    }
}

fn g4(x: f64) -> String {
    if x.is_nan() {
        "–".into()
    } else {
        let a = x.abs();
        if a != 0.0 && !(1e-3..1e5).contains(&a) {
            format!("{x:.4e}")
        } else {
            format!("{x:.4}")
        }
    }
}

/// The rows of one study as text.
pub fn render(study: &str, rows: &[Row], style: Style) -> String {
    let keys: Vec<String> = rows
        .first()
        .map(|r| r.sweep.keys().cloned().collect())
        .unwrap_or_default();
    let mut head: Vec<String> = vec!["case".into()];
    head.extend(keys.iter().cloned());
    // A deterministic study's peaks are of |x|; σ does not apply.
    let random = rows.iter().any(|r| !r.kappa.is_nan());
    let (peak, sd, mean) = if random {
        ("max |μ|+κσ", "max σ", "max |μ|")
    } else {
        ("max |x|", "max σ", "max |x|")
    };
    head.extend(
        [
            "output", "unit", peak, "at t (s)", sd, "at t (s)", mean, "at t (s)",
        ]
        .map(String::from),
    );
    if style == Style::Csv {
        let kappa = if keys.iter().any(|k| k == "bounds_sigma") {
            "kappa"
        } else {
            "bounds_sigma"
        };
        head = ["case".to_string()]
            .into_iter()
            .chain(keys.iter().cloned())
            .chain(
                [
                    "output",
                    "unit",
                    kappa,
                    "peak",
                    "t_peak",
                    "peak_sd",
                    "t_peak_sd",
                    "peak_mean",
                    "t_peak_mean",
                ]
                .map(String::from),
            )
            .collect();
    }
    let body: Vec<Vec<String>> = rows
        .iter()
        .map(|r| {
            let mut v = vec![r.case.clone()];
            v.extend(keys.iter().map(|k| crate::study::format_value(&r.sweep[k])));
            if style == Style::Csv {
                v.extend([r.output.clone(), r.unit.clone()]);
                v.extend(
                    [
                        r.kappa,
                        r.peak.0,
                        r.peak.1,
                        r.peak_sd.0,
                        r.peak_sd.1,
                        r.peak_mean.0,
                        r.peak_mean.1,
                    ]
                    .map(|x| {
                        if x.is_nan() {
                            String::new()
                        } else {
                            format!("{x:e}")
                        }
                    }),
                );
            } else {
                let u = shown(&r.unit);
                v.extend([r.output.clone(), u.label.clone()]);
                for (x, t) in [r.peak, r.peak_sd, r.peak_mean] {
                    v.push(g4(x * u.scale));
                    v.push(if t.is_nan() {
                        "–".into()
                    } else {
                        format!("{t:.3}")
                    });
                }
            }
            v
        })
        .collect();
    let mut s = String::new();
    match style {
        Style::Csv => {
            let quote = |c: &String| {
                if c.contains([',', '"']) {
                    format!("\"{}\"", c.replace('"', "\"\""))
                } else {
                    c.clone()
                }
            };
            for line in std::iter::once(&head).chain(&body) {
                let _ = writeln!(
                    s,
                    "{}",
                    line.iter().map(quote).collect::<Vec<_>>().join(",")
                );
            }
        }
        Style::Markdown => {
            let _ = writeln!(s, "### {study}\n");
            let cell = |c: &String| c.replace('|', "\\|");
            let _ = writeln!(
                s,
                "| {} |",
                head.iter().map(cell).collect::<Vec<_>>().join(" | ")
            );
            let _ = writeln!(
                s,
                "|{}|",
                head.iter().map(|_| "---").collect::<Vec<_>>().join("|")
            );
            for line in &body {
                let _ = writeln!(
                    s,
                    "| {} |",
                    line.iter().map(cell).collect::<Vec<_>>().join(" | ")
                );
            }
            s.push('\n');
        }
        Style::Table => {
            let width: Vec<usize> = (0..head.len())
                .map(|i| {
                    std::iter::once(&head)
                        .chain(&body)
                        .map(|l| l[i].chars().count())
                        .max()
                        .unwrap_or(0)
                })
                .collect();
            let _ = writeln!(s, "{study}");
            for line in std::iter::once(&head).chain(&body) {
                let cells: Vec<String> = line
                    .iter()
                    .zip(&width)
                    .map(|(c, &w)| format!("{c:>w$}"))
                    .collect();
                let _ = writeln!(s, "  {}", cells.join("  "));
            }
            s.push('\n');
        }
    }
    s
}

/// Summarises every study in `dir` (or those `filter` keeps): writes each
/// `summary.parquet` (not with `--case`: the file holds the whole study)
/// and returns the text to print and the files written.
pub fn summary_dir(dir: &Path, filter: &Filter, style: Style) -> Result<(String, Vec<PathBuf>)> {
    let studies = filter.study_dirs(dir)?;
    let manifests = studies
        .iter()
        .map(|sd| Manifest::read(sd))
        .collect::<Result<Vec<_>>>()?;
    filter.check_cases(&manifests)?;
    let staging = plot::private_staging(dir)?;
    let (mut text, mut files) = (String::new(), Vec::new());
    for (sd, m) in studies.iter().zip(&manifests) {
        let rows = study_rows(sd, m, filter)?;
        if rows.is_empty() {
            continue;
        }
        // summary.parquet holds the whole study; a --case choice only prints.
        if filter.cases.is_empty() {
            let path = sd.join("summary.parquet");
            staging.write(&path, &table(&m.study.name, &rows).to_parquet()?)?;
            files.push(path);
        }
        text.push_str(&render(&m.study.name, &rows, style));
    }
    plot::drop_staging(dir);
    Ok((text, files))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_peak_is_the_first_time_of_the_largest_value() {
        let t = [0.0, 0.1, 0.2, 0.3];
        assert_eq!(arg_max(&t, [1.0, 3.0, 3.0, 2.0].into_iter()), (3.0, 0.1));
        assert!(arg_max(&[], std::iter::empty()).0.is_nan());
    }

    fn row(case: &str, speed: f64) -> Row {
        let mut sweep = serde_json::Map::new();
        sweep.insert("speed".into(), speed.into());
        Row {
            case: case.into(),
            sweep,
            output: "mid_disp".into(),
            unit: "m".into(),
            kappa: 3.0,
            peak: (1.5e-3, 0.42),
            peak_sd: (1e-4, 0.5),
            peak_mean: (1.2e-3, 0.41),
        }
    }

    #[test]
    fn tables_show_display_units_and_csv_keeps_si() {
        let rows = [row("speed=40", 40.0), row("speed=60", 60.0)];
        let t = render("s", &rows, Style::Table);
        assert!(t.contains("mm") && t.contains("1.5000"), "{t}");
        let c = render("s", &rows, Style::Csv);
        let first = c.lines().nth(1).unwrap();
        assert_eq!(
            first,
            "speed=40,40,mid_disp,m,3e0,1.5e-3,4.2e-1,1e-4,5e-1,1.2e-3,4.1e-1"
        );
        let m = render("s", &rows, Style::Markdown);
        assert!(
            m.lines()
                .any(|l| l.starts_with("| speed=60 | 60 | mid_disp | mm |")),
            "{m}"
        );
        let table = table("s", &rows);
        assert_eq!(table.rows(), 2);
        assert!(table.columns.iter().any(|(n, _)| n == "speed"));
    }
}
