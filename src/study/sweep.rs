//! [`expand`]: a study's sweep as a list of fully resolved, validated cases.
//!
//! A value is applied by serialising the base document to JSON, setting the
//! dotted path and deserialising back, so a swept value goes through exactly
//! the same type checks as a value written in the file. Whether a key exists
//! is decided by the JSON Schema of the format (not by the document), so a
//! key of an absent optional block gets a "block is missing" message rather
//! than "unknown key".
//!
//! Key paths use 0-based list indices, written `bridge.spans[0].length` or
//! `bridge.spans.0.length`; the case id keeps the key as written in the file.

use std::collections::HashSet;

use serde_json::Value;

use super::diagnose::{self, Override};
use super::error::{Problem, StudyError};
use super::format::StudyDoc;
use super::keypath::{KeyPath, Seg};
use super::load::{LoadedStudy, attach_and_check, attach_table};
use super::locate::{LocationIndex, Pos};
use super::number::format_number;
use super::schema;
use super::validate::ModelRules;

/// Top-level keys that cannot be swept: the name names the output folder of
/// the whole study, and a sweep cannot sweep itself.
const NOT_SWEEPABLE: [&str; 2] = ["name", "sweep"];

/// One case of a study: the base document with the sweep's values applied.
#[derive(Debug, Clone, PartialEq)]
pub struct Case {
    /// `base` without a sweep, else `key=value` pairs joined by `,` in sweep order.
    pub id: String,
    /// The swept keys (as written in the file) and this case's values.
    pub sweep: Vec<(String, Value)>,
    /// The resolved document of this case (its `sweep` is `None`).
    pub doc: StudyDoc,
    /// Validation warnings of this case.
    pub warnings: Vec<String>,
}

/// Expands the sweep of `study` into its cases, first key outermost.
///
/// Refuses more than `max_cases` cases (counted before any case is built),
/// unknown or unsweepable keys, empty or ill-typed value lists, and any case
/// that fails validation — the format's rules or `model`, the rules that need
/// the built model (`case::expand` passes them); the error names the case id.
pub fn expand(
    study: &LoadedStudy,
    max_cases: usize,
    model: ModelRules,
) -> Result<Vec<Case>, StudyError> {
    let mut base = study.doc.clone();
    let sweep = base.sweep.take().map(|s| s.0).unwrap_or_default();
    if sweep.is_empty() {
        let mut warnings = study.warnings.clone();
        if study.doc.sweep.is_some() {
            warnings.push("the sweep block is empty; running the base case only".into());
        }
        return Ok(vec![Case {
            id: "base".into(),
            sweep: Vec::new(),
            doc: base,
            warnings,
        }]);
    }
    let ctx = Context::new(study, model);
    let axes = ctx.axes(&sweep)?;
    ctx.check_count(&axes, max_cases)?;
    for axis in &axes {
        ctx.check_list(axis)?;
    }
    let base_json = serde_json::to_value(&base)
        .map_err(|e| ctx.sweep_error(format!("cannot serialise the study: {e}")))?;
    for axis in &axes {
        ctx.check_values(&base_json, axis)?;
    }
    ctx.cases(&base_json, &axes)
}

/// One swept key with its values.
struct Axis {
    /// The key as written in the file (used in case ids).
    raw: String,
    path: KeyPath,
    values: Vec<Value>,
    /// Where the key is in the file.
    pos: Option<Pos>,
}

/// What building the cases needs: the file, where its sweep keys are (for
/// error messages) and the model's rules (for each case).
struct Context<'a> {
    study: &'a LoadedStudy,
    index: LocationIndex,
    model: ModelRules,
}

impl<'a> Context<'a> {
    fn new(study: &'a LoadedStudy, model: ModelRules) -> Self {
        Context {
            study,
            index: LocationIndex::build(&study.source),
            model,
        }
    }

