//! The figures of a case and of a sweep, as plain data for [`super::draw`].
//! Values are shown in display units ([`super::units::shown`]); the files
//! keep SI.

use plotters::style::RGBColor;
use std::collections::HashMap;

use super::draw::{self, Band, HeatMap, Line, LineChart};
use super::load::{Case, CaseData, CaseHead, HistoryData, pick};
use super::units::{Shown, case_label, key_unit, output_title, shown};
use super::{Figure, Options};

const BLUE: RGBColor = RGBColor(31, 119, 180);
const RED: RGBColor = RGBColor(214, 39, 40);
const ORANGE: RGBColor = RGBColor(255, 127, 14);
const GREY: RGBColor = RGBColor(150, 150, 150);
const BLACK: RGBColor = RGBColor(0, 0, 0);
/// Matplotlib's `tab10`, so ten HSLM trains get ten colours.
pub const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

fn kappa_text(k: f64) -> String {
    crate::study::format_number(k)
}

fn line(points: Vec<(f64, f64)>, color: RGBColor, width: u32, label: Option<String>) -> Line {
    Line {
        points,
        color,
        width,
        dashed: false,
        markers: false,
        label,
    }
}

fn scaled(x: &[f64], y: &[f64], s: f64) -> Vec<(f64, f64)> {
    x.iter().zip(y).map(|(&a, &b)| (a, b * s)).collect()
}

impl CaseHead {
    fn unit(&self, output: &str) -> Shown {
        shown(self.units.get(output).map_or("", |s| s.as_str()))
    }

    /// `study, case: output: what it is`.
    fn title(&self, output: &str, what: &str) -> String {
        format!(
            "{} ({}): {}{what}",
            self.study,
            case_label(&self.sweep),
            output_title(&self.parameters, output)
        )
    }
}

/// The per-output figures of a spectral case: `(file stem, figure)`.
pub fn case_figures(d: &CaseData, opts: &Options) -> Vec<(String, Figure)> {
    let mut figs = Vec::new();
    let h = &d.head;
    let k = kappa_text(d.kappa);
    for out in &h.outputs {
        let u = h.unit(out);
        let r = d.moments.rows_of(out);
        let t = pick(&d.moments, "t", &r);
        let mean = pick(&d.moments, "mean", &r);
        let sd = pick(&d.moments, "sd", &r);
        let s = u.scale;

        // μ(t) and bounds, MC mean ± sd and sample paths.
        let mut lines = Vec::new();
        if let Some(p) = &d.paths {
            let pr = p.rows_of(out);
            let samples = pick(p, "sample", &pr);
            let (pt, pv) = (pick(p, "t", &pr), pick(p, "value", &pr));
            let mut ids: Vec<f64> = samples.clone();
            ids.dedup();
            for (n, id) in ids.iter().enumerate() {
                let points: Vec<(f64, f64)> = (0..samples.len())
                    .filter(|&i| samples[i] == *id)
                    .map(|i| (pt[i], pv[i] * s))
                    .collect();
                lines.push(line(
                    points,
                    GREY,
                    1,
                    (n == 0).then(|| format!("Monte Carlo samples ({})", ids.len())),
                ));
            }
        }
        lines.push(line(
            scaled(&t, &mean, s),
            BLUE,
            2,
            Some("μ(t) spectral".into()),
        ));
        let mut mc_sd = None;
        if let Some(mc) = &d.mc {
            let mr = mc.rows_of(out);
            let (mt, mm, ms) = (
                pick(mc, "t", &mr),
                pick(mc, "mean", &mr),
                pick(mc, "sd", &mr),
            );
            lines.push(line(
                scaled(&mt, &mm, s),
                RED,
                1,
                Some("Monte Carlo mean".into()),
            ));
            for (sign, label) in [
                (1.0, Some(format!("Monte Carlo mean ± {k} sd"))),
                (-1.0, None),
            ] {
                lines.push(line(
                    (0..mt.len())
                        .map(|i| (mt[i], (mm[i] + sign * d.kappa * ms[i]) * s))
                        .collect(),
                    ORANGE,
                    1,
                    label,
                ));
            }
            mc_sd = Some(scaled(&mt, &ms, s));
        }
        let scale_all = |v: Vec<f64>| v.into_iter().map(|x| x * s).collect::<Vec<_>>();
        figs.push((
            format!("{out}_moments"),
            Figure::Lines(LineChart {
                title: h.title(out, &format!(", mean and μ ± {k}σ")),
                x_label: "t (s)".into(),
                y_label: u.axis(out),
                bands: vec![Band {
                    x: t.clone(),
                    lower: scale_all(pick(&d.moments, "lower", &r)),
                    upper: scale_all(pick(&d.moments, "upper", &r)),
                    color: BLUE,
                    label: format!("μ ± {k}σ spectral"),
                }],
                lines,
                log_y: false,
            }),
        ));

        // σ(t).
        let mut lines = vec![line(
            scaled(&t, &sd, s),
            BLUE,
            2,
            Some("σ(t) spectral".into()),
        )];
        if let Some(m) = mc_sd {
            lines.push(line(m, RED, 1, Some("Monte Carlo sd".into())));
        }
        figs.push((
            format!("{out}_sigma"),
            Figure::Lines(LineChart {
                title: h.title(out, ", standard deviation σ(t)"),
                x_label: "t (s)".into(),
                y_label: u.axis(&format!("σ of {out}")),
                bands: Vec::new(),
                lines,
                log_y: false,
            }),
        ));
        figs.extend(epsd_figures(d, out, &u, opts));
    }
    figs
}

