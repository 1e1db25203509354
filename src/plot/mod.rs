//! `vbi-study plot DIR`: figures from an output folder's files alone (no
//! re-solving). Per case and output: μ(t) with μ ± κσ (and the Monte Carlo
//! mean ± sd and sample paths when present), σ(t) spectral vs Monte Carlo,
//! the EPSD time–frequency map (log colour scale, the paper's Fig. 6) and
//! EPSD slices at chosen times (Fig. 7); per swept study, the peak of
//! `|μ| + κσ` over time against the first swept parameter.
//!
//! Text is drawn with the DejaVu Sans font embedded in the binary
//! (`assets/fonts`, plotters' `ab_glyph` feature), so no system font
//! library is needed.

pub mod draw;

use plotters::prelude::*;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Once;

use crate::error::{Error, Result};
use crate::store::manifest::{self, Manifest};
use crate::store::parquet::{self, ReadTable};
use crate::store::{Staging, layout};
use draw::{Band, HeatMap, Line, LineChart};

/// Figure size in pixels (PNG) or user units (SVG).
pub const SIZE: (u32, u32) = (1000, 600);

static FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The font is shipped with the program; failing to parse it is a bug.
        if plotters::style::register_font("sans-serif", FontStyle::Normal, FONT).is_err() {
            panic!("the embedded DejaVu Sans font does not parse");
        }
    });
}

/// Image formats.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Format {
    Png,
    Svg,
}

impl Format {
    pub fn ext(self) -> &'static str {
        match self {
            Format::Png => "png",
            Format::Svg => "svg",
        }
    }
}

/// A figure ready to render.
pub enum Figure {
    Lines(LineChart),
    Heat(HeatMap),
}

mod shift {
    pub type Shift2D<DB> = plotters::drawing::DrawingArea<DB, plotters::coord::Shift>;
}
use shift::Shift2D;

impl Figure {
    fn render_on<DB: DrawingBackend>(&self, root: Shift2D<DB>) -> draw::DrawResult {
        match self {
            Figure::Lines(c) => draw::line_chart(&root, c),
            Figure::Heat(h) => draw::heat_map(&root, h),
        }
    }
}

fn plot_error(what: &str, e: String) -> Error {
    Error::io(format!("drawing {what}"), std::io::Error::other(e))
}

/// Renders a figure as PNG bytes.
pub fn png(fig: &Figure, what: &str) -> Result<Vec<u8>> {
    register_font();
    let (w, h) = SIZE;
    let mut buf = vec![0u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, SIZE).into_drawing_area();
        fig.render_on(root).map_err(|e| plot_error(what, e))?;
    }
    let img = image::RgbImage::from_raw(w, h, buf).expect("the buffer has w·h·3 bytes");
    let mut out = std::io::Cursor::new(Vec::new());
    img.write_to(&mut out, image::ImageOutputFormat::Png)
        .map_err(|e| plot_error(what, e.to_string()))?;
    Ok(out.into_inner())
}

/// Renders a figure as an SVG document.
pub fn svg(fig: &Figure, what: &str) -> Result<String> {
    register_font();
    let mut s = String::new();
    {
        let root = SVGBackend::with_string(&mut s, SIZE).into_drawing_area();
        fig.render_on(root).map_err(|e| plot_error(what, e))?;
    }
    Ok(s)
}

/// What `plot` draws.
#[derive(Debug, Clone)]
pub struct Options {
    pub formats: Vec<Format>,
    /// Times of the EPSD slices, s; empty: four evenly spaced in the window.
    pub times: Vec<f64>,
}

/// One case's result files, read back.
pub struct CaseData {
    pub study: String,
    pub case: String,
    pub sweep: serde_json::Map<String, serde_json::Value>,
    pub moments: ReadTable,
    pub epsd: ReadTable,
    pub mc: Option<ReadTable>,
    pub paths: Option<ReadTable>,
    pub units: HashMap<String, String>,
    pub kappa: f64,
    /// Output names in file order.
    pub outputs: Vec<String>,
}