    /// Path of a sweep entry in the file (`sweep` → key as written).
    fn entry(raw: &str) -> KeyPath {
        KeyPath::root().key("sweep").key(raw)
    }

    fn error_at(&self, at: &KeyPath, message: String) -> StudyError {
        let pos = self.index.position_of(at);
        StudyError::Sweep {
            path: self.study.path.clone(),
            problem: Box::new(Problem {
                key: at.to_string(),
                line: pos.map(|p| p.0),
                column: pos.map(|p| p.1),
                message,
            }),
        }
    }

    /// An error about the sweep as a whole.
    fn sweep_error(&self, message: String) -> StudyError {
        self.error_at(&KeyPath::root().key("sweep"), message)
    }

    /// Parses and checks every sweep key (the value lists are checked after
    /// the case count, which must be refused without looking at them).
    fn axes(&self, sweep: &[(String, Vec<Value>)]) -> Result<Vec<Axis>, StudyError> {
        let mut axes: Vec<Axis> = Vec::new();
        for (raw, values) in sweep {
            let at = Self::entry(raw);
            let path = KeyPath::parse(raw).map_err(|why| self.error_at(&at, why))?;
            self.check_sweepable(&at, raw, &path)?;
            if let Some(other) = axes
                .iter()
                .find(|a| a.path.starts_with(&path) || path.starts_with(&a.path))
            {
                return Err(self.error_at(
                    &at,
                    format!(
                        "sweep keys `{}` and `{raw}` set the same value (or one is inside the \
                         other); keep one of them",
                        other.raw
                    ),
                ));
            }
            axes.push(Axis {
                raw: raw.clone(),
                path,
                values: values.clone(),
                pos: self.index.position_of(&at),
            });
        }
        Ok(axes)
    }

    /// The key must name a node of the study format, outside `name`/`sweep`.
    fn check_sweepable(&self, at: &KeyPath, raw: &str, path: &KeyPath) -> Result<(), StudyError> {
        let top = match path.0.first() {
            Some(Seg::Key(k)) => k.as_str(),
            _ => "",
        };
        if NOT_SWEEPABLE.contains(&top) {
            return Err(self.error_at(
                at,
                format!(
                    "`{top}` cannot be swept; sweepable top-level keys: {}",
                    sweepable_keys()
                ),
            ));
        }
        match schema::node_at(path) {
            Ok(_) => Ok(()),
            Err(unknown) if unknown.known.0.is_empty() => Err(self.error_at(
                at,
                format!(
                    "`{raw}` is not a key of a study file; sweepable top-level keys: {}",
                    sweepable_keys()
                ),
            )),
            Err(unknown) => {
                let allowed = if unknown.allowed.is_empty() {
                    format!("`{}` has no keys inside it", unknown.known)
                } else {
                    format!(
                        "keys of `{}`: {}",
                        unknown.known,
                        unknown.allowed.join(", ")
                    )
                };
                Err(self.error_at(
                    at,
                    format!(
                        "`{raw}` is not a key of a study file (no `{}` in `{}`); {allowed}",
                        unknown.segment, unknown.known
                    ),
                ))
            }
        }
    }

    /// The value list must be non-empty, scalar and without repeats
    /// (repeats would give two cases the same id).
    fn check_list(&self, axis: &Axis) -> Result<(), StudyError> {
        let (raw, values) = (&axis.raw, &axis.values);
        let at = &Self::entry(raw);
        if values.is_empty() {
            return Err(self.error_at(
                at,
                format!("the value list of `{raw}` is empty; give at least one value, e.g. `{raw}: [value1, value2]`"),
            ));
        }
        let mut seen = HashSet::new();
        for (i, value) in values.iter().enumerate() {
            let here = at.index(i);
            if !(value.is_number() || value.is_string() || value.is_boolean()) {
                return Err(self.error_at(
                    &here,
                    format!(
                        "sweep value {value} of `{raw}` is not a number, string or boolean \
                         (case ids name folders, so values must be scalars)"
                    ),
                ));
            }
            let text = format_value(value);
            if !seen.insert(text.clone()) {
                return Err(self.error_at(&here, format!("`{raw}` lists the value {text} twice")));
            }
        }
        Ok(())
    }

