//! `vbi-study report DIR`: one self-contained HTML page per study
//! (`DIR/<study>/report.html`, figures inlined as base64 PNG) with the
//! parameters, the checks table, the main figures, the solver and its
//! convergence figures, and the provenance — all from the output folder's
//! files, nothing re-solved.

use base64::Engine;
use serde::Serialize;
use serde_json::Value;
use std::fmt::Write;
use std::path::{Path, PathBuf};

use crate::error::Result;
use crate::plot::{self, Case, Figure, HistoryData};
use crate::store::manifest::{BandInfo, CaseInfo, JobStatus, Manifest};
use crate::store::parquet;

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// A value as JSON writes it (a string without quotes), escaped; `–` for
/// none (and for a non-finite number, which the manifest holds as `null`).
fn num(v: impl Serialize) -> String {
    match serde_json::to_value(v).unwrap_or_default() {
        Value::String(s) => esc(&s),
        Value::Null => "–".into(),
        other => esc(&other.to_string()),
    }
}

fn fmt(x: f64) -> String {
    if x.is_nan() {
        "–".into()
    } else {
        format!("{x:.4}")
    }
}

fn img(fig: &Figure, what: &str) -> Result<String> {
    let b = plot::png(fig, what)?;
    Ok(format!(
        "<img alt=\"{}\" src=\"data:image/png;base64,{}\">\n",
        esc(what),
        base64::engine::general_purpose::STANDARD.encode(b)
    ))
}

const STYLE: &str = "body{font-family:DejaVu Sans,Helvetica,Arial,sans-serif;max-width:1060px;margin:2em auto;color:#222}\
table{border-collapse:collapse;margin:0.5em 0 1.5em}td,th{border:1px solid #bbb;padding:3px 8px;text-align:right}\
th{background:#eee}td.l,th.l{text-align:left}.pass{color:#176e1c;font-weight:bold}.fail{color:#b00;font-weight:bold}\
img{max-width:100%;border:1px solid #ddd;margin:4px 0}code,pre{font-size:90%}pre{background:#f6f6f6;padding:8px;overflow-x:auto}";

/// A unit as the report prints it: none for a dimensionless quantity
/// (whose files say `1`).
fn unit_text(u: &str) -> String {
    if u == "1" {
        String::new()
    } else {
        plot::pretty_unit(u)
    }
}

const CHECKS_HEAD: &str = "<table><tr><th class=l>case</th><th class=l>check</th><th class=l>output</th><th>limit</th><th>worst μ+κσ, or the index</th><th>at t (s)</th><th>margin</th><th>verdict</th><th>P(exceed in window), or the class</th><th>Monte Carlo P [99 %], or damage per passage</th></tr>\n";