fn optional(path: &Path) -> Result<Option<ReadTable>> {
    if path.is_file() {
        parquet::read(path).map(Some)
    } else {
        Ok(None)
    }
}

/// The study folders of an output folder (those with a manifest); an
/// error when there are none.
pub fn study_dirs(dir: &Path) -> Result<Vec<PathBuf>> {
    if !dir.is_dir() {
        return Err(Error::Usage(format!(
            "{} is not an output folder (run `vbi-study run STUDY --out {}` first)",
            dir.display(),
            dir.display()
        )));
    }
    let v = manifest::study_dirs(dir)?;
    if v.is_empty() {
        return Err(Error::Usage(format!(
            "{} holds no study results (no <study>/manifest.json); run `vbi-study run STUDY --out {}` first",
            dir.display(),
            dir.display()
        )));
    }
    Ok(v)
}

/// Reads every case of the study in `study_dir` (manifest `m`), in manifest order.
pub fn load_study(study_dir: &Path, m: &Manifest) -> Result<Vec<CaseData>> {
    let mut out = Vec::new();
    for c in &m.cases {
        let dir = study_dir.join(&c.id);
        let moments = parquet::read(&dir.join("moments.parquet"))?;
        let epsd = parquet::read(&dir.join("epsd.parquet"))?;
        let units: HashMap<String, String> = moments
            .metadata
            .get("units")
            .and_then(|u| serde_json::from_str(u).ok())
            .unwrap_or_default();
        let kappa = moments
            .metadata
            .get("bounds_sigma")
            .and_then(|k| k.parse().ok())
            .unwrap_or(3.0);
        let mut outputs: Vec<String> = Vec::new();
        for o in moments.strings.get("output").into_iter().flatten() {
            if outputs.last() != Some(o) && !outputs.contains(o) {
                outputs.push(o.clone());
            }
        }
        out.push(CaseData {
            study: m.study.name.clone(),
            case: c.id.clone(),
            sweep: c.sweep.clone(),
            mc: optional(&dir.join("mc.parquet"))?,
            paths: optional(&dir.join("mc_paths.parquet"))?,
            moments,
            epsd,
            units,
            kappa,
            outputs,
        });
    }
    Ok(out)
}

/// Rows of `output` in a table (contiguous in our files, but not assumed).
fn rows(t: &ReadTable, output: &str) -> Vec<usize> {
    t.strings
        .get("output")
        .map(|o| {
            o.iter()
                .enumerate()
                .filter(|(_, n)| *n == output)
                .map(|(i, _)| i)
                .collect()
        })
        .unwrap_or_default()
}

fn pick(t: &ReadTable, col: &str, idx: &[usize]) -> Vec<f64> {
    match t.floats.get(col) {
        Some(c) => idx.iter().map(|&i| c[i]).collect(),
        None => Vec::new(),
    }
}

const BLUE_: RGBColor = RGBColor(31, 119, 180);
const RED_: RGBColor = RGBColor(214, 39, 40);
const ORANGE_: RGBColor = RGBColor(255, 127, 14);
const GREY_: RGBColor = RGBColor(150, 150, 150);
const SLICE_COLOURS: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
];

fn kappa_text(k: f64) -> String {
    crate::study::format_number(k)
}

/// Output unit as shown on axes (`m/s^2` → `m/s²`).
pub fn pretty_unit(u: &str) -> String {
    u.replace("^2", "²").replace("^3", "³")
}