    /// Refuses too many cases, computing the product without building any.
    fn check_count(&self, axes: &[Axis], max_cases: usize) -> Result<(), StudyError> {
        let count = axes
            .iter()
            .try_fold(1u64, |acc, a| acc.checked_mul(a.values.len() as u64));
        if count.is_some_and(|c| c <= max_cases as u64) {
            return Ok(());
        }
        let factors: Vec<String> = axes
            .iter()
            .map(|a| format!("{}: {}", a.raw, a.values.len()))
            .collect();
        Err(StudyError::TooManyCases {
            path: self.study.path.clone(),
            count,
            factors: factors.join(" × "),
            max: max_cases,
            line: self
                .index
                .position_of(&KeyPath::root().key("sweep"))
                .map(|p| p.0),
        })
    }

    /// Applies each value alone to the base document, so a wrong type is
    /// reported once per value (naming it) rather than once per case.
    fn check_values(&self, base: &Value, axis: &Axis) -> Result<(), StudyError> {
        let at = Self::entry(&axis.raw);
        for (i, value) in axis.values.iter().enumerate() {
            let mut json = base.clone();
            set(&mut json, &axis.path, value.clone()).map_err(|why| self.error_at(&at, why))?;
            if let Err(e) = serde_json::from_value::<StudyDoc>(json) {
                let expected = schema::node_at(&axis.path)
                    .map(|n| n.expected())
                    .unwrap_or_else(|_| "another type".into());
                return Err(self.error_at(
                    &at.index(i),
                    format!(
                        "value {value} does not fit `{}`, which expects {expected} ({e})",
                        axis.raw
                    ),
                ));
            }
        }
        Ok(())
    }

    /// Builds and validates every case, first key outermost.
    fn cases(&self, base: &Value, axes: &[Axis]) -> Result<Vec<Case>, StudyError> {
        let mut cases = Vec::new();
        let mut digits = vec![0usize; axes.len()];
        loop {
            cases.push(self.case(base, axes, &digits)?);
            if !advance(&mut digits, axes) {
                return Ok(cases);
            }
        }
    }

    fn case(&self, base: &Value, axes: &[Axis], digits: &[usize]) -> Result<Case, StudyError> {
        let mut json = base.clone();
        let mut sweep = Vec::with_capacity(axes.len());
        for (axis, &d) in axes.iter().zip(digits) {
            let value = axis.values[d].clone();
            set(&mut json, &axis.path, value.clone())
                .map_err(|why| self.error_at(&Self::entry(&axis.raw), why))?;
            sweep.push((axis.raw.clone(), value));
        }
        let id = case_id(&sweep);
        let mut doc: StudyDoc = serde_json::from_value(json)
            .map_err(|e| self.sweep_error(format!("case `{id}`: {e}")))?;
        // A swept `track.profile` or `bridge.modes_file.file` names another
        // file: read it for this case (its SHA-256 enters the job keys).
        let report = attach_and_check(&self.study.path, &mut doc, self.model);
        let overrides: Vec<Override> = axes.iter().map(|a| (a.path.clone(), a.pos)).collect();
        if !report.problems.is_empty() {
            return Err(diagnose::invalid(
                &self.study.path,
                Some(id),
                &report.problems,
                &self.index,
                &overrides,
            ));
        }
        attach_table(&self.study.path, &mut doc, &self.study.source, &overrides).map_err(|e| {
            match e {
                StudyError::Invalid { path, problems, .. } => StudyError::Invalid {
                    path,
                    case: Some(id.clone()),
                    problems,
                },
                other => other,
            }
        })?;
        Ok(Case {
            id,
            sweep,
            doc,
            warnings: report.warnings,
        })
    }
}

