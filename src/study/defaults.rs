//! The defaults the loader filled in: the keys a study's kind uses that its
//! file (and its sweep) does not give, with the value taken — so that
//! `validate` can show a user what was assumed (a safety factor of 0.25 is
//! a choice, not a fact).

use serde_json::Value;

use super::format::{
    Checks, DEFAULT_EPSD_EVERY, DEFAULT_MC_PATHS, DEFAULT_PROFILE_RUN_IN, Method, StudyDoc,
};
use super::number::format_number as num;

/// Whether the file gives `path` (dotted), directly or as a swept key.
fn given(raw: &Value, path: &str) -> bool {
    let direct = path
        .split('.')
        .try_fold(raw, |v, k| v.get(k))
        .is_some_and(|v| !v.is_null());
    let swept = raw
        .get("sweep")
        .and_then(|s| s.as_object())
        .is_some_and(|s| s.contains_key(path));
    direct || swept
}

/// `key = value (meaning)` for every default applied to `doc`, whose file
/// text is `source`; empty when the text does not parse (the loader has
/// already refused it then).
pub fn applied(doc: &StudyDoc, source: &str) -> Vec<String> {
    let Ok(raw) = serde_saphyr::from_str::<Value>(source) else {
        return Vec::new();
    };
    let mut out = Vec::new();
    let mut default = |path: &str, value: String, what: &str| {
        if !given(&raw, path) {
            out.push(format!("{path} = {value} ({what})"));
        }
    };
    let vehicle = doc.vehicle.is_some() || doc.train.is_some();
    if vehicle && doc.moving_forces.is_none() {
        default(
            "gravity",
            format!("{} m/s²", num(doc.gravity)),
            "static wheel loads",
        );
    }
    if let Some(t) = &doc.track {
        if t.profile.is_some() {
            default(
                "track.run_in",
                format!("{} s", num(DEFAULT_PROFILE_RUN_IN)),
                "run on the profile before t = 0",
            );
        } else {
            default(
                "track.safety_factor",
                num(t.safety_factor),
                "k multiplying the spectrum",
            );
        }
    }
    if !doc.is_deterministic() {
        default("bounds_sigma", num(doc.bounds_sigma), "bounds μ ± κσ");
        if doc.frequency.is_some() {
            default("frequency.spacing", "linear".into(), "frequency grid");
        }
        default(
            "epsd.every",
            format!("{} s", num(doc.epsd_every())),
            &format!(
                "EPSD times: {} s or time.step if larger",
                num(DEFAULT_EPSD_EVERY)
            ),
        );
        if let Some(s) = &doc.solver {
            if s.method == Method::Perturbation {
                default("solver.order", s.order.to_string(), "perturbation order");
            }
            if s.substeps.is_none() {
                default(
                    "solver.substeps",
                    "automatic".into(),
                    "from the fastest rate; `vbi-study model` shows the internal step",
                );
            }
        }
        if let Some(c) = &doc.checks {
            checks(c, &mut default);
        }
        if let Some(mc) = &doc.monte_carlo {
            default("monte_carlo.seed", mc.seed.to_string(), "random seed");
            default(
                "monte_carlo.run_in",
                format!("{} s", num(mc.run_in)),
                "rigid-track run-in",
            );
            default(
                "monte_carlo.components",
                mc.components.to_string(),
                "cosines per sample",
            );
            default(
                "monte_carlo.paths",
                DEFAULT_MC_PATHS.to_string(),
                "sample paths kept",
            );
        }
    }
    out
}

/// The defaults of the `checks` block's checks.
fn checks(c: &Checks, default: &mut impl FnMut(&str, String, &str)) {
    let ms2 = |x: f64| format!("{} m/s²", num(x));
    if let Some(d) = &c.deck_acceleration {
        default(
            "checks.deck_acceleration.outputs",
            "every bridge acceleration".into(),
            "outputs checked",
        );
        if d.limit.is_none() {
            default(
                "checks.deck_acceleration.track",
                format!("ballasted, limit {}", ms2(d.track.limit())),
                "EN 1990 A2",
            );
        }
    }
    if let Some(b) = &c.body_acceleration {
        default(
            "checks.body_acceleration.outputs",
            "every body.bounce acceleration".into(),
            "outputs checked",
        );
        if b.limit.is_none() {
            default(
                "checks.body_acceleration.level",
                format!("very_good, limit {}", ms2(b.level.limit())),
                "EN 1990 Table A2.9",
            );
        }
    }
    if let Some(w) = &c.wheel_unloading {
        default(
            "checks.wheel_unloading.outputs",
            "every contact force".into(),
            "outputs checked",
        );
        default("checks.wheel_unloading.limit", num(w.limit), "largest ΔF/P");
    }
    if let Some(k) = &c.comfort {
        default(
            "checks.comfort.outputs",
            "every unweighted body.bounce acceleration".into(),
            "outputs checked",
        );
        if k.limit.is_none() {
            default(
                "checks.comfort.level",
                format!("comfortable, N_V < {}", num(k.level.limit())),
                "EN 12299 class",
            );
        }
        default(
            "checks.comfort.sperling_limit",
            num(k.sperling_limit),
            "largest Wz",
        );
    }
    if let Some(f) = &c.fatigue {
        default(
            "checks.fatigue.gamma_ff",
            num(f.gamma_ff),
            "partial factor on stress ranges",
        );
        default(
            "checks.fatigue.gamma_mf",
            num(f.gamma_mf),
            "partial factor on fatigue strength",
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::study::tests_support::tiny_doc;

    #[test]
    fn what_the_file_does_not_give_is_listed_with_its_value() {
        let doc = tiny_doc();
        let source = "name: t\nbounds_sigma: 3\ntrack: {spectrum: fra, class: 6}\n\
                      frequency: {min_hz: 1, max_hz: 2, points: 3}\n";
        let d = applied(&doc, source);
        assert!(
            d.iter().any(|l| l.starts_with("gravity = 9.81 m/s²")),
            "{d:?}"
        );
        assert!(
            d.iter().any(|l| l.starts_with("track.safety_factor = ")),
            "{d:?}"
        );
        assert!(
            d.iter()
                .any(|l| l.starts_with("frequency.spacing = linear")),
            "{d:?}"
        );
        assert!(
            !d.iter().any(|l| l.starts_with("bounds_sigma")),
            "given: {d:?}"
        );
        // A swept key is given.
        let swept = format!("{source}sweep:\n  track.safety_factor: [0.25, 1]\n");
        assert!(
            !applied(&doc, &swept)
                .iter()
                .any(|l| l.starts_with("track.safety_factor"))
        );
    }
}