/// The per-output figures of a case: `(file stem, figure)`.
pub fn case_figures(d: &CaseData, opts: &Options) -> Vec<(String, Figure)> {
    let mut figs = Vec::new();
    for out in &d.outputs {
        let unit = pretty_unit(d.units.get(out).map_or("", |s| s.as_str()));
        let r = rows(&d.moments, out);
        let t = pick(&d.moments, "t", &r);
        let mean = pick(&d.moments, "mean", &r);
        let sd = pick(&d.moments, "sd", &r);
        let k = kappa_text(d.kappa);
        let tag = format!("{} / {}", d.study, d.case);

        // μ(t) and bounds, MC mean ± sd and sample paths.
        let mut lines = Vec::new();
        if let Some(p) = &d.paths {
            let pr = rows(p, out);
            let samples = pick(p, "sample", &pr);
            let (pt, pv) = (pick(p, "t", &pr), pick(p, "value", &pr));
            let mut ids: Vec<f64> = samples.clone();
            ids.dedup();
            for (n, id) in ids.iter().enumerate() {
                let points: Vec<(f64, f64)> = (0..samples.len())
                    .filter(|&i| samples[i] == *id)
                    .map(|i| (pt[i], pv[i]))
                    .collect();
                lines.push(Line {
                    points,
                    color: GREY_,
                    width: 1,
                    dashed: false,
                    label: (n == 0).then(|| format!("Monte Carlo samples ({})", ids.len())),
                });
            }
        }
        lines.push(Line {
            points: t.iter().copied().zip(mean.iter().copied()).collect(),
            color: BLUE_,
            width: 2,
            dashed: false,
            label: Some("μ(t) spectral".into()),
        });
        let mut mc_sd = None;
        if let Some(mc) = &d.mc {
            let mr = rows(mc, out);
            let (mt, mm, ms) = (
                pick(mc, "t", &mr),
                pick(mc, "mean", &mr),
                pick(mc, "sd", &mr),
            );
            lines.push(Line {
                points: mt.iter().copied().zip(mm.iter().copied()).collect(),
                color: RED_,
                width: 1,
                dashed: false,
                label: Some("Monte Carlo mean".into()),
            });
            for (sign, label) in [
                (1.0, Some(format!("Monte Carlo mean ± {k} sd"))),
                (-1.0, None),
            ] {
                lines.push(Line {
                    points: (0..mt.len())
                        .map(|i| (mt[i], mm[i] + sign * d.kappa * ms[i]))
                        .collect(),
                    color: ORANGE_,
                    width: 1,
                    dashed: false,
                    label,
                });
            }
            mc_sd = Some(mt.into_iter().zip(ms).collect::<Vec<_>>());
        }
        figs.push((
            format!("{out}_moments"),
            Figure::Lines(LineChart {
                title: format!("{tag}: {out}, mean and μ ± {k}σ"),
                x_label: "t (s)".into(),
                y_label: format!("{out} ({unit})"),
                bands: vec![Band {
                    x: t.clone(),
                    lower: pick(&d.moments, "lower", &r),
                    upper: pick(&d.moments, "upper", &r),
                    color: BLUE_,
                    label: format!("μ ± {k}σ spectral"),
                }],
                lines,
                log_y: false,
            }),
        ));

        // σ(t).
        let mut lines = vec![Line {
            points: t.iter().copied().zip(sd.iter().copied()).collect(),
            color: BLUE_,
            width: 2,
            dashed: false,
            label: Some("σ(t) spectral".into()),
        }];
        if let Some(m) = mc_sd {
            lines.push(Line {
                points: m,
                color: RED_,
                width: 1,
                dashed: false,
                label: Some("Monte Carlo sd".into()),
            });
        }
        figs.push((
            format!("{out}_sigma"),
            Figure::Lines(LineChart {
                title: format!("{tag}: {out}, standard deviation σ(t)"),
                x_label: "t (s)".into(),
                y_label: format!("σ of {out} ({unit})"),
                bands: Vec::new(),
                lines,
                log_y: false,
            }),
        ));

        // EPSD map and slices.
        let er = rows(&d.epsd, out);
        let (et, ef, es) = (
            pick(&d.epsd, "t", &er),
            pick(&d.epsd, "f_hz", &er),
            pick(&d.epsd, "epsd", &er),
        );
        let Some(&t0) = et.first() else { continue };
        let nf = et.iter().take_while(|&&x| x == t0).count();
        if nf == 0 || et.len() % nf != 0 {
            continue;
        }
        let nt = et.len() / nf;
        let times: Vec<f64> = (0..nt).map(|i| et[i * nf]).collect();
        let freqs: Vec<f64> = ef[..nf].to_vec();
        let su = if unit.contains('/') || unit.contains('²') || unit.contains('·') {
            format!("({unit})²/Hz")
        } else {
            format!("{unit}²/Hz")
        };
        figs.push((
            format!("{out}_epsd"),
            Figure::Heat(downsample(
                HeatMap {
                    title: format!("{tag}: {out}, EPSD S(f, t)"),
                    t: times.clone(),
                    f: freqs.clone(),
                    s: es.clone(),
                    unit: su.clone(),
                    decades: 6.0,
                },
                250,
                250,
            )),
        ));
        let chosen: Vec<usize> = if opts.times.is_empty() {
            let end = *times.last().unwrap_or(&0.0);
            [0.2, 0.4, 0.6, 0.8]
                .iter()
                .map(|f| nearest(&times, f * end))
                .collect()
        } else {
            opts.times.iter().map(|&x| nearest(&times, x)).collect()
        };
        let lines = chosen
            .iter()
            .enumerate()
            .map(|(n, &i)| Line {
                points: (0..nf).map(|j| (freqs[j], es[i * nf + j])).collect(),
                color: SLICE_COLOURS[n % SLICE_COLOURS.len()],
                width: 2,
                dashed: false,
                label: Some(format!("t = {} s", draw::tick(times[i]))),
            })
            .collect();
        figs.push((
            format!("{out}_epsd_slices"),
            Figure::Lines(LineChart {
                title: format!("{tag}: {out}, EPSD at fixed times"),
                x_label: "f (Hz)".into(),
                y_label: format!("S ({su})"),
                bands: Vec::new(),
                lines,
                log_y: true,
            }),
        ));
    }
    figs
}

