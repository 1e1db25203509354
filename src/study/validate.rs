//! Physics validation of a parsed study: the rules a type cannot express.
//!
//! Every rule runs and every failure is collected, so a user fixes the file
//! in one round instead of one error per run. Each finding carries the key
//! path it is about; `load`/`expand` turn paths into line numbers.

use std::f64::consts::PI;

use super::format::{
    MAX_MC_PATHS, ModesFile, RigidBody, Spacing, Span, Spectrum, SpringDamper, StudyDoc,
    TrackClass, Vehicle,
};
use super::keypath::KeyPath;
use super::modes_file;
use super::number::format_number as num;

mod deterministic;

/// Highest accepted `bridge.modes_per_span`.
pub const MAX_MODES_PER_SPAN: u32 = 50;
/// Highest accepted `solver.order`.
pub const MAX_ORDER: u32 = 10;
/// Frequency points above which a study is refused as a typo (memory and
/// run time grow linearly; 10⁵ points is already far past convergence).
pub const MAX_POINTS: u32 = 100_000;
/// Output time steps above which a study is refused (each output stores
/// every step).
pub const MAX_TIME_STEPS: f64 = 1e6;
/// Monte Carlo samples and components above which a study is refused.
pub const MAX_SAMPLES: u32 = 10_000_000;
pub const MAX_COMPONENTS: u32 = 1_000_000;
/// Faster than any train (540 km/h): warned, not refused.
pub const FAST_SPEED: f64 = 150.0;

/// A rule a study breaks.
#[derive(Debug, Clone, PartialEq)]
pub struct Finding {
    /// The key the finding is about.
    pub key: KeyPath,
    /// What is wrong and what would be valid.
    pub message: String,
}

/// Result of [`check`]: errors and warnings.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Report {
    /// Rules broken; the study must not run.
    pub problems: Vec<Finding>,
    /// Things that are allowed but probably not intended.
    pub warnings: Vec<String>,
}

/// Checks every physics rule of the study format on one document.
pub fn check(doc: &StudyDoc) -> Report {
    let mut c = Checker::default();
    c.name(doc);
    c.bridge(doc);
    if let Some(mf) = &doc.moving_forces {
        c.moving_forces(doc, mf);
    } else {
        c.vehicle(doc);
    }
    c.scalars(doc);
    c.analysis_blocks(doc);
    if doc.track.as_ref().is_some_and(|t| t.profile.is_some()) {
        c.profile(doc);
    } else if doc.track.as_ref().is_some_and(|t| t.spectrum.is_some()) {
        c.track(doc);
    }
    c.frequency_and_time(doc);
    if let Some(s) = &doc.solver {
        c.solver(s);
    }
    c.outputs(doc);
    c.epsd(doc);
    c.monte_carlo(doc);
    c.checks(doc);
    c.resolution_warnings(doc);
    c.report
}

#[derive(Default)]
struct Checker {
    report: Report,
}

/// The spectrum's name as written in study files.
pub fn spectrum_name(s: Spectrum) -> &'static str {
    match s {
        Spectrum::Fra => "fra",
        Spectrum::GermanLow => "german_low",
        Spectrum::GermanHigh => "german_high",
        Spectrum::Sncf => "sncf",
        Spectrum::Iso8608 => "iso8608",
        Spectrum::Table => "table",
    }
}

fn path(text: &str) -> KeyPath {
    // Paths here are literals written in this file; a bad one is a bug, so
    // fall back to the root rather than panic on user input paths.
    KeyPath::parse(text).unwrap_or_default()
}

impl Checker {
    fn fail(&mut self, key: KeyPath, message: impl Into<String>) {
        self.report.problems.push(Finding {
            key,
            message: message.into(),
        });
    }

    fn warn(&mut self, message: impl Into<String>) {
        self.report.warnings.push(message.into());
    }

    /// `value` must be finite and > 0.
    fn positive(&mut self, key: KeyPath, value: f64, what: &str) {
        if !(value.is_finite() && value > 0.0) {
            self.fail(
                key,
                format!("{what} must be a finite number > 0, got {}", num(value)),
            );
        }
    }

    /// `value` must be finite and ≥ 0.
    fn non_negative(&mut self, key: KeyPath, value: f64, what: &str) {
        if !(value.is_finite() && value >= 0.0) {
            self.fail(
                key,
                format!("{what} must be a finite number ≥ 0, got {}", num(value)),
            );
        }
    }

    fn name(&mut self, doc: &StudyDoc) {
        let ok = !doc.name.is_empty()
            && doc
                .name
                .bytes()
                .all(|b| b.is_ascii_lowercase() || b.is_ascii_digit() || b == b'_' || b == b'-');
        if !ok {
            self.fail(
                path("name"),
                format!(
                    "study name `{}` must match [a-z0-9_-]+ (it names the output folder)",
                    doc.name
                ),
            );
        }
    }

