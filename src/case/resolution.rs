//! Whether the frequency grid resolves the bridge's resonances: a warning
//! for each span (or the whole bridge) whose modes in the band are narrower
//! than the grid spacing, and one when no mode lies in the band at all. A
//! continuous beam's modes come from the built model, hence this file sits
//! above the study layer.

use std::f64::consts::PI;

use crate::model;
use crate::study::number::{format_number as num, round_sig};
use crate::study::validate::{MAX_MODES_PER_SPAN, Report};
use crate::study::{Spacing, Span, StudyDoc};

/// Warns when the frequency grid cannot resolve a bridge resonance in the
/// band; only for a document that broke no rule, since the modes of a bad
/// bridge mean nothing.
pub fn warnings(doc: &StudyDoc, report: &mut Report) {
    let Some(f) = &doc.frequency else { return };
    let band_ok =
        f.min_hz.is_finite() && f.max_hz.is_finite() && 0.0 < f.min_hz && f.min_hz < f.max_hz;
    if !band_ok || f.points < 2 || doc.bridge.spans.is_empty() || !report.problems.is_empty() {
        return;
    }
    let groups = bridge_modes(doc);
    let mut any_in_band = false;
    let mut texts: Vec<(Option<usize>, String)> = Vec::new();
    for (group, modes) in &groups {
        let in_band: Vec<(u32, f64, f64)> = modes
            .iter()
            .copied()
            .filter(|(_, fr, _)| fr.is_finite() && (f.min_hz..=f.max_hz).contains(fr))
            .collect();
        any_in_band |= !in_band.is_empty();
        let whose = if group.is_some() {
            "this span"
        } else {
            "the bridge"
        };
        if let Some(text) = coarse_grid_text(doc, &in_band, whose) {
            texts.push((*group, text));
        }
    }
    for (spans, text) in group_identical(texts) {
        report.warn(format!("frequency grid too coarse for {spans}: {text}"));
    }
    if !any_in_band {
        let firsts: Vec<String> = groups
            .iter()
            .filter_map(|(_, m)| m.first())
            .map(|&(_, fr, _)| format!("{} Hz", num(round_sig(fr))))
            .collect();
        report.warn(format!(
            "no bridge mode lies inside the band {}–{} Hz (first modes: {}); the bridge \
             response will miss its resonances",
            num(f.min_hz),
            num(f.max_hz),
            firsts.join(", ")
        ));
    }
}

/// A span (or `None`: the whole bridge) and its modes `(n, f_hz, ξ)`.
type ModeGroup = (Option<usize>, Vec<(u32, f64, f64)>);

/// The bridge's modes as `(span, [(n, f_hz, ξ)])` groups: one per simply
/// supported span, or one group (`None`) of the whole bridge's modes.
fn bridge_modes(doc: &StudyDoc) -> Vec<ModeGroup> {
    let br = &doc.bridge;
    if let Some(mf) = &br.modes_file {
        let modes = mf
            .modes
            .iter()
            .enumerate()
            .map(|(i, m)| (i as u32 + 1, m.frequency_hz, m.damping_ratio))
            .collect();
        return vec![(None, modes)];
    }
    let n = br.modes_per_span.unwrap_or(1).min(MAX_MODES_PER_SPAN);
    if br.continuous {
        let spans: Vec<_> = br.spans.iter().map(Span::properties).collect();
        let beam = model::Bridge::continuous(&spans, n as usize * spans.len());
        let modes = beam
            .modes
            .iter()
            .map(|m| {
                let xi = m.damping / (2.0 * m.omega * m.mass);
                (m.n as u32, m.omega / (2.0 * PI), xi)
            })
            .collect();
        return vec![(None, modes)];
    }
    br.spans
        .iter()
        .enumerate()
        .map(|(s, span)| {
            let xi = span.damping_ratio.unwrap_or(0.0);
            let modes = (1..=n)
                .map(|k| (k, natural_frequency_hz(span, k), xi))
                .collect();
            (Some(s), modes)
        })
        .collect()
}

/// `f_{n} = (nπ/l)²·sqrt(EI/m)/(2π)`, Hz, of a simply supported span (NaN
/// when its properties are missing).
pub(super) fn natural_frequency_hz(span: &Span, n: u32) -> f64 {
    let k = f64::from(n) * PI / span.length;
    let (ei, m) = (
        span.ei.unwrap_or(f64::NAN),
        span.mass_per_length.unwrap_or(f64::NAN),
    );
    k * k * (ei / m).sqrt() / (2.0 * PI)
}

/// Grid spacing at frequency `f_hz` (the local spacing for a log grid).
pub(super) fn grid_spacing_hz(doc: &StudyDoc, f_hz: f64) -> f64 {
    let f = doc.frequency();
    let intervals = f64::from(f.points.max(2) - 1);
    match f.spacing {
        Spacing::Linear => (f.max_hz - f.min_hz) / intervals,
        Spacing::Log => f_hz * ((f.max_hz / f.min_hz).powf(1.0 / intervals) - 1.0),
    }
}

/// Describes the modes `(n, f, ξ)` of a group whose half-power bandwidth
/// `2ξf` is narrower than the grid spacing, naming the narrowest.
fn coarse_grid_text(doc: &StudyDoc, in_band: &[(u32, f64, f64)], whose: &str) -> Option<String> {
    let coarse: Vec<(u32, f64, f64, f64)> = in_band
        .iter()
        .map(|&(n, fr, xi)| (n, fr, 2.0 * xi * fr, grid_spacing_hz(doc, fr)))
        .filter(|&(_, _, bw, dx)| dx > bw)
        .collect();
    let &(n, fr, bw, dx) = coarse.first()?;
    let others = match coarse.len() {
        1 => String::new(),
        2 => format!(" (and 1 more mode of {whose})"),
        k => format!(" (and {} more modes of {whose})", k - 1),
    };
    Some(format!(
        "mode {n} at {} Hz has a half-power bandwidth 2·ξ·f = {} Hz, narrower than the grid \
         spacing {} Hz there{others}; raise frequency.points or narrow the band",
        num(round_sig(fr)),
        num(round_sig(bw)),
        num(round_sig(dx))
    ))
}

/// Merges identical per-span texts: `[(0, t), (1, t)]` → `[("spans 1, 2", t)]`;
/// a text of the whole bridge (`None`) is labelled "the bridge".
fn group_identical(items: Vec<(Option<usize>, String)>) -> Vec<(String, String)> {
    let mut groups: Vec<(Vec<usize>, String)> = Vec::new();
    let mut whole = Vec::new();
    for (span, text) in items {
        let Some(span) = span else {
            whole.push(("the bridge".to_owned(), text));
            continue;
        };
        match groups.iter_mut().find(|(_, t)| *t == text) {
            Some((spans, _)) => spans.push(span),
            None => groups.push((vec![span], text)),
        }
    }
    groups
        .into_iter()
        .map(|(spans, text)| {
            let names: Vec<String> = spans.iter().map(|s| (s + 1).to_string()).collect();
            let label = if names.len() == 1 { "span" } else { "spans" };
            (format!("{label} {}", names.join(", ")), text)
        })
        .chain(whole)
        .collect()
}