/// The rows of a case's checks, from its `checks.parquet`; whether it has any.
fn checks_rows(study_dir: &Path, case: &str, out: &mut String) -> Result<bool> {
    let path = study_dir.join(case).join("checks.parquet");
    if !path.is_file() {
        return Ok(false);
    }
    let t = parquet::read(&path)?;
    let n = t.strings.get("check").map_or(0, |v| v.len());
    let s = |c: &str, i: usize| t.strings.get(c).map_or(String::new(), |v| v[i].clone());
    let f = |c: &str, i: usize| t.floats.get(c).map_or(f64::NAN, |v| v[i]);
    for i in 0..n {
        let (worst, limit) = (f("worst", i), f("limit", i));
        let pass = worst <= limit;
        let rating = s("rating", i);
        let dmg = f("damage_per_passage", i);
        let (t_worst, p_cell) = if f("t_worst", i).is_nan() {
            let p = if rating.is_empty() {
                "–".to_string()
            } else {
                esc(&rating)
            };
            ("–".to_string(), p)
        } else {
            (
                format!("{:.3}", f("t_worst", i)),
                format!("{:.3}", f("p_exceed", i)),
            )
        };
        let mc = if !dmg.is_nan() {
            let mc = f("mc_damage_per_passage", i);
            if mc.is_nan() {
                format!("spectral {dmg:.3e}")
            } else {
                format!(
                    "spectral {dmg:.3e}; rainflow {mc:.3e} [{:.3e}, {:.3e}]; ratio {:.2}",
                    f("mc_damage_lo", i),
                    f("mc_damage_hi", i),
                    dmg / mc
                )
            }
        } else if f("mc_p_exceed", i).is_nan() {
            "–".to_string()
        } else {
            format!(
                "{:.3} [{:.3}, {:.3}]",
                f("mc_p_exceed", i),
                f("mc_p_lo", i),
                f("mc_p_hi", i)
            )
        };
        let _ = writeln!(
            out,
            "<tr><td class=l>{}</td><td class=l>{}</td><td class=l>{}</td><td>{} {}</td><td>{}</td><td>{}</td><td>{}</td><td class={}>{}</td><td>{}</td><td>{}</td></tr>",
            esc(case),
            esc(&s("check", i)),
            esc(&s("output", i)),
            fmt(limit),
            esc(&unit_text(&s("unit", i))),
            fmt(worst),
            t_worst,
            fmt(f("margin", i)),
            if pass { "pass" } else { "fail" },
            if pass { "PASS" } else { "FAIL" },
            p_cell,
            mc
        );
    }
    Ok(n > 0)
}

/// The HTML of one study folder.
pub fn study_html(study_dir: &Path) -> Result<String> {
    let m = Manifest::read(study_dir)?;
    let name = &m.study.name;
    let mut h = String::new();
    let _ = write!(
        h,
        "<!DOCTYPE html>\n<html lang=en><head><meta charset=utf-8><title>vbi-study report: {}</title><style>{STYLE}</style></head><body>\n<h1>Study <code>{}</code></h1>\n",
        esc(name),
        esc(name)
    );
    let first = m.cases.first();
    if let Some(d) = first.and_then(|c| c.parameters["description"].as_str()) {
        let _ = writeln!(h, "<p>{}</p>", esc(d));
    }
    let _ = writeln!(
        h,
        "<p>{} case(s); study file <code>{}</code> (SHA-256 <code>{}</code>); run finished {} by {} {} (commit <code>{}</code>) on {} thread(s).</p>",
        m.cases.len(),
        num(&m.study.path),
        num(&m.study.sha256),
        num(&m.run.finished),
        num(&m.program.name),
        num(&m.program.version),
        num(&m.program.commit),
        num(m.run.threads)
    );

    // Checks of every case first: the answer a reader looks for.
    let mut toc = vec![("checks".to_string(), "Engineering checks".to_string())];
    h.push_str("<!--TOC-->");
    h.push_str("<h2 id=checks>Engineering checks</h2>\n");
    // One table across the cases of a sweep.
    let mut rows = String::new();
    let mut any = false;
    for c in &m.cases {
        any |= checks_rows(study_dir, &c.id, &mut rows)?;
    }
    if any {
        h.push_str(CHECKS_HEAD);
        h.push_str(&rows);
        h.push_str("</table>\n");
    }
    if !any {
        h.push_str("<p>No checks: the study has no <code>checks</code> block.</p>\n");
    } else {
        h.push_str("<p>worst = largest |μ| + κσ over the window (unloading: (P − μ_F + κσ_F)/P); P(exceed) = 1 − (1 − P₀)·exp(−∫h dt), h the Rice crossing rate with Vanmarcke's (1975) clumping correction.</p>\n");
    }

    // Cases one at a time; the sweep figures need all of them, so their
    // sections are written aside and follow the sweep.
    let summary = crate::summary::study_rows(study_dir, &m, &plot::Filter::default())?;
    let inlined = governing_cases(&summary);
    let mut sections = String::new();
    let set = plot::for_each_case(study_dir, &m, &plot::Filter::default(), |case| {
        let id = &case.head().case;
        let info = m
            .cases
            .iter()
            .find(|c| &c.id == id)
            .expect("the case was read from this manifest");
        let figures = m.cases.len() <= INLINED_CASES || inlined.contains(id);
        case_section(case, info, figures, &mut sections)
    })?;
    toc.push(("summary".into(), "Summary".into()));
    h.push_str("<h2 id=summary>Summary</h2>\n");
    summary_table(&summary, &mut h);
    let sweep = plot::sweep_figures(&set);
    if !sweep.is_empty() {
        toc.push(("sweep".into(), "Sweep".into()));
        h.push_str("<h2 id=sweep>Sweep</h2>\n");
        for (n, f) in &sweep {
            h.push_str(&img(f, n)?);
        }
    }
    for c in &m.cases {
        toc.push((anchor(&c.id), format!("Case {}", c.id)));
    }
    h.push_str(&sections);
    h.push_str("</body></html>\n");
    let mut nav = String::from("<nav><h2>Contents</h2><ul>\n");
    for (id, title) in &toc {
        let _ = writeln!(nav, "<li><a href=\"#{id}\">{}</a></li>", esc(title));
    }
    nav.push_str("</ul></nav>\n");
    Ok(h.replacen("<!--TOC-->", &nav, 1))
}