    fn bridge(&mut self, doc: &StudyDoc) {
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
            self.modes_file(doc, mf);
        }
    }

    fn modes_file(&mut self, doc: &StudyDoc, mf: &ModesFile) {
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
        let Some(table) = mf
            .resolved
            .as_ref()
            .and_then(|r| modes_file::cached(&r.sha256))
        else {
            return;
        };
        let key = path("bridge.modes_file.file");
        if table.columns.len() != mf.modes.len() {
            self.fail(
                key.clone(),
                format!(
                    "{} has {} mode columns but bridge.modes_file.modes lists {} modes; give one \
                     entry per column",
                    mf.file,
                    table.columns.len(),
                    mf.modes.len()
                ),
            );
            return;
        }
        let mut supports = vec![0.0];
        for s in &doc.bridge.spans {
            supports.push(supports[supports.len() - 1] + s.length);
        }
        if let Err(why) = crate::model::bridge::TabulatedShapes::new(
            table.x.clone(),
            table.columns.clone(),
            &supports,
        ) {
            self.fail(key, format!("{}: {why}", mf.file));
        }
    }

    fn vehicle(&mut self, doc: &StudyDoc) {
        if let Some(v) = &doc.vehicle {
            self.four_axle(&path("vehicle"), v);
        }
        for (i, e) in doc.train.iter().flatten().enumerate() {
            let at = path("train").index(i);
            if let Some(v) = &e.vehicle {
                self.four_axle(&at.key("vehicle"), v);
            }
            if let Some(c) = &e.contact {
                self.spring_damper(&at.key("contact"), c);
            }
            if let Some(w) = &e.two_axle {
                let at = at.key("two_axle");
                self.rigid_body(&at.key("body"), &w.body);
                self.positive(at.key("wheelset").key("mass"), w.wheelset.mass, "mass (kg)");
                self.spring_damper(&at.key("suspension"), &w.suspension);
                self.spring_damper(&at.key("contact"), &w.contact);
                self.positive(
                    at.key("half_wheelbase"),
                    w.half_wheelbase,
                    "half wheelbase (m)",
                );
            }
            if let Some(w) = &e.articulated {
                let at = at.key("articulated");
                if !(1..=30).contains(&w.bodies) {
                    self.fail(
                        at.key("bodies"),
                        format!("bodies must be from 1 to 30, got {}", w.bodies),
                    );
                }
                self.rigid_body(&at.key("body"), &w.body);
                self.rigid_body(&at.key("bogie"), &w.bogie);
                self.positive(at.key("wheelset").key("mass"), w.wheelset.mass, "mass (kg)");
                for (key, sd) in [
                    ("primary", &w.primary),
                    ("secondary", &w.secondary),
                    ("contact", &w.contact),
                ] {
                    self.spring_damper(&at.key(key), sd);
                }
                self.axle_spacing(&at, w.half_bogie_distance, w.half_axle_distance);
            }
        }
        // Structure (one of vehicle/train, presets, gaps) once the numbers
        // are sane: the model builder is the one authority on it.
        if self.report.problems.is_empty()
            && let Err(e) = crate::case::vehicle(doc)
        {
            self.fail(path(&e.key), e.message);
        }
    }

    fn spring_damper(&mut self, at: &KeyPath, sd: &SpringDamper) {
        self.positive(at.key("stiffness"), sd.stiffness, "stiffness (N/m)");
        self.non_negative(at.key("damping"), sd.damping, "damping (N·s/m)");
    }

    fn rigid_body(&mut self, at: &KeyPath, body: &RigidBody) {
        self.positive(at.key("mass"), body.mass, "mass (kg)");
        self.positive(
            at.key("pitch_inertia"),
            body.pitch_inertia,
            "pitch inertia (kg·m²)",
        );
    }

    fn four_axle(&mut self, at: &KeyPath, v: &Vehicle) {
        for (key, body) in [("body", &v.body), ("bogie", &v.bogie)] {
            self.rigid_body(&at.key(key), body);
        }
        self.positive(at.key("wheelset").key("mass"), v.wheelset.mass, "mass (kg)");
        for (key, sd) in [
            ("primary", &v.primary),
            ("secondary", &v.secondary),
            ("contact", &v.contact),
        ] {
            self.spring_damper(&at.key(key), sd);
        }
        self.axle_spacing(at, v.half_bogie_distance, v.half_axle_distance);
    }

    /// `a`, `b` positive and `b < a`.
    fn axle_spacing(&mut self, at: &KeyPath, a: f64, b: f64) {
        self.positive(
            at.key("half_bogie_distance"),
            a,
            "half bogie distance a (m)",
        );
        self.positive(at.key("half_axle_distance"), b, "half axle distance b (m)");
        if a.is_finite() && b.is_finite() && a > 0.0 && b > 0.0 && b >= a {
            self.fail(
                at.key("half_axle_distance"),
                format!(
                    "half_axle_distance b = {} m must be less than half_bogie_distance a = {} m \
                     (otherwise the wheelsets of the two bogies overlap)",
                    num(b),
                    num(a)
                ),
            );
        }
    }

    fn scalars(&mut self, doc: &StudyDoc) {
        self.positive(path("speed"), doc.speed, "speed (m/s)");
        if doc.speed.is_finite() && doc.speed > FAST_SPEED {
            self.warn(format!(
                "speed = {} m/s ({} km/h) is faster than any train; is it in m/s?",
                num(doc.speed),
                num((doc.speed * 3.6).round())
            ));
        }
        self.positive(path("gravity"), doc.gravity, "gravity (m/s²)");
        self.positive(path("bounds_sigma"), doc.bounds_sigma, "bounds_sigma");
    }

    fn track(&mut self, doc: &StudyDoc) {
        let t = doc.track();
        let Some(spectrum) = t.spectrum else { return };
        let class_key = path("track.class");
        if t.run_in.is_some() {
            self.fail(
                path("track.run_in"),
                "`run_in` belongs to a measured `profile`; a spectrum's Monte Carlo run-in is \
                 `monte_carlo.run_in`",
            );
        }
        let wants = match spectrum {
            Spectrum::Fra => Some("a number from 1 to 6"),
            Spectrum::Iso8608 => Some("one of A, B, C, D, E, F, G, H"),
            Spectrum::Sncf => Some("`good` or `poor`"),
            Spectrum::GermanLow | Spectrum::GermanHigh | Spectrum::Table => None,
        };
        let family = spectrum_name(spectrum);
        match (&t.class, wants) {
            (None, Some(w)) => self.fail(
                class_key,
                format!("the {family} spectrum needs `class`: {w}"),
            ),
            (Some(c), None) => self.fail(
                class_key,
                format!("the {family} spectrum has no classes; remove `class: {c}`"),
            ),
            (Some(c), Some(w)) => {
                let ok = match (spectrum, c) {
                    (Spectrum::Fra, TrackClass::Number(n)) => (1..=6).contains(n),
                    (Spectrum::Iso8608, TrackClass::Name(n)) => {
                        n.len() == 1 && "ABCDEFGH".contains(n.as_str())
                    }
                    (Spectrum::Sncf, TrackClass::Name(n)) => n == "good" || n == "poor",
                    _ => false,
                };
                if !ok {
                    let msg = match (spectrum, c) {
                        (Spectrum::Fra, TrackClass::Number(n)) => {
                            format!("track class must be from 1 to 6, got {n}")
                        }
                        _ => format!("the {family} spectrum's class must be {w}, got `{c}`"),
                    };
                    self.fail(class_key, msg);
                }
            }
            (None, None) => {}
        }
        match (spectrum, &t.file) {
            (Spectrum::Table, None) => self.fail(
                path("track.file"),
                "the table spectrum needs `file`: a CSV path relative to the study file, \
                 with the columns omega_rad_per_m and psd_m2_per_rad_per_m",
            ),
            (Spectrum::Table, Some(f)) if f.trim().is_empty() => {
                self.fail(path("track.file"), "`file` is empty; give a CSV path")
            }
            (Spectrum::Table, Some(_)) | (_, None) => {}
            (_, Some(_)) => self.fail(
                path("track.file"),
                format!("`file` is read by the table spectrum only; remove it for {family}"),
            ),
        }
        let k = t.safety_factor;
        if !(k.is_finite() && k > 0.0 && k <= 1.0) {
            self.fail(
                path("track.safety_factor"),
                format!("safety_factor must be in (0, 1], got {}", num(k)),
            );
        } else if k < 0.25 {
            self.warn(format!(
                "track.safety_factor = {} is below the usual range 0.25–1.0",
                num(k)
            ));
        }
    }

    fn frequency_and_time(&mut self, doc: &StudyDoc) {
        if let Some(f) = &doc.frequency {
            self.frequency(f);
        }
        self.time(doc);
    }

    fn frequency(&mut self, f: &super::format::Frequency) {
        self.positive(path("frequency.min_hz"), f.min_hz, "min_hz (Hz)");
        self.positive(path("frequency.max_hz"), f.max_hz, "max_hz (Hz)");
        if f.min_hz.is_finite() && f.max_hz.is_finite() && f.min_hz >= f.max_hz {
            self.fail(
                path("frequency.max_hz"),
                format!(
                    "the band needs min_hz < max_hz, got min_hz = {} Hz and max_hz = {} Hz",
                    num(f.min_hz),
                    num(f.max_hz)
                ),
            );
        }
        if f.points < 2 {
            self.fail(
                path("frequency.points"),
                format!("points must be ≥ 2, got {}", f.points),
            );
        }
        if f.points > MAX_POINTS {
            self.fail(
                path("frequency.points"),
                format!(
                    "points = {} is more than the limit of {MAX_POINTS}; σ converges long before \
                     (try 1000–4000, or `spacing: log`)",
                    f.points
                ),
            );
        }
    }

    fn time(&mut self, doc: &StudyDoc) {
        let t = &doc.time;
        self.positive(path("time.end"), t.end, "time.end (s)");
        self.positive(path("time.step"), t.step, "time.step (s)");
        if !(t.end.is_finite() && t.step.is_finite() && t.end > 0.0 && t.step > 0.0) {
            return;
        }
        if t.step >= t.end {
            self.fail(
                path("time.step"),
                format!(
                    "time.step = {} s must be less than time.end = {} s",
                    num(t.step),
                    num(t.end)
                ),
            );
        }
        let nyquist = 1.0 / (2.0 * t.step);
        if let Some(f) = &doc.frequency
            && f.max_hz.is_finite()
            && f.max_hz >= nyquist
        {
            self.fail(
                path("frequency.max_hz"),
                format!(
                    "max_hz = {} Hz is not below the Nyquist frequency 1/(2·time.step) = {} Hz of \
                     time.step = {} s; lower max_hz or make time.step smaller than \
                     1/(2·max_hz) = {} s",
                    num(f.max_hz),
                    num(nyquist),
                    num(t.step),
                    num(round_sig(1.0 / (2.0 * f.max_hz)))
                ),
            );
        }
        let steps = t.end / t.step;
        if steps > MAX_TIME_STEPS {
            self.fail(
                path("time.step"),
                format!(
                    "time.end / time.step = {} output steps is more than the limit of {}; \
                     use a longer time.step or a shorter window",
                    num(steps.round()),
                    num(MAX_TIME_STEPS)
                ),
            );
        }
        if (steps - steps.round()).abs() > 1e-6 * steps.max(1.0) {
            self.warn(format!(
                "time.end = {} s is not a whole number of time.step = {} s ({} steps); \
                 the last output time will be below time.end",
                num(t.end),
                num(t.step),
                num(steps)
            ));
        }
    }

    fn solver(&mut self, s: &super::format::Solver) {
        if s.order > MAX_ORDER {
            self.fail(
                path("solver.order"),
                format!("order must be from 0 to {MAX_ORDER}, got {}", s.order),
            );
        }
        if s.substeps == Some(0) {
            self.fail(
                path("solver.substeps"),
                "substeps must be a whole number ≥ 1 (or left out for automatic)",
            );
        }
    }

    fn outputs(&mut self, doc: &StudyDoc) {
        if doc.outputs.is_empty() {
            self.fail(path("outputs"), "the study needs at least one output");
        }
        let spans = doc.bridge.spans.len();
        let vehicle = crate::case::vehicle(doc).ok().map(|(v, _)| v);
        for (i, out) in doc.outputs.iter().enumerate() {
            let at = path("outputs").index(i);
            self.output_name(&at, &out.name, doc, i);
            if let Err(why) = out.target() {
                self.fail(at.clone(), why);
            }
            if let Some(p) = &out.bridge_point {
                if p.span == 0 || p.span as usize > spans {
                    self.fail(
                        at.key("bridge_point").key("span"),
                        format!(
                            "output `{}`: span {} does not exist; spans are numbered 1 to {spans}",
                            out.name, p.span
                        ),
                    );
                }
                if !(p.position.is_finite() && (0.0..=1.0).contains(&p.position)) {
                    self.fail(
                        at.key("bridge_point").key("position"),
                        format!(
                            "output `{}`: position is a fraction of the span length and must be in \
                             [0, 1], got {}",
                            out.name,
                            num(p.position)
                        ),
                    );
                }
            }
            let Some(vehicle) = &vehicle else { continue };
            let wheelsets = vehicle.wheelsets.len();
            if let Some(w) = out.contact_force
                && !(1..=wheelsets).contains(&(w as usize))
            {
                self.fail(
                    at.key("contact_force"),
                    format!(
                        "output `{}`: wheelset {w} does not exist; wheelsets are numbered 1 \
                         (leading) to {wheelsets}",
                        out.name
                    ),
                );
            }
            if let Some(dof) = &out.dof
                && vehicle.dof_index(dof).is_none()
            {
                self.fail(
                    at.key("dof"),
                    format!(
                        "output `{}`: unknown dof `{dof}`; this {} has: {}",
                        out.name,
                        if doc.train.is_some() {
                            "train"
                        } else {
                            "vehicle"
                        },
                        dof_summary(vehicle)
                    ),
                );
            }
        }
    }

    fn output_name(&mut self, at: &KeyPath, name: &str, doc: &StudyDoc, i: usize) {
        let ok = !name.is_empty()
            && name
                .bytes()
                .all(|b| b.is_ascii_lowercase() || b.is_ascii_digit() || b == b'_');
        if !ok {
            self.fail(
                at.key("name"),
                format!("output name `{name}` must match [a-z0-9_]+"),
            );
        }
        if let Some(first) = doc.outputs[..i].iter().position(|o| o.name == name) {
            self.fail(
                at.key("name"),
                format!(
                    "output name `{name}` is already used by outputs[{first}]; names must be unique"
                ),
            );
        }
    }

    fn epsd(&mut self, doc: &StudyDoc) {
        let Some(every) = doc.epsd.as_ref().and_then(|e| e.every) else {
            return;
        };
        let key = path("epsd.every");
        if !(every.is_finite() && every > 0.0) {
            self.fail(
                key,
                format!(
                    "epsd.every must be a finite number > 0 s, got {}",
                    num(every)
                ),
            );
        } else if doc.time.step.is_finite() && every < doc.time.step {
            self.fail(
                key,
                format!(
                    "epsd.every = {} s is finer than time.step = {} s; use a value ≥ time.step",
                    num(every),
                    num(doc.time.step)
                ),
            );
        }
    }

    fn monte_carlo(&mut self, doc: &StudyDoc) {
        let Some(mc) = &doc.monte_carlo else {
            return;
        };
        if mc.samples < 2 {
            self.fail(
                path("monte_carlo.samples"),
                format!(
                    "samples must be ≥ 2 (a standard deviation needs two), got {}",
                    mc.samples
                ),
            );
        }
        if mc.samples > MAX_SAMPLES {
            self.fail(
                path("monte_carlo.samples"),
                format!(
                    "samples = {} is more than the limit of {MAX_SAMPLES}",
                    mc.samples
                ),
            );
        }
        if mc.components > MAX_COMPONENTS {
            self.fail(
                path("monte_carlo.components"),
                format!(
                    "components = {} is more than the limit of {MAX_COMPONENTS}",
                    mc.components
                ),
            );
        }
        self.non_negative(path("monte_carlo.run_in"), mc.run_in, "run_in (s)");
        if mc.paths > MAX_MC_PATHS {
            self.fail(
                path("monte_carlo.paths"),
                format!(
                    "paths (sample histories kept for plots) must be at most {MAX_MC_PATHS}, got {}",
                    mc.paths
                ),
            );
        }
        if mc.components < 1 {
            self.fail(
                path("monte_carlo.components"),
                "components must be ≥ 1, got 0",
            );
        }
    }

    /// Warns when the frequency grid cannot resolve a bridge resonance in the band.
    fn resolution_warnings(&mut self, doc: &StudyDoc) {
        let Some(f) = &doc.frequency else { return };
        let band_ok =
            f.min_hz.is_finite() && f.max_hz.is_finite() && 0.0 < f.min_hz && f.min_hz < f.max_hz;
        if !band_ok
            || f.points < 2
            || doc.bridge.spans.is_empty()
            || !self.report.problems.is_empty()
        {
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
            self.warn(format!("frequency grid too coarse for {spans}: {text}"));
        }
        if !any_in_band {
            let firsts: Vec<String> = groups
                .iter()
                .filter_map(|(_, m)| m.first())
                .map(|&(_, fr, _)| format!("{} Hz", num(round_sig(fr))))
                .collect();
            self.warn(format!(
                "no bridge mode lies inside the band {}–{} Hz (first modes: {}); the bridge \
                 response will miss its resonances",
                num(f.min_hz),
                num(f.max_hz),
                firsts.join(", ")
            ));
        }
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
        let beam = crate::model::Bridge::continuous(&spans, n as usize * spans.len());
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

/// The DOF names of a vehicle for an error message (the first 24 of a long train).
fn dof_summary(v: &crate::model::Vehicle) -> String {
    const SHOWN: usize = 24;
    let names: Vec<&str> = v.dofs.iter().map(|d| d.name.as_str()).collect();
    if names.len() <= SHOWN {
        return names.join(", ");
    }
    format!(
        "{}, … ({} in all, up to {})",
        names[..SHOWN].join(", "),
        names.len(),
        names[names.len() - 1]
    )
}

/// `f_{n} = (nπ/l)²·sqrt(EI/m)/(2π)`, Hz, of a simply supported span (NaN
/// when its properties are missing).
pub fn natural_frequency_hz(span: &Span, n: u32) -> f64 {
    let k = f64::from(n) * PI / span.length;
    let (ei, m) = (
        span.ei.unwrap_or(f64::NAN),
        span.mass_per_length.unwrap_or(f64::NAN),
    );
    k * k * (ei / m).sqrt() / (2.0 * PI)
}

/// Grid spacing at frequency `f_hz` (the local spacing for a log grid).
pub fn grid_spacing_hz(doc: &StudyDoc, f_hz: f64) -> f64 {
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

/// Rounds to 4 significant digits for messages.
fn round_sig(x: f64) -> f64 {
    if x == 0.0 || !x.is_finite() {
        return x;
    }
    let scale = 10f64.powi(3 - x.abs().log10().floor() as i32);
    (x * scale).round() / scale
}

/// The outputs a check may use, by kind.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CheckedKind {
    /// `bridge_point` with `quantity: acceleration`.
    DeckAcceleration,
    /// `dof: body.bounce` with `quantity: acceleration`.
    BodyAcceleration,
    /// `contact_force`.
    ContactForce,
}

impl CheckedKind {
    /// Whether `out` is an output this check can use.
    pub fn accepts(self, out: &super::format::Output) -> bool {
        use super::format::{OutputTarget, Quantity};
        let target = out.target();
        if let (CheckedKind::BodyAcceleration, Ok(OutputTarget::Dof { dof, quantity })) =
            (self, &target)
        {
            return *quantity == Quantity::Acceleration && is_body_bounce(dof);
        }
        matches!(
            (self, target),
            (
                CheckedKind::DeckAcceleration,
                Ok(OutputTarget::BridgePoint {
                    quantity: Quantity::Acceleration,
                    ..
                })
            ) | (
                CheckedKind::ContactForce,
                Ok(OutputTarget::ContactForce { .. })
            )
        )
    }

    fn describe(self) -> &'static str {
        match self {
            CheckedKind::DeckAcceleration => {
                "a `bridge_point` output with `quantity: acceleration`"
            }
            CheckedKind::BodyAcceleration => {
                "a car-body bounce output (`dof: body.bounce`, in a train `vehicleK.body.bounce`) \
                 with `quantity: acceleration`"
            }
            CheckedKind::ContactForce => "a `contact_force` output",
        }
    }
}

