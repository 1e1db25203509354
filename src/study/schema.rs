//! The JSON Schema of the study format, generated from the types in
//! `format.rs`, and a small navigator over it.
//!
//! The navigator answers "is `monte_carlo.samples` a key of the format?" and
//! "what does `track.class` expect?" for error messages and sweep checks, so
//! those answers come from the same types as the parser and cannot drift.

use std::sync::OnceLock;

use serde_json::Value;

use super::format::StudyDoc;
use super::keypath::{KeyPath, Seg};
use super::number::format_number;

/// Title written into the schema (editors show it).
const TITLE: &str = "vbi-study study file";

/// Pretty JSON of the study file's JSON Schema (draft 2020-12), as committed in
/// `schemas/study.schema.json`.
pub fn schema_json() -> String {
    let mut text = serde_json::to_string_pretty(schema_value()).unwrap_or_default();
    text.push('\n');
    text
}

/// The schema as a JSON value, generated once.
fn schema_value() -> &'static Value {
    static SCHEMA: OnceLock<Value> = OnceLock::new();
    SCHEMA.get_or_init(|| {
        let mut schema = schemars::schema_for!(StudyDoc).to_value();
        if let Some(obj) = schema.as_object_mut() {
            obj.insert("title".into(), Value::String(TITLE.into()));
        }
        schema
    })
}

/// Why a key path is not part of the format.
#[derive(Debug, Clone, PartialEq)]
pub struct UnknownKey {
    /// The part of the path that does exist.
    pub known: KeyPath,
    /// The offending segment, as text.
    pub segment: String,
    /// Keys allowed at that level (empty when the level is not a mapping).
    pub allowed: Vec<String>,
}

/// A node of the schema reached by a key path.
#[derive(Debug, Clone, Copy)]
pub struct SchemaNode {
    /// The property's own schema (carries its description, default …).
    field: &'static Value,
    /// The type it resolves to, with `$ref` followed and `null` removed.
    resolved: &'static Value,
    /// Whether the property may be absent or null (an optional block).
    pub optional: bool,
}

/// Finds the schema of `path`, or says where the path leaves the format.
pub fn node_at(path: &KeyPath) -> Result<SchemaNode, UnknownKey> {
    let root = schema_value();
    let mut node = SchemaNode {
        field: root,
        resolved: root,
        optional: false,
    };
    for (depth, seg) in path.0.iter().enumerate() {
        node = child(node.resolved, seg).ok_or_else(|| UnknownKey {
            known: KeyPath(path.0[..depth].to_vec()),
            segment: match seg {
                Seg::Key(k) => k.clone(),
                Seg::Index(i) => i.to_string(),
            },
            allowed: property_names(node.resolved),
        })?;
    }
    Ok(node)
}

/// Keys a study file must have, in declaration order.
pub fn required_top_level_keys() -> Vec<String> {
    schema_value()
        .get("required")
        .and_then(Value::as_array)
        .map(|keys| {
            keys.iter()
                .filter_map(Value::as_str)
                .map(str::to_owned)
                .collect()
        })
        .unwrap_or_default()
}

/// Keys of the top level of a study file, sorted.
pub fn top_level_keys() -> Vec<String> {
    property_names(schema_value())
}

fn child(parent: &'static Value, seg: &Seg) -> Option<SchemaNode> {
    let field = match seg {
        Seg::Key(k) => parent
            .get("properties")
            .and_then(|p| p.get(k))
            .or_else(|| parent.get("additionalProperties").filter(|a| a.is_object()))?,
        Seg::Index(_) => parent.get("items")?,
    };
    let (resolved, optional) = resolve(field);
    Some(SchemaNode {
        field,
        resolved,
        optional,
    })
}

/// Follows `$ref`s and strips `anyOf [T, null]` / `type: [T, "null"]`.
fn resolve(mut node: &'static Value) -> (&'static Value, bool) {
    let root = schema_value();
    let mut optional = false;
    for _ in 0..16 {
        if let Some(target) = node
            .get("$ref")
            .and_then(Value::as_str)
            .and_then(|r| r.strip_prefix('#'))
            .and_then(|pointer| root.pointer(pointer))
        {
            node = target;
            continue;
        }
        if let Some(branches) = node.get("anyOf").and_then(Value::as_array) {
            let real: Vec<&Value> = branches.iter().filter(|b| !is_null_type(b)).collect();
            if real.len() == 1 && real.len() < branches.len() {
                optional = true;
                node = real[0];
                continue;
            }
        }
        break;
    }
    if let Some(types) = node.get("type").and_then(Value::as_array) {
        optional |= types.iter().any(|t| t == "null");
    }
    (node, optional)
}

fn is_null_type(v: &Value) -> bool {
    v.get("type").and_then(Value::as_str) == Some("null")
}

fn property_names(node: &Value) -> Vec<String> {
    node.get("properties")
        .and_then(Value::as_object)
        .map(|p| p.keys().cloned().collect())
        .unwrap_or_default()
}