/// Studies of at most this many cases have every case's figures inlined;
/// larger sweeps only those of their governing cases (a page of hundreds of
/// cases' figures would be hundreds of megabytes).
const INLINED_CASES: usize = 12;

/// The cases holding some output's largest `max |μ| + κσ` (or `|x|`).
fn governing_cases(rows: &[crate::summary::Row]) -> Vec<String> {
    let mut best: Vec<(&str, f64, &str)> = Vec::new();
    for r in rows {
        match best.iter_mut().find(|b| b.0 == r.output) {
            Some(b) if r.peak.0 > b.1 => *b = (&r.output, r.peak.0, &r.case),
            Some(_) => {}
            None => best.push((&r.output, r.peak.0, &r.case)),
        }
    }
    let mut cases: Vec<String> = best.into_iter().map(|b| b.2.to_string()).collect();
    cases.dedup();
    cases
}

/// An HTML id for a case id (which may hold `=`, `,` and `.`).
fn anchor(case: &str) -> String {
    let body: String = case
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '-' })
        .collect();
    format!("case-{body}")
}

/// The `summary` rows of the study, in display units.
fn summary_table(rows: &[crate::summary::Row], h: &mut String) {
    h.push_str("<table><tr><th class=l>case</th><th class=l>output</th><th class=l>unit</th><th>max |μ| + κσ</th><th>at t (s)</th><th>max σ</th><th>at t (s)</th><th>max |μ|</th><th>at t (s)</th></tr>\n");
    for r in rows {
        let u = plot::units::shown(&r.unit);
        let _ = write!(
            h,
            "<tr><td class=l>{}</td><td class=l>{}</td><td class=l>{}</td>",
            esc(&r.case),
            esc(&r.output),
            esc(&unit_text(&u.label))
        );
        for (x, t) in [r.peak, r.peak_sd, r.peak_mean] {
            let _ = write!(h, "<td>{}</td><td>{}</td>", fmt(x * u.scale), fmt(t));
        }
        h.push_str("</tr>\n");
    }
    h.push_str("</table>\n<p>Deterministic cases: the peak |x| in the first and last pairs; σ does not apply (–).</p>\n");
}

/// The peaks table of a deterministic case.
fn peaks_table(d: &HistoryData, h: &mut String) {
    h.push_str("<h3>Peaks</h3><table><tr><th class=l>output</th><th class=l>quantity</th><th>max |value|</th><th class=l>unit</th><th>at t (s)</th></tr>\n");
    let p = &d.peaks;
    let n = p.strings.get("output").map_or(0, |v| v.len());
    for i in 0..n {
        let out = &p.strings["output"][i];
        let shown = plot::units::shown(d.head.units.get(out).map_or("", |s| s.as_str()));
        let f = |c: &str| p.floats.get(c).map_or(f64::NAN, |v| v[i]);
        let _ = writeln!(
            h,
            "<tr><td class=l>{}</td><td class=l>{}</td><td>{}</td><td class=l>{}</td><td>{:.3}</td></tr>",
            esc(out),
            esc(&p
                .strings
                .get("quantity")
                .map_or(String::new(), |q| q[i].replace('_', " "))),
            fmt(f("max_abs") * shown.scale),
            esc(&shown.label),
            f("t_at_max")
        );
    }
    h.push_str("</table>\n");
}

