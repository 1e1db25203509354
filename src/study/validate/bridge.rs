//! The bridge block: spans, the number of analytic modes, or a modes file
//! whose entries match its columns. Whether the file's shapes fit the spans
//! needs the built bridge and is checked in `case::check`.

use super::super::format::{ModesFile, StudyDoc};
use super::super::keypath::path;
use super::super::modes_file;
use super::super::number::format_number as num;
use super::checker::Checker;

/// Highest accepted `bridge.modes_per_span`.
pub const MAX_MODES_PER_SPAN: u32 = 50;

impl Checker {
    pub(super) fn bridge(&mut self, doc: &StudyDoc) {
        let br = &doc.bridge;
        let spans = &br.spans;
        if spans.is_empty() {
            self.fail(path("bridge.spans"), "the bridge needs at least one span");
        }
        let tabulated = br.modes_file.is_some();
        for (i, span) in spans.iter().enumerate() {
            let at = |k: &str| path("bridge.spans").index(i).key(k);
            self.positive(at("length"), span.length, "span length (m)");
            let props = [
                ("EI", span.ei, "flexural rigidity EI (N·m²)"),
                (
                    "mass_per_length",
                    span.mass_per_length,
                    "mass per length (kg/m)",
                ),
                ("damping_ratio", span.damping_ratio, "damping ratio"),
            ];
            for (key, value, what) in props {
                match (value, tabulated) {
                    (Some(_), true) => self.fail(
                        at(key),
                        format!(
                            "`{key}` is not used when bridge.modes_file gives the modes (the \
                             spans then only place the supports); remove it"
                        ),
                    ),
                    (None, false) => self.fail(
                        path("bridge.spans").index(i),
                        format!("span {} needs `{key}`: the {what}", i + 1),
                    ),
                    (Some(v), false) if key == "damping_ratio" => {
                        if !(v.is_finite() && (0.0..1.0).contains(&v)) {
                            self.fail(
                                at(key),
                                format!("damping ratio must be in [0, 1), got {}", num(v)),
                            );
                        }
                    }
                    (Some(v), false) => self.positive(at(key), v, what),
                    (None, true) => {}
                }
            }
        }
        match (br.modes_per_span, &br.modes_file) {
            (Some(_), Some(_)) => self.fail(
                path("bridge.modes_per_span"),
                "modes_per_span is not used when bridge.modes_file gives the modes; remove it",
            ),
            (None, None) => self.fail(
                path("bridge"),
                "the bridge needs `modes_per_span` (or a `modes_file` of tabulated modes)",
            ),
            (Some(n), None) if !(1..=MAX_MODES_PER_SPAN).contains(&n) => self.fail(
                path("bridge.modes_per_span"),
                format!("modes_per_span must be from 1 to {MAX_MODES_PER_SPAN}, got {n}"),
            ),
            _ => {}
        }
        if let Some(mf) = &br.modes_file {
            if br.continuous {
                self.fail(
                    path("bridge.continuous"),
                    "`continuous` chooses analytic modes; it cannot go with a modes_file",
                );
            }
            self.modes_file(mf);
        }
    }

    fn modes_file(&mut self, mf: &ModesFile) {
        for (i, m) in mf.modes.iter().enumerate() {
            let at = |k: &str| path("bridge.modes_file.modes").index(i).key(k);
            self.positive(at("frequency_hz"), m.frequency_hz, "frequency (Hz)");
            self.positive(at("modal_mass"), m.modal_mass, "modal mass (kg)");
            let xi = m.damping_ratio;
            if !(xi.is_finite() && (0.0..1.0).contains(&xi)) {
                self.fail(
                    at("damping_ratio"),
                    format!("damping ratio must be in [0, 1), got {}", num(xi)),
                );
            }
        }
        if mf.modes.is_empty() {
            self.fail(path("bridge.modes_file.modes"), "give at least one mode");
        }
        let Some(table) = modes_file::loaded(mf) else {
            return;
        };
        if table.columns.len() != mf.modes.len() {
            self.fail(
                path("bridge.modes_file.file"),
                format!(
                    "{} has {} mode columns but bridge.modes_file.modes lists {} modes; give one \
                     entry per column",
                    mf.file,
                    table.columns.len(),
                    mf.modes.len()
                ),
            );
        }
    }
}