fn nearest(times: &[f64], t: f64) -> usize {
    (0..times.len())
        .min_by(|&a, &b| (times[a] - t).abs().total_cmp(&(times[b] - t).abs()))
        .unwrap_or(0)
}

/// At most `mt × mf` cells, keeping every `k`-th row and column (a map
/// finer than the image's pixels only makes a larger file).
fn downsample(h: HeatMap, mt: usize, mf: usize) -> HeatMap {
    let (nt, nf) = (h.t.len(), h.f.len());
    let (st, sf) = (nt.div_ceil(mt).max(1), nf.div_ceil(mf).max(1));
    if st == 1 && sf == 1 {
        return h;
    }
    let ti: Vec<usize> = (0..nt).step_by(st).collect();
    let fi: Vec<usize> = (0..nf).step_by(sf).collect();
    let s = ti
        .iter()
        .flat_map(|&i| fi.iter().map(move |&j| (i, j)))
        .map(|(i, j)| h.s[i * nf + j])
        .collect();
    HeatMap {
        t: ti.iter().map(|&i| h.t[i]).collect(),
        f: fi.iter().map(|&j| h.f[j]).collect(),
        s,
        ..h
    }
}

/// Figures across the cases of a sweep: peak over time of `|μ| + κσ`
/// (the larger of `upper` and `−lower`) per output against the first swept
/// numeric key, one line per combination of the other keys.
pub fn sweep_figures(cases: &[CaseData]) -> Vec<(String, Figure)> {
    let Some(first) = cases.first() else {
        return Vec::new();
    };
    let Some(key) = first
        .sweep
        .iter()
        .find(|(_, v)| v.is_number())
        .map(|(k, _)| k.clone())
    else {
        return Vec::new();
    };
    if cases.len() < 2 {
        return Vec::new();
    }
    let mut figs = Vec::new();
    for out in &first.outputs {
        let mut groups: Vec<(String, Vec<(f64, f64)>)> = Vec::new();
        for c in cases {
            let Some(x) = c.sweep.get(&key).and_then(|v| v.as_f64()) else {
                continue;
            };
            let r = rows(&c.moments, out);
            let peak = pick(&c.moments, "upper", &r)
                .into_iter()
                .chain(pick(&c.moments, "lower", &r).into_iter().map(|v| -v))
                .fold(f64::NEG_INFINITY, f64::max);
            let rest: Vec<String> = c
                .sweep
                .iter()
                .filter(|(k, _)| **k != key)
                .map(|(k, v)| format!("{k}={}", crate::study::format_value(v)))
                .collect();
            let label = rest.join(", ");
            match groups.iter_mut().find(|g| g.0 == label) {
                Some(g) => g.1.push((x, peak)),
                None => groups.push((label, vec![(x, peak)])),
            }
        }
        let unit = pretty_unit(first.units.get(out).map_or("", |s| s.as_str()));
        let k = kappa_text(first.kappa);
        let lines = groups
            .into_iter()
            .enumerate()
            .map(|(n, (label, mut pts))| {
                pts.sort_by(|a, b| a.0.total_cmp(&b.0));
                Line {
                    points: pts,
                    color: SLICE_COLOURS[n % SLICE_COLOURS.len()],
                    width: 2,
                    dashed: false,
                    label: Some(if label.is_empty() {
                        format!("max over t of |μ| + {k}σ")
                    } else {
                        label
                    }),
                }
            })
            .collect();
        figs.push((
            format!("sweep_{out}"),
            Figure::Lines(LineChart {
                title: format!("{}: peak of |μ| + {k}σ of {out} against {key}", first.study),
                x_label: sweep_axis(&key),
                y_label: format!("max_t (|μ| + {k}σ) of {out} ({unit})"),
                bands: Vec::new(),
                lines,
                log_y: false,
            }),
        ));
    }
    figs
}