/// The section of one case: parameters, solver, warnings, figures, files, jobs.
fn case_section(c: &Case, info: &CaseInfo, figures: bool, h: &mut String) -> Result<()> {
    let id = &c.head().case;
    let _ = writeln!(
        h,
        "<h2 id={}>Case <code>{}</code></h2>",
        anchor(id),
        esc(id)
    );
    let p = &info.parameters;
    let spans = p["bridge"]["spans"].as_array().map_or(0, |a| a.len());
    match c {
        Case::Spectral(_) => {
            let _ = writeln!(
                h,
                "<table><tr><th class=l>speed (m/s)</th><th class=l>track</th><th class=l>band (Hz)</th><th class=l>window (s)</th><th class=l>spans</th><th class=l>κ</th></tr><tr><td class=l>{}</td><td class=l>FRA class {}, k = {}</td><td class=l>{}–{}, {} points ({})</td><td class=l>0–{}, step {}</td><td class=l>{} × {} m, {} modes each</td><td class=l>{}</td></tr></table>",
                num(&p["speed"]),
                num(&p["track"]["class"]),
                num(&p["track"]["safety_factor"]),
                num(&p["frequency"]["min_hz"]),
                num(&p["frequency"]["max_hz"]),
                num(&p["frequency"]["points"]),
                num(&p["frequency"]["spacing"]),
                num(&p["time"]["end"]),
                num(&p["time"]["step"]),
                spans,
                num(&p["bridge"]["spans"][0]["length"]),
                num(&p["bridge"]["modes_per_span"]),
                num(&p["bounds_sigma"]),
            );
        }
        Case::History(_) => {
            let train = match &p["moving_forces"] {
                serde_json::Value::Null => "vehicle over a measured profile".to_string(),
                mf => match mf["hslm"].as_str() {
                    Some(t) => format!("HSLM {t} (EN 1991-2 Annex E), moving forces"),
                    None => "moving forces (axle list)".to_string(),
                },
            };
            let _ = writeln!(
                h,
                "<table><tr><th class=l>speed (m/s)</th><th class=l>train</th><th class=l>window (s)</th><th class=l>spans</th></tr><tr><td class=l>{}</td><td class=l>{}</td><td class=l>0–{}, step {}</td><td class=l>{} × {} m, {} modes each</td></tr></table>",
                num(&p["speed"]),
                esc(&train),
                num(&p["time"]["end"]),
                num(&p["time"]["step"]),
                spans,
                num(&p["bridge"]["spans"][0]["length"]),
                num(&p["bridge"]["modes_per_span"]),
            );
        }
    }
    let _ = writeln!(
        h,
        "<details><summary>all resolved parameters</summary><pre>{}</pre></details>",
        esc(&serde_json::to_string_pretty(p).unwrap_or_default())
    );
    if let Some(model) = &info.model {
        let _ = writeln!(h, "<h3>Model</h3><pre>{}</pre>", esc(&model.text()));
    }
    solver_section(info, h);
    if !info.warnings.is_empty() {
        h.push_str("<h3>Warnings and notes</h3><ul>\n");
        for w in &info.warnings {
            let _ = writeln!(h, "<li>{}</li>", num(w));
        }
        h.push_str("</ul>\n");
    }
    if let Case::History(d) = c {
        peaks_table(d, h);
    }
    h.push_str("<h3>Figures</h3>\n");
    if figures {
        let opts = plot::Options {
            formats: vec![plot::Format::Png],
            times: Vec::new(),
            filter: plot::Filter::default(),
        };
        for (n, f) in plot::figures_of(c, &opts) {
            // The slices repeat what the map shows; keep the page short.
            if n.ends_with("_epsd_slices") {
                continue;
            }
            h.push_str(&img(&f, &format!("{id}/{n}"))?);
        }
    } else {
        let _ = writeln!(
            h,
            "<p>Not inlined (this case governs no output's peak); <code>vbi-study plot DIR --study {} --case '{}'</code> draws them.</p>",
            esc(&c.head().study),
            esc(id)
        );
    }
    h.push_str("<h3>Files</h3><table><tr><th class=l>file</th><th>rows</th><th>bytes</th><th class=l>SHA-256</th></tr>\n");
    for f in &info.files {
        let _ = writeln!(
            h,
            "<tr><td class=l>{}</td><td>{}</td><td>{}</td><td class=l><code>{}</code></td></tr>",
            num(&f.path),
            num(f.rows),
            num(f.bytes),
            num(&f.sha256)
        );
    }
    h.push_str("</table>\n");
    // Non-finite timings (written as null) are left out of the sum.
    let secs: f64 = info
        .jobs
        .iter()
        .map(|j| j.seconds)
        .filter(|s| s.is_finite())
        .sum();
    let _ = writeln!(
        h,
        "<p>{} jobs, {:.2} s of compute in total ({} computed in the last run, the rest reused).</p>",
        info.jobs.len(),
        secs,
        info.jobs
            .iter()
            .filter(|j| j.status == JobStatus::Computed)
            .count()
    );
    Ok(())
}