/// The EPSD map of `out` and its slices at chosen times.
fn epsd_figures(d: &CaseData, out: &str, u: &Shown, opts: &Options) -> Vec<(String, Figure)> {
    let er = d.epsd.rows_of(out);
    let (et, ef, es) = (
        pick(&d.epsd, "t", &er),
        pick(&d.epsd, "f_hz", &er),
        pick(&d.epsd, "epsd", &er),
    );
    let Some(&t0) = et.first() else {
        return Vec::new();
    };
    let nf = et.iter().take_while(|&&x| x == t0).count();
    if nf == 0 || et.len() % nf != 0 {
        return Vec::new();
    }
    let density = u.density();
    let es: Vec<f64> = es.into_iter().map(|x| x * density.scale).collect();
    let nt = et.len() / nf;
    let times: Vec<f64> = (0..nt).map(|i| et[i * nf]).collect();
    let freqs: Vec<f64> = ef[..nf].to_vec();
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
        .map(|(n, &i)| {
            line(
                (0..nf).map(|j| (freqs[j], es[i * nf + j])).collect(),
                PALETTE[n % PALETTE.len()],
                2,
                Some(format!("t = {} s", draw::tick(times[i]))),
            )
        })
        .collect();
    let h = &d.head;
    vec![
        (
            format!("{out}_epsd_slices"),
            Figure::Lines(LineChart {
                title: h.title(out, ", EPSD at fixed times"),
                x_label: "f (Hz)".into(),
                y_label: format!("S ({})", density.label),
                bands: Vec::new(),
                lines,
                log_y: true,
            }),
        ),
        (
            format!("{out}_epsd"),
            Figure::Heat(downsample(
                HeatMap {
                    title: h.title(out, ", EPSD S(f, t)"),
                    t: times,
                    f: freqs,
                    s: es,
                    unit: density.label,
                    decades: 6.0,
                },
                250,
                250,
            )),
        ),
    ]
}

fn nearest(times: &[f64], t: f64) -> usize {
    (0..times.len())
        .min_by(|&a, &b| (times[a] - t).abs().total_cmp(&(times[b] - t).abs()))
        .unwrap_or(0)
}