/// Steps the odometer (last key fastest); false once every case was visited.
fn advance(digits: &mut [usize], axes: &[Axis]) -> bool {
    for k in (0..digits.len()).rev() {
        digits[k] += 1;
        if digits[k] < axes[k].values.len() {
            return true;
        }
        digits[k] = 0;
    }
    false
}

/// The case id: `key=value` pairs joined by `,`.
pub fn case_id(sweep: &[(String, Value)]) -> String {
    sweep
        .iter()
        .map(|(k, v)| format!("{k}={}", format_value(v)))
        .collect::<Vec<_>>()
        .join(",")
}

/// A sweep value as it appears in case ids: numbers in shortest round-trip
/// form without a trailing `.0`, strings as they are.
pub fn format_value(value: &Value) -> String {
    match value {
        Value::String(s) => s.clone(),
        Value::Number(n) => match (n.as_u64(), n.as_i64(), n.as_f64()) {
            (Some(u), _, _) => u.to_string(),
            (_, Some(i), _) => i.to_string(),
            (_, _, Some(f)) => format_number(f),
            _ => n.to_string(),
        },
        other => other.to_string(),
    }
}

fn sweepable_keys() -> String {
    schema::top_level_keys()
        .into_iter()
        .filter(|k| !NOT_SWEEPABLE.contains(&k.as_str()))
        .collect::<Vec<_>>()
        .join(", ")
}

/// Sets `path` in a serialised document. The path is known to be part of the
/// format; what can still be missing is an optional block or a list entry.
fn set(root: &mut Value, path: &KeyPath, value: Value) -> Result<(), String> {
    let Some((last, parents)) = path.0.split_last() else {
        return Err("the whole document cannot be swept".into());
    };
    let mut node = root;
    for (depth, seg) in parents.iter().enumerate() {
        let here = KeyPath(path.0[..=depth].to_vec());
        node = step(node, seg, &here, path)?;
    }
    match (last, node) {
        (Seg::Key(k), Value::Object(map)) => {
            map.insert(k.clone(), value);
            Ok(())
        }
        (Seg::Index(i), Value::Array(items)) => match items.get_mut(*i) {
            Some(slot) => {
                *slot = value;
                Ok(())
            }
            None => Err(out_of_range(&KeyPath(parents.to_vec()), items.len(), *i)),
        },
        _ => Err(format!("`{path}` cannot be set in this study")),
    }
}

/// One step down an intermediate container of `full`.
fn step<'v>(
    node: &'v mut Value,
    seg: &Seg,
    here: &KeyPath,
    full: &KeyPath,
) -> Result<&'v mut Value, String> {
    let next = match (seg, node) {
        (Seg::Key(k), Value::Object(map)) => map.get_mut(k),
        (Seg::Index(i), Value::Array(items)) => {
            let len = items.len();
            match items.get_mut(*i) {
                Some(item) => Some(item),
                None => {
                    return Err(out_of_range(
                        &KeyPath(here.0[..here.0.len() - 1].to_vec()),
                        len,
                        *i,
                    ));
                }
            }
        }
        _ => None,
    };
    match next {
        Some(v) if !v.is_null() => Ok(v),
        _ => Err(format!(
            "the study has no `{here}` block, so `{full}` cannot be swept; add a `{here}:` block \
             to the file (its values are the defaults of every case)"
        )),
    }
}

fn out_of_range(list: &KeyPath, len: usize, index: usize) -> String {
    format!(
        "`{list}` has {len} entries (indices 0 to {}), so index {index} does not exist",
        len.saturating_sub(1)
    )
}

#[cfg(test)]
mod tests {
    use super::super::tests_support::{TINY_YAML, format_only, study, tiny_doc};
    use super::*;
    use serde_json::json;
    use std::time::{Duration, Instant};

    fn cases(extra: &str) -> Vec<Case> {
        match expand(&study(extra), 10_000, format_only) {
            Ok(c) => c,
            Err(e) => panic!("{e}"),
        }
    }