/// The solver paragraph of a case, with its convergence table.
fn solver_section(info: &CaseInfo, h: &mut String) {
    let s = &info.solver;
    let bands = &s.convergence;
    let diverging = bands.iter().filter(|b| b.diverging).count();
    let _ = writeln!(
        h,
        "<h3>Solver</h3><p>{} {}; {} substeps per output step (internal step {} s); {}.{}</p>",
        num(&s.method),
        match s.order {
            None => String::new(),
            Some(order) => format!("order {}", num(order)),
        },
        num(s.substeps),
        num(s.internal_step_s),
        num(&s.integrator),
        if bands.is_empty() {
            String::new()
        } else {
            let every = match s.convergence_every_s {
                Some(e) => format!("; maxima over the output times {e} s apart"),
                None => String::new(),
            };
            format!(
                " Perturbation convergence: {} of {} (output, band) pairs diverge (max|o_k|/max|o_0| grows with k{every}).",
                diverging,
                bands.len()
            )
        }
    );
    if !bands.is_empty() {
        h.push_str("<table><tr><th class=l>output</th><th>band (Hz)</th><th class=l>max|o_k|/max|o_0|, k = 1…</th><th class=l>diverging</th></tr>\n");
        for b in bands {
            band_row(b, h);
        }
        h.push_str("</table>\n");
    }
}

fn band_row(b: &BandInfo, h: &mut String) {
    let ratios: Vec<String> = b.ratios.iter().map(|r| format!("{r:.3}")).collect();
    let _ = writeln!(
        h,
        "<tr><td class=l>{}</td><td>{:.2}–{:.2}</td><td class=l>{}</td><td class=l>{}</td></tr>",
        num(&b.output),
        b.lo_hz,
        b.hi_hz,
        ratios.join(", "),
        if b.diverging { "yes" } else { "no" }
    );
}

/// Writes `DIR/<study>/report.html` for every study; returns the paths.
pub fn report_dir(dir: &Path, filter: &plot::Filter) -> Result<Vec<PathBuf>> {
    let studies = filter.study_dirs(dir)?;
    let staging = plot::private_staging(dir)?;
    let mut out = Vec::new();
    for sd in studies {
        let html = study_html(&sd)?;
        let path = sd.join("report.html");
        staging.write(&path, html.as_bytes())?;
        out.push(path);
    }
    plot::drop_staging(dir);
    Ok(out)
}