impl SchemaNode {
    /// The JSON type the node takes (`number`, `integer`, `string`, `boolean`,
    /// `array`, `object`), ignoring `null`.
    pub fn json_type(&self) -> Option<&'static str> {
        let ty = self.resolved.get("type")?;
        match ty {
            Value::String(s) => Some(s.as_str()),
            Value::Array(types) => types
                .iter()
                .filter_map(Value::as_str)
                .find(|t| *t != "null"),
            _ => None,
        }
        .or_else(|| self.allowed_values().map(|_| "string"))
    }

    /// Allowed values of an enum node.
    pub fn allowed_values(&self) -> Option<Vec<String>> {
        if let Some(values) = self.resolved.get("enum").and_then(Value::as_array) {
            return Some(values.iter().map(value_text).collect());
        }
        let branches = self.resolved.get("oneOf")?.as_array()?;
        branches
            .iter()
            .map(|b| b.get("const").map(value_text))
            .collect()
    }

    /// The property's description (its doc comment).
    pub fn description(&self) -> Option<&'static str> {
        self.field
            .get("description")
            .or_else(|| self.resolved.get("description"))
            .and_then(Value::as_str)
    }

    /// What a value of this node must look like, in words:
    /// "a number > 0", "a whole number from 1 to 6", "one of `exact`, `perturbation`".
    pub fn expected(&self) -> String {
        if let Some(values) = self.allowed_values() {
            let quoted: Vec<String> = values.iter().map(|v| format!("`{v}`")).collect();
            return format!("one of {}", quoted.join(", "));
        }
        match self.json_type() {
            Some("number") => format!("a number{}", self.bounds()),
            Some("integer") => format!("a whole number{}", self.bounds()),
            Some("string") => "a string".to_owned(),
            Some("boolean") => "true or false".to_owned(),
            Some("array") => "a list".to_owned(),
            Some("object") => {
                let keys = property_names(self.resolved);
                if keys.is_empty() {
                    "a mapping".to_owned()
                } else {
                    format!("a mapping with keys {}", keys.join(", "))
                }
            }
            _ => "a value".to_owned(),
        }
    }

    /// The schema's numeric bounds as text, e.g. " ≥ 2", " from 1 to 6", " > 0".
    fn bounds(&self) -> String {
        let get = |k: &str| self.resolved.get(k).and_then(Value::as_f64);
        let low = get("minimum")
            .map(|m| (m, false))
            .or_else(|| get("exclusiveMinimum").map(|m| (m, true)));
        let high = get("maximum")
            .map(|m| (m, false))
            .or_else(|| get("exclusiveMaximum").map(|m| (m, true)));
        let num = format_number;
        match (low, high) {
            (Some((lo, false)), Some((hi, false))) => format!(" from {} to {}", num(lo), num(hi)),
            (Some((lo, lx)), Some((hi, hx))) => format!(
                " in {}{}, {}{}",
                if lx { "(" } else { "[" },
                num(lo),
                num(hi),
                if hx { ")" } else { "]" }
            ),
            (Some((lo, false)), None) => format!(" ≥ {}", num(lo)),
            (Some((lo, true)), None) => format!(" > {}", num(lo)),
            (None, Some((hi, false))) => format!(" ≤ {}", num(hi)),
            (None, Some((hi, true))) => format!(" < {}", num(hi)),
            (None, None) => String::new(),
        }
    }
}

fn value_text(v: &Value) -> String {
    match v {
        Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn path(p: &str) -> KeyPath {
        match KeyPath::parse(p) {
            Ok(p) => p,
            Err(e) => panic!("{e}"),
        }
    }

    fn node(p: &str) -> SchemaNode {
        match node_at(&path(p)) {
            Ok(n) => n,
            Err(e) => panic!("{p}: {e:?}"),
        }
    }

    /// The committed schema file must match the types. Regenerate with
    /// `UPDATE_SCHEMA=1 cargo test schema_file` (main crate: `vbi-study schema > schemas/study.schema.json`).
    #[test]
    fn schema_file_matches_the_types() {
        let file =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("schemas/study.schema.json");
        let generated = schema_json();
        if std::env::var_os("UPDATE_SCHEMA").is_some() {
            if let Err(e) = std::fs::write(&file, &generated) {
                panic!("cannot write {}: {e}", file.display());
            }
            return;
        }
        let committed = std::fs::read_to_string(&file).unwrap_or_default();
        assert!(
            committed == generated,
            "{} is out of date with the types in src/study/format.rs; regenerate it with \
             `UPDATE_SCHEMA=1 cargo test schema_file` (or `vbi-study schema > schemas/study.schema.json`) \
             and commit the result",
            file.display()
        );
    }

    #[test]
    fn navigates_refs_lists_and_optional_blocks() {
        assert_eq!(node("bridge.spans[0].EI").json_type(), Some("number"));
        assert_eq!(
            node("bridge.modes_per_span").expected(),
            "a whole number from 1 to 50"
        );
        assert_eq!(node("speed").expected(), "a number > 0");
        assert_eq!(
            node("bridge.spans.2.damping_ratio").expected(),
            "a number in [0, 1)"
        );
        assert_eq!(
            node("solver.method").expected(),
            "one of `exact`, `perturbation`"
        );
        assert!(node("monte_carlo").optional);
        // Optional in the schema: only spectral studies need it (validate/analysis.rs).
        assert!(node("solver").optional);
        assert!(!node("time").optional);
        assert_eq!(node("monte_carlo.samples").expected(), "a whole number ≥ 2");
        assert!(
            node("vehicle.body.mass")
                .description()
                .is_some_and(|d| d.contains("kg"))
        );
    }

    #[test]
    fn unknown_keys_report_the_allowed_ones() {
        let err = node_at(&path("vehicle.body.weight")).err();
        let err = err.unwrap_or_else(|| panic!("weight should be unknown"));
        assert_eq!(err.known, path("vehicle.body"));
        assert_eq!(err.segment, "weight");
        assert_eq!(err.allowed, ["mass", "pitch_inertia"]);
        assert!(top_level_keys().contains(&"monte_carlo".to_owned()));
    }
}