/// Axis label of a swept key, with its unit when it is a known one.
fn sweep_axis(key: &str) -> String {
    let unit = match key.rsplit('.').next().unwrap_or(key) {
        "speed" => " (m/s)",
        "length" => " (m)",
        "EI" => " (N·m²)",
        "mass_per_length" => " (kg/m)",
        "mass" => " (kg)",
        "stiffness" => " (N/m)",
        "damping" => " (N·s/m)",
        _ => "",
    };
    format!("{key}{unit}")
}

/// Every figure of a study: `(path relative to the study folder without
/// extension, figure)`, sweep figures first.
pub fn study_figures(cases: &[CaseData], opts: &Options) -> Vec<(String, Figure)> {
    let mut v: Vec<(String, Figure)> = sweep_figures(cases)
        .into_iter()
        .map(|(n, f)| (format!("plots/{n}"), f))
        .collect();
    for c in cases {
        v.extend(
            case_figures(c, opts)
                .into_iter()
                .map(|(n, f)| (format!("plots/{}/{n}", c.case), f)),
        );
    }
    v
}

/// Draws every figure of every study in `dir` into `DIR/<study>/plots/`,
/// each file written atomically. Returns the files written.
pub fn plot_dir(dir: &Path, opts: &Options) -> Result<Vec<PathBuf>> {
    let studies = study_dirs(dir)?;
    let staging = private_staging(dir)?;
    let mut written = Vec::new();
    for sd in studies {
        let cases = load_study(&sd, &Manifest::read(&sd)?)?;
        for (rel, fig) in study_figures(&cases, opts) {
            for f in &opts.formats {
                let path = sd.join(format!("{rel}.{}", f.ext()));
                let what = path.display().to_string();
                let bytes = match f {
                    Format::Png => png(&fig, &what)?,
                    Format::Svg => svg(&fig, &what)?.into_bytes(),
                };
                staging.write(&path, &bytes)?;
                written.push(path);
            }
        }
    }
    drop_staging(dir);
    Ok(written)
}

fn staging_dir(dir: &Path) -> PathBuf {
    layout::vbi(dir).join(format!("staging-{}", std::process::id()))
}

/// A staging folder of this process only, so that `plot` and `report`
/// never clear the one a concurrent `run` uses.
pub fn private_staging(dir: &Path) -> Result<Staging> {
    Staging::new(staging_dir(dir))
}

/// Removes the folder of [`private_staging`].
pub fn drop_staging(dir: &Path) {
    let _ = std::fs::remove_dir_all(staging_dir(dir));
}