/// A car body's bounce: `body.bounce`, `bodyN.bounce` (articulated), with
/// or without a train's `vehicleK.` prefix.
fn is_body_bounce(dof: &str) -> bool {
    let local = match dof.strip_prefix("vehicle") {
        Some(rest) => rest
            .split_once('.')
            .filter(|(k, _)| !k.is_empty() && k.bytes().all(|b| b.is_ascii_digit()))
            .map_or(dof, |(_, name)| name),
        None => dof,
    };
    local
        .strip_prefix("body")
        .and_then(|r| r.strip_suffix(".bounce"))
        .is_some_and(|n| n.bytes().all(|b| b.is_ascii_digit()))
}

/// The outputs a check uses: the names it lists, else every output of its
/// kind. `Err` says why (for [`check`], which reports it at the key).
pub fn checked_outputs(
    doc: &StudyDoc,
    listed: Option<&[String]>,
    kind: CheckedKind,
) -> Result<Vec<usize>, Vec<(Option<usize>, String)>> {
    let Some(names) = listed else {
        let all: Vec<usize> = (0..doc.outputs.len())
            .filter(|&i| kind.accepts(&doc.outputs[i]))
            .collect();
        if all.is_empty() {
            return Err(vec![(
                None,
                format!(
                    "this check needs {}, and the study has none; add one to `outputs` (or remove the check)",
                    kind.describe()
                ),
            )]);
        }
        return Ok(all);
    };
    if names.is_empty() {
        return Err(vec![(
            None,
            "`outputs` is empty; list output names or leave the key out to check every output of the right kind".into(),
        )]);
    }
    let mut found = Vec::new();
    let mut errors = Vec::new();
    for (k, name) in names.iter().enumerate() {
        match doc.outputs.iter().position(|o| &o.name == name) {
            None => {
                let known: Vec<String> = doc
                    .outputs
                    .iter()
                    .map(|o| format!("`{}`", o.name))
                    .collect();
                errors.push((
                    Some(k),
                    format!(
                        "no output is named `{name}`; the study's outputs are {}",
                        known.join(", ")
                    ),
                ));
            }
            Some(i) if !kind.accepts(&doc.outputs[i]) => errors.push((
                Some(k),
                format!(
                    "output `{name}` cannot be used here: this check needs {}",
                    kind.describe()
                ),
            )),
            Some(i) => found.push(i),
        }
    }
    if errors.is_empty() {
        Ok(found)
    } else {
        Err(errors)
    }
}