/// At most `mt × mf` cells, keeping every `k`-th row and column (a map
/// finer than the image's pixels only makes a larger file).
pub fn downsample(h: HeatMap, mt: usize, mf: usize) -> HeatMap {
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

/// The time history of each output of a deterministic case, its peak
/// marked.
pub fn history_figures(d: &HistoryData) -> Vec<(String, Figure)> {
    let h = &d.head;
    let mut figs = Vec::new();
    for out in &h.outputs {
        let u = h.unit(out);
        let r = d.history.rows_of(out);
        let pts = scaled(
            &pick(&d.history, "t", &r),
            &pick(&d.history, "value", &r),
            u.scale,
        );
        let Some(&(tp, vp)) = pts.iter().max_by(|a, b| a.1.abs().total_cmp(&b.1.abs())) else {
            continue;
        };
        let mut peak = line(
            vec![(tp, vp)],
            RED,
            1,
            Some(format!(
                "max |value| = {} {} at t = {} s",
                draw::tick(vp.abs()),
                u.label,
                draw::tick(tp)
            )),
        );
        peak.markers = true;
        figs.push((
            format!("{out}_history"),
            Figure::Lines(LineChart {
                title: h.title(out, ", time history"),
                x_label: "t (s)".into(),
                y_label: u.axis(out),
                bands: Vec::new(),
                lines: vec![line(pts, BLUE, 2, Some(out.clone())), peak],
                log_y: false,
            }),
        ));
    }
    figs
}

/// One case's point of a sweep figure: its swept values and, per output,
/// the peak plotted (`max_t |μ| + κσ`, or `max_t |x|` of a deterministic
/// history).
pub struct SweepPoint {
    pub sweep: serde_json::Map<String, serde_json::Value>,
    pub peaks: HashMap<String, f64>,
}

/// What a study's sweep figures are drawn from, gathered case by case.
#[derive(Default)]
pub struct SweepSet {
    pub study: String,
    /// κ of spectral cases; none for deterministic ones.
    pub kappa: Option<f64>,
    pub outputs: Vec<String>,
    pub units: HashMap<String, String>,
    /// Output → study-file entry (for titles and limits).
    pub specs: HashMap<String, serde_json::Value>,
    pub points: Vec<SweepPoint>,
}

impl SweepSet {
    fn first_case(&mut self, h: &CaseHead) {
        if self.points.is_empty() {
            self.study = h.study.clone();
            self.outputs = h.outputs.clone();
            self.units = h.units.clone();
            for o in h.parameters["outputs"].as_array().into_iter().flatten() {
                if let Some(n) = o["name"].as_str() {
                    self.specs.insert(n.to_string(), o.clone());
                }
            }
        }
    }

    /// Adds a case: the peak of each output as `vbi-study summary` gives it.
    pub fn add(&mut self, case: &Case) {
        self.first_case(case.head());
        if let Case::Spectral(d) = case {
            self.kappa = Some(d.kappa);
        }
        let peaks = crate::summary::case_rows(case)
            .into_iter()
            .map(|r| (r.output, r.peak.0))
            .collect();
        self.points.push(SweepPoint {
            sweep: case.head().sweep.clone(),
            peaks,
        });
    }
}

/// EN 1990 A2.4.4.2.1's peak deck accelerations: ballasted track, and
/// direct fastening (m/s²), drawn on a deterministic sweep of a bridge
/// acceleration.
const DECK_LIMITS: [(f64, &str); 2] = [
    (3.5, "3.5 m/s² ballasted (EN 1990)"),
    (5.0, "5 m/s² direct fastening"),
];

fn is_deck_acceleration(spec: Option<&serde_json::Value>) -> bool {
    spec.is_some_and(|s| s["bridge_point"].is_object() && s["quantity"] == "acceleration")
}

/// Figures across the cases of a sweep: per output, the peak against the
/// first swept numeric key, one line (with markers) per combination of the
/// other keys; with several lines, their envelope; for a deterministic
/// deck acceleration, the EN 1990 limits.
pub fn sweep_figures(set: &SweepSet) -> Vec<(String, Figure)> {
    let Some(first) = set.points.first() else {
        return Vec::new();
    };
    // The first numeric key that takes two values at least.
    let varies = |k: &String| {
        let mut v = set.points.iter().filter_map(|p| p.sweep.get(k)?.as_f64());
        let first = v.next();
        v.any(|x| Some(x) != first)
    };
    let Some(key) = first
        .sweep
        .iter()
        .find(|(k, v)| v.is_number() && varies(k))
        .map(|(k, _)| k.clone())
    else {
        return Vec::new();
    };
    if set.points.len() < 2 {
        return Vec::new();
    }
    let mut figs = Vec::new();
    for out in &set.outputs {
        let u = shown(set.units.get(out).map_or("", |s| s.as_str()));
        let mut groups: Vec<(String, Vec<(f64, f64)>)> = Vec::new();
        for p in &set.points {
            let (Some(x), Some(&peak)) =
                (p.sweep.get(&key).and_then(|v| v.as_f64()), p.peaks.get(out))
            else {
                continue;
            };
            let others = p.sweep.iter().filter(|(k, _)| **k != key);
            // One other key: its values name the lines (the title names the key).
            let rest: Vec<String> = if p.sweep.len() == 2 {
                others.map(|(_, v)| crate::study::format_value(v)).collect()
            } else {
                others
                    .map(|(k, v)| format!("{k} = {}", crate::study::format_value(v)))
                    .collect()
            };
            let label = rest.join(", ");
            match groups.iter_mut().find(|g| g.0 == label) {
                Some(g) => g.1.push((x, peak * u.scale)),
                None => groups.push((label, vec![(x, peak * u.scale)])),
            }
        }
        let (what, short) = match set.kappa {
            Some(k) => {
                let k = kappa_text(k);
                (format!("peak of |μ| + {k}σ"), format!("max_t (|μ| + {k}σ)"))
            }
            None => ("peak |value|".to_string(), "max_t |value|".to_string()),
        };
        let several = groups.len() > 1;
        let mut lines: Vec<Line> = Vec::new();
        let mut envelope: Vec<(f64, f64)> = Vec::new();
        for (n, (label, mut pts)) in groups.into_iter().enumerate() {
            pts.sort_by(|a, b| a.0.total_cmp(&b.0));
            for &(x, y) in &pts {
                match envelope.iter_mut().find(|e| e.0 == x) {
                    Some(e) => e.1 = e.1.max(y),
                    None => envelope.push((x, y)),
                }
            }
            let mut l = line(
                pts,
                PALETTE[n % PALETTE.len()],
                if several { 1 } else { 2 },
                Some(if label.is_empty() {
                    what.clone()
                } else {
                    label
                }),
            );
            l.markers = true;
            lines.push(l);
        }
        if several {
            envelope.sort_by(|a, b| a.0.total_cmp(&b.0));
            lines.push(line(envelope, BLACK, 3, Some("envelope".into())));
        }
        let spec = set.specs.get(out);
        if set.kappa.is_none() && is_deck_acceleration(spec) {
            let (x0, x1) = lines
                .iter()
                .flat_map(|l| l.points.iter().map(|p| p.0))
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
                    (a.min(x), b.max(x))
                });
            for (n, (limit, label)) in DECK_LIMITS.iter().enumerate() {
                let mut l = line(
                    vec![(x0, *limit), (x1, *limit)],
                    if n == 0 { RED } else { ORANGE },
                    2,
                    Some(label.to_string()),
                );
                l.dashed = true;
                lines.push(l);
            }
        }
        let described = spec.map_or_else(
            || out.clone(),
            |s| format!("{out} ({})", super::units::describe_output(s)),
        );
        let unit = key_unit(&key);
        let per_line = match first.sweep.keys().find(|k| **k != key) {
            Some(k) if first.sweep.len() == 2 => format!(", per {k}"),
            _ => String::new(),
        };
        figs.push((
            format!("sweep_{out}"),
            Figure::Lines(LineChart {
                title: format!(
                    "{}: {what} of {described} against {key}{per_line}",
                    set.study
                ),
                x_label: if unit.is_empty() {
                    key.clone()
                } else {
                    format!("{key} ({unit})")
                },
                y_label: u.axis(&format!("{short} of {out}")),
                bands: Vec::new(),
                lines,
                log_y: false,
            }),
        ));
    }
    figs
}