    fn error(extra: &str) -> String {
        match expand(&study(extra), 10_000, format_only) {
            Ok(_) => panic!("expected an error"),
            Err(e) => e.to_string(),
        }
    }

    #[test]
    fn no_sweep_is_one_base_case() {
        let c = cases("");
        assert_eq!(c.len(), 1);
        assert_eq!(c[0].id, "base");
        assert_eq!(c[0].doc, tiny_doc());
    }

    #[test]
    fn an_empty_sweep_block_runs_the_base_case_with_a_warning() {
        let c = cases("sweep: {}\n");
        assert_eq!(c.len(), 1);
        assert_eq!(c[0].id, "base");
        assert!(
            c[0].warnings
                .iter()
                .any(|w| w.contains("sweep block is empty"))
        );
    }

    #[test]
    fn non_finite_sweep_values_are_refused_by_the_parser() {
        let source = format!("{TINY_YAML}sweep:\n  speed: [60, .nan]\n");
        let err = super::super::parse::parse(std::path::Path::new("s.yaml"), &source)
            .err()
            .map(|e| e.to_string())
            .unwrap_or_default();
        assert!(err.contains("s.yaml:34:15: sweep.speed[1]:"), "{err}");
        assert!(err.contains("finite"), "{err}");
    }

    #[test]
    fn cartesian_product_first_key_outermost() {
        let c = cases("sweep:\n  speed: [40.0, 60]\n  track.class: [4, 5, 6]\n");
        let ids: Vec<&str> = c.iter().map(|c| c.id.as_str()).collect();
        assert_eq!(
            ids,
            [
                "speed=40,track.class=4",
                "speed=40,track.class=5",
                "speed=40,track.class=6",
                "speed=60,track.class=4",
                "speed=60,track.class=5",
                "speed=60,track.class=6"
            ]
        );
        assert_eq!(c[4].doc.speed, 60.0);
        assert_eq!(
            c[4].doc.track().class,
            Some(crate::study::TrackClass::Number(5))
        );
        assert_eq!(c[4].doc.sweep, None);
        assert_eq!(
            c[4].sweep,
            vec![
                ("speed".to_owned(), json!(60)),
                ("track.class".to_owned(), json!(5))
            ]
        );
    }

    #[test]
    fn list_indices_in_both_spellings_and_optional_leaves() {
        let c = cases("sweep:\n  bridge.spans[0].length: [30, 32.5]\n  solver.substeps: [2]\n");
        assert_eq!(c[1].doc.bridge.spans[0].length, 32.5);
        assert_eq!(c[1].doc.solver().substeps, Some(2));
        assert_eq!(c[1].id, "bridge.spans[0].length=32.5,solver.substeps=2");
        let c = cases("sweep:\n  bridge.spans.0.EI: [2.5e11]\n");
        assert_eq!(c[0].doc.bridge.spans[0].ei, Some(2.5e11));
        assert_eq!(c[0].id, "bridge.spans.0.EI=250000000000");
    }

    #[test]
    fn ids_print_numbers_in_shortest_form() {
        assert_eq!(format_value(&json!(60.0)), "60");
        assert_eq!(format_value(&json!(0.25)), "0.25");
        assert_eq!(format_value(&json!(1.5e8)), "150000000");
        assert_eq!(format_value(&json!(-3)), "-3");
        assert_eq!(format_value(&json!("log")), "log");
        assert_eq!(format_value(&json!(true)), "true");
    }

    #[test]
    fn unknown_key_lists_sweepable_keys() {
        let err = error("sweep:\n  velocity: [40]\n");
        assert!(
            err.contains("s.yaml:34:3: sweep.velocity: `velocity` is not a key"),
            "{err}"
        );
        assert!(
            err.contains("speed") && err.contains("monte_carlo") && !err.contains(" name,"),
            "{err}"
        );
        let err = error("sweep:\n  vehicle.body.weight: [1]\n");
        assert!(
            err.contains("keys of `vehicle.body`: mass, pitch_inertia"),
            "{err}"
        );
    }