impl Checker {
    fn checks(&mut self, doc: &StudyDoc) {
        let Some(ch) = &doc.checks else {
            return;
        };
        let mut one =
            |name: &str, listed: Option<&Vec<String>>, kind: CheckedKind, limit: Option<f64>| {
                let at = path("checks").key(name);
                if let Err(errs) = checked_outputs(doc, listed.map(|v| v.as_slice()), kind) {
                    for (k, msg) in errs {
                        let key = match k {
                            Some(k) => at.key("outputs").index(k),
                            None if listed.is_some() => at.key("outputs"),
                            None => at.clone(),
                        };
                        self.fail(key, msg);
                    }
                }
                if let Some(l) = limit
                    && !(l.is_finite() && l > 0.0)
                {
                    self.fail(
                        at.key("limit"),
                        format!(
                            "the limit (m/s²) must be a finite number > 0, got {}",
                            num(l)
                        ),
                    );
                }
            };
        if let Some(c) = &ch.deck_acceleration {
            one(
                "deck_acceleration",
                c.outputs.as_ref(),
                CheckedKind::DeckAcceleration,
                c.limit,
            );
        }
        if let Some(c) = &ch.body_acceleration {
            one(
                "body_acceleration",
                c.outputs.as_ref(),
                CheckedKind::BodyAcceleration,
                c.limit,
            );
        }
        if let Some(c) = &ch.wheel_unloading {
            one(
                "wheel_unloading",
                c.outputs.as_ref(),
                CheckedKind::ContactForce,
                None,
            );
            if !(c.limit.is_finite() && c.limit > 0.0 && c.limit <= 1.0) {
                self.fail(
                    path("checks.wheel_unloading.limit"),
                    format!(
                        "the unloading limit is a ratio ΔF/P and must be in (0, 1], got {}",
                        num(c.limit)
                    ),
                );
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::format::{BridgePoint, Epsd, MonteCarlo, Output};
    use super::super::tests_support::tiny_doc;
    use super::*;

    fn keys(report: &Report) -> Vec<String> {
        report.problems.iter().map(|f| f.key.to_string()).collect()
    }

    fn has(report: &Report, key: &str, fragment: &str) -> bool {
        report
            .problems
            .iter()
            .any(|f| f.key.to_string() == key && f.message.contains(fragment))
    }

    #[test]
    fn the_tiny_study_is_valid_and_quiet() {
        let report = check(&tiny_doc());
        assert_eq!(report, Report::default());
    }

    #[test]
    fn all_problems_are_collected_not_only_the_first() {
        let mut doc = tiny_doc();
        doc.vehicle.as_mut().unwrap().body.mass = -1.0;
        doc.bridge.spans[0].ei = Some(0.0);
        doc.speed = f64::NAN;
        doc.time.step = f64::INFINITY;
        doc.vehicle.as_mut().unwrap().primary.damping = -3.0;
        let report = check(&doc);
        assert_eq!(
            keys(&report),
            [
                "bridge.spans[0].EI",
                "vehicle.body.mass",
                "vehicle.primary.damping",
                "speed",
                "time.step"
            ]
        );
        assert!(has(&report, "speed", "got NaN"));
        assert!(has(&report, "time.step", "got inf"));
    }

    #[test]
    fn positive_rules_cover_every_physical_constant() {
        let mut doc = tiny_doc();
        doc.vehicle.as_mut().unwrap().body.pitch_inertia = 0.0;
        doc.vehicle.as_mut().unwrap().bogie.mass = 0.0;
        doc.vehicle.as_mut().unwrap().bogie.pitch_inertia = -1.0;
        doc.vehicle.as_mut().unwrap().wheelset.mass = 0.0;
        doc.vehicle.as_mut().unwrap().secondary.stiffness = 0.0;
        doc.vehicle.as_mut().unwrap().contact.stiffness = f64::INFINITY;
        doc.bridge.spans[0].length = 0.0;
        doc.bridge.spans[0].mass_per_length = Some(-2.0);
        doc.gravity = 0.0;
        doc.bounds_sigma = 0.0;
        doc.time.end = -1.0;
        let k = keys(&check(&doc));
        for key in [
            "vehicle.body.pitch_inertia",
            "vehicle.bogie.mass",
            "vehicle.bogie.pitch_inertia",
            "vehicle.wheelset.mass",
            "vehicle.secondary.stiffness",
            "vehicle.contact.stiffness",
            "bridge.spans[0].length",
            "bridge.spans[0].mass_per_length",
            "gravity",
            "bounds_sigma",
            "time.end",
        ] {
            assert!(k.contains(&key.to_owned()), "{key} missing from {k:?}");
        }
    }

    #[test]
    fn damping_ratio_is_in_zero_to_one() {
        let mut doc = tiny_doc();
        doc.bridge.spans[0].damping_ratio = Some(1.0);
        assert!(has(&check(&doc), "bridge.spans[0].damping_ratio", "[0, 1)"));
        doc.bridge.spans[0].damping_ratio = Some(0.0);
        let report = check(&doc);
        assert!(report.problems.is_empty());
        // Undamped modes are allowed but cannot be resolved by any grid.
        assert!(report.warnings.iter().any(|w| w.contains("too coarse")));
    }

    #[test]
    fn bridge_needs_spans_and_a_sane_mode_count() {
        let mut doc = tiny_doc();
        doc.bridge.spans.clear();
        doc.outputs.retain(|o| o.bridge_point.is_none());
        doc.bridge.modes_per_span = Some(0);
        let report = check(&doc);
        assert!(has(&report, "bridge.spans", "at least one span"));
        assert!(has(&report, "bridge.modes_per_span", "from 1 to 50"));
        doc.bridge.modes_per_span = Some(51);
        assert!(has(&check(&doc), "bridge.modes_per_span", "got 51"));
    }

    #[test]
    fn band_grid_and_time_rules() {
        let mut doc = tiny_doc();
        doc.frequency.as_mut().unwrap().min_hz = 30.0;
        doc.frequency.as_mut().unwrap().max_hz = 20.0;
        doc.frequency.as_mut().unwrap().points = 1;
        let report = check(&doc);
        assert!(has(&report, "frequency.max_hz", "min_hz < max_hz"));
        assert!(has(&report, "frequency.points", "≥ 2"));

        let mut doc = tiny_doc();
        doc.frequency.as_mut().unwrap().min_hz = 0.0;
        assert!(has(&check(&doc), "frequency.min_hz", "> 0"));

        let mut doc = tiny_doc();
        doc.time.end = 0.001;
        doc.time.step = 0.002;
        assert!(has(&check(&doc), "time.step", "less than time.end"));
    }

    #[test]
    fn nyquist_names_both_numbers() {
        let mut doc = tiny_doc();
        doc.time.step = 0.01; // Nyquist 50 Hz
        doc.frequency.as_mut().unwrap().max_hz = 50.0;
        let report = check(&doc);
        assert!(has(&report, "frequency.max_hz", "max_hz = 50 Hz"));
        assert!(has(&report, "frequency.max_hz", "= 50 Hz of"));
        doc.frequency.as_mut().unwrap().max_hz = 49.9;
        assert!(!keys(&check(&doc)).contains(&"frequency.max_hz".to_owned()));
    }

    #[test]
    fn track_rules() {
        let mut doc = tiny_doc();
        doc.track.as_mut().unwrap().class = Some(TrackClass::Number(7));
        doc.track.as_mut().unwrap().safety_factor = 1.5;
        let report = check(&doc);
        assert!(has(&report, "track.class", "from 1 to 6"));
        assert!(has(&report, "track.safety_factor", "(0, 1]"));
        let mut doc = tiny_doc();
        doc.track.as_mut().unwrap().safety_factor = 0.1;
        let report = check(&doc);
        assert!(report.problems.is_empty());
        assert!(report.warnings.iter().any(|w| w.contains("safety_factor")));
    }

    #[test]
    fn solver_rules() {
        let mut doc = tiny_doc();
        doc.solver.as_mut().unwrap().order = 11;
        doc.solver.as_mut().unwrap().substeps = Some(0);
        let report = check(&doc);
        assert!(has(&report, "solver.order", "from 0 to 10"));
        assert!(has(&report, "solver.substeps", "≥ 1"));
    }

    #[test]
    fn output_rules() {
        let mut doc = tiny_doc();
        doc.outputs.push(doc.outputs[0].clone());
        doc.outputs.push(Output {
            name: "Bad-Name".into(),
            dof: None,
            bridge_point: Some(BridgePoint {
                span: 4,
                position: 1.5,
            }),
            contact_force: Some(5),
            quantity: None,
        });
        let report = check(&doc);
        assert!(has(&report, "outputs[3].name", "must be unique"));
        assert!(has(&report, "outputs[4].name", "[a-z0-9_]+"));
        assert!(has(&report, "outputs[4]", "2 targets"));
        assert!(has(
            &report,
            "outputs[4].bridge_point.span",
            "numbered 1 to 1"
        ));
        assert!(has(&report, "outputs[4].bridge_point.position", "got 1.5"));
        assert!(has(&report, "outputs[4].contact_force", "wheelset 5"));
        doc.outputs.clear();
        assert!(has(&check(&doc), "outputs", "at least one output"));
    }

    #[test]
    fn study_name_is_a_folder_name() {
        let mut doc = tiny_doc();
        doc.name = "My Study".into();
        assert!(has(&check(&doc), "name", "[a-z0-9_-]+"));
    }

    #[test]
    fn axle_distance_below_bogie_distance() {
        let mut doc = tiny_doc();
        let v = doc.vehicle.as_mut().unwrap();
        v.half_axle_distance = v.half_bogie_distance;
        assert!(has(&check(&doc), "vehicle.half_axle_distance", "less than"));
    }

    #[test]
    fn epsd_and_monte_carlo_rules() {
        let mut doc = tiny_doc();
        doc.epsd = Some(Epsd {
            every: Some(doc.time.step / 2.0),
        });
        doc.monte_carlo = Some(MonteCarlo {
            samples: 1,
            seed: 0,
            run_in: -1.0,
            components: 0,
            paths: 65,
        });
        let report = check(&doc);
        assert!(has(&report, "epsd.every", "finer than time.step"));
        assert!(has(&report, "monte_carlo.samples", "≥ 2"));
        assert!(has(&report, "monte_carlo.run_in", "≥ 0"));
        assert!(has(&report, "monte_carlo.components", "≥ 1"));
        assert!(has(&report, "monte_carlo.paths", "at most 64"));
    }

    #[test]
    fn paper_frequencies_match_the_physics_contract() {
        let span = tiny_doc().bridge.spans[0].clone();
        // Paper: 4.88 Hz fundamental for 30 m, EI 2.459e11, m 3.14e4.
        assert!((natural_frequency_hz(&span, 1) - 4.88).abs() < 0.01);
        assert!((natural_frequency_hz(&span, 5) - 122.0).abs() < 0.2);
    }

    #[test]
    fn coarse_grid_warning_names_mode_frequency_bandwidth_and_spacing() {
        let mut doc = tiny_doc();
        doc.frequency.as_mut().unwrap().points = 100; // spacing 0.6 Hz > 0.0977 Hz bandwidth of mode 1
        let report = check(&doc);
        let w = report.warnings.join("\n");
        assert!(w.contains("span 1: mode 1 at 4.884 Hz"), "{w}");
        assert!(w.contains("bandwidth 2·ξ·f = 0.09768 Hz"), "{w}");
        assert!(w.contains("spacing 0.6 Hz"), "{w}");
    }

    #[test]
    fn identical_spans_share_one_warning() {
        let mut doc = tiny_doc();
        doc.bridge.spans.push(doc.bridge.spans[0].clone());
        doc.frequency.as_mut().unwrap().points = 100;
        let w = check(&doc).warnings;
        assert_eq!(w.len(), 1, "{w:?}");
        assert!(w[0].contains("spans 1, 2"));
    }

    #[test]
    fn log_grid_uses_the_local_spacing() {
        let mut doc = tiny_doc();
        doc.frequency.as_mut().unwrap().spacing = Spacing::Log;
        doc.frequency.as_mut().unwrap().points = 1000;
        // ratio (100)^(1/999) - 1 ≈ 0.0046 < 2ξ = 0.02: fine.
        assert!(check(&doc).warnings.is_empty());
        doc.frequency.as_mut().unwrap().points = 100; // ratio - 1 ≈ 0.0476 > 0.02
        let w = check(&doc).warnings.join("\n");
        assert!(w.contains("mode 1 at 4.884 Hz"), "{w}");
        let local = grid_spacing_hz(&doc, 4.88);
        assert!((local - 4.88 * 0.04762).abs() < 1e-3, "{local}");
    }

    #[test]
    fn warns_when_no_mode_is_in_the_band() {
        let mut doc = tiny_doc();
        doc.frequency.as_mut().unwrap().min_hz = 0.5;
        doc.frequency.as_mut().unwrap().max_hz = 4.0;
        let w = check(&doc).warnings.join("\n");
        assert!(
            w.contains("no bridge mode lies inside the band 0.5–4 Hz"),
            "{w}"
        );
    }

    #[test]
    fn body_bounce_names_of_vehicles_and_trains() {
        for ok in [
            "body.bounce",
            "vehicle2.body.bounce",
            "body3.bounce",
            "vehicle12.body1.bounce",
        ] {
            assert!(is_body_bounce(ok), "{ok}");
        }
        for no in [
            "body.pitch",
            "bogie1.bounce",
            "vehicle.body.bounce",
            "vehicle2.wheel1",
            "bodyx.bounce",
        ] {
            assert!(!is_body_bounce(no), "{no}");
        }
    }
}