    #[test]
    fn name_and_sweep_are_not_sweepable() {
        assert!(error("sweep:\n  name: [a, b]\n").contains("`name` cannot be swept"));
        assert!(error("sweep:\n  sweep.speed: [1]\n").contains("`sweep` cannot be swept"));
    }

    #[test]
    fn missing_optional_block_is_named() {
        let err = error("sweep:\n  monte_carlo.samples: [10, 20]\n");
        assert!(err.contains("no `monte_carlo` block"), "{err}");
        let c = cases("monte_carlo: {samples: 5}\nsweep:\n  monte_carlo.samples: [10, 20]\n");
        assert_eq!(c[1].doc.monte_carlo.as_ref().map(|m| m.samples), Some(20));
    }

    #[test]
    fn index_out_of_range_is_explained() {
        let err = error("sweep:\n  bridge.spans[3].length: [10]\n");
        assert!(
            err.contains("`bridge.spans` has 1 entries (indices 0 to 0)"),
            "{err}"
        );
    }

    #[test]
    fn wrong_type_names_key_value_and_expected_type() {
        let err = error("sweep:\n  speed: [40, fast]\n");
        assert!(err.contains("s.yaml:34:15:"), "{err}");
        assert!(
            err.contains("sweep.speed[1]: value \"fast\" does not fit `speed`"),
            "{err}"
        );
        assert!(err.contains("expects a number > 0"), "{err}");
        // A class that is a string is a type the schema allows (ISO, SNCF):
        // validation names what the FRA spectrum needs.
        let err = error("sweep:\n  track.class: [4, fast]\n");
        assert!(
            err.contains(
                "track.class: the fra spectrum's class must be a number from 1 to 6, got `fast`"
            ),
            "{err}"
        );
        let err = error("sweep:\n  solver.method: [exact, slow]\n");
        assert!(err.contains("one of `exact`, `perturbation`"), "{err}");
    }

    #[test]
    fn empty_list_non_scalar_and_repeats_are_refused() {
        assert!(error("sweep:\n  speed: []\n").contains("empty"));
        assert!(error("sweep:\n  speed: [[1]]\n").contains("not a number, string or boolean"));
        assert!(error("sweep:\n  speed: [60, 60.0]\n").contains("lists the value 60 twice"));
    }

    #[test]
    fn overlapping_keys_are_refused() {
        let err = error("sweep:\n  bridge.spans[0].EI: [1e11]\n  bridge.spans.0.EI: [2e11]\n");
        assert!(err.contains("set the same value"), "{err}");
    }

    #[test]
    fn huge_sweeps_are_refused_before_building_cases() {
        let values: Vec<String> = (1..=1000).map(|v| v.to_string()).collect();
        let list = values.join(", ");
        let extra = format!("sweep:\n  speed: [{list}]\n  time.end: [{list}]\n");
        let s = study(&extra);
        let start = Instant::now();
        let err = expand(&s, 10_000, format_only)
            .err()
            .map(|e| e.to_string())
            .unwrap_or_default();
        assert!(start.elapsed() < Duration::from_millis(500));
        assert!(
            err.contains("1000000 cases (speed: 1000 × time.end: 1000)"),
            "{err}"
        );
        assert!(err.contains("limit of 10000"), "{err}");
        assert!(err.contains("s.yaml:33:"), "{err}");
    }

    #[test]
    fn invalid_case_names_its_id_and_points_at_the_sweep() {
        let err = error("sweep:\n  speed: [60, -5]\n  track.class: [6]\n");
        assert!(
            err.contains("(sweep case `speed=-5,track.class=6`)"),
            "{err}"
        );
        assert!(
            err.contains("s.yaml:34:3: speed: speed (m/s) must be"),
            "{err}"
        );
    }
}
