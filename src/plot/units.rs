//! What figures print: display units (the files keep SI; millimetres and
//! kilonewtons read better on an axis) and plain-words names of outputs and
//! cases for titles.

use serde_json::Value;

/// A unit as shown: values are multiplied by `scale` and labelled `label`.
#[derive(Debug, Clone, PartialEq)]
pub struct Shown {
    pub scale: f64,
    pub label: String,
}

/// The display unit of an SI unit of the result files.
pub fn shown(si: &str) -> Shown {
    let (scale, label) = match si {
        "m" => (1e3, "mm"),
        "m/s" => (1e3, "mm/s"),
        "rad" => (1e3, "mrad"),
        "rad/s" => (1e3, "mrad/s"),
        "N" => (1e-3, "kN"),
        "N·m" => (1e-3, "kN·m"),
        other => {
            return Shown {
                scale: 1.0,
                label: pretty_unit(other),
            };
        }
    };
    Shown {
        scale,
        label: label.into(),
    }
}

impl Shown {
    /// The unit of a spectral density of this quantity, unit²/Hz.
    pub fn density(&self) -> Shown {
        let u = &self.label;
        let label = if u.contains('/') || u.contains('·') || u.contains('²') {
            format!("({u})²/Hz")
        } else {
            format!("{u}²/Hz")
        };
        Shown {
            scale: self.scale * self.scale,
            label,
        }
    }

    /// `name (unit)`, or the name alone for a dimensionless quantity.
    pub fn axis(&self, name: &str) -> String {
        if self.label.is_empty() || self.label == "1" {
            name.to_string()
        } else {
            format!("{name} ({})", self.label)
        }
    }
}

/// A unit as printed (`m/s^2` → `m/s²`).
pub fn pretty_unit(u: &str) -> String {
    u.replace("^2", "²").replace("^3", "³")
}

/// What an output measures, in words, from its study-file entry (the
/// manifest's resolved `outputs`): `acceleration at span 1, x/L = 0.5`.
pub fn describe_output(spec: &Value) -> String {
    let quantity = spec["quantity"].as_str().map(|q| q.replace('_', " "));
    let q = |default: &str| quantity.clone().unwrap_or_else(|| default.to_string());
    if let Some(d) = spec["dof"].as_str() {
        return format!("{} of {}", q("displacement"), d.replace('.', " "));
    }
    if let Some(p) = spec.get("bridge_point").filter(|p| p.is_object()) {
        return format!(
            "{} at span {}, x/L = {}",
            q("displacement"),
            p["span"],
            crate::study::format_value(&p["position"])
        );
    }
    if let Some(w) = spec["contact_force"].as_u64() {
        return format!("contact force of wheelset {w}");
    }
    if let Some(s) = spec["support_reaction"].as_u64() {
        return format!("reaction of support {s}");
    }
    q("")
}

/// The output `name`'s description from the case's resolved parameters,
/// or the name alone when the entry is not there.
pub fn output_title(parameters: &Value, name: &str) -> String {
    parameters["outputs"]
        .as_array()
        .and_then(|v| v.iter().find(|o| o["name"] == name))
        .map_or_else(
            || name.to_string(),
            |spec| {
                let mut d = describe_output(spec);
                if let Some(w) = spec["weighting"].as_str() {
                    d.push_str(&format!(", weighted {w}"));
                }
                format!("{name}: {d}")
            },
        )
}

/// A case in words: its swept values (`speed = 60 m/s, train = A4`), or
/// `base case` when nothing is swept.
pub fn case_label(sweep: &serde_json::Map<String, Value>) -> String {
    if sweep.is_empty() {
        return "base case".into();
    }
    sweep
        .iter()
        .map(|(k, v)| {
            let unit = key_unit(k);
            let v = crate::study::format_value(v);
            if unit.is_empty() {
                format!("{k} = {v}")
            } else {
                format!("{k} = {v} {unit}")
            }
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// The unit of a swept key, when it is a known one.
pub fn key_unit(key: &str) -> &'static str {
    match key.rsplit('.').next().unwrap_or(key) {
        "speed" => "m/s",
        "length" | "gap" | "offset" => "m",
        "EI" => "N·m²",
        "mass_per_length" => "kg/m",
        "mass" => "kg",
        "stiffness" => "N/m",
        "damping" => "N·s/m",
        "load" => "N",
        _ => "",
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn lengths_in_millimetres_and_forces_in_kilonewtons() {
        assert_eq!(shown("m").scale, 1e3);
        assert_eq!(shown("m").density().label, "mm²/Hz");
        assert_eq!(shown("m").density().scale, 1e6);
        assert_eq!(shown("N·m").label, "kN·m");
        assert_eq!(shown("m/s^2").label, "m/s²");
        assert_eq!(shown("m/s^2").density().label, "(m/s²)²/Hz");
        assert_eq!(shown("m/s^2").scale, 1.0);
    }

    #[test]
    fn outputs_and_cases_in_words() {
        let p = json!({"outputs": [
            {"name": "mid_acc", "bridge_point": {"span": 2, "position": 0.5}, "quantity": "acceleration"},
            {"name": "c1", "contact_force": 1},
            {"name": "body", "dof": "vehicle2.body.bounce", "quantity": "acceleration"},
        ]});
        assert_eq!(
            output_title(&p, "mid_acc"),
            "mid_acc: acceleration at span 2, x/L = 0.5"
        );
        assert_eq!(output_title(&p, "c1"), "c1: contact force of wheelset 1");
        assert_eq!(
            output_title(&p, "body"),
            "body: acceleration of vehicle2 body bounce"
        );
        assert_eq!(output_title(&p, "other"), "other");
        let mut s = serde_json::Map::new();
        assert_eq!(case_label(&s), "base case");
        s.insert("speed".into(), json!(60));
        s.insert("moving_forces.hslm".into(), json!("A4"));
        let l = case_label(&s);
        assert!(
            l.contains("speed = 60 m/s") && l.contains("moving_forces.hslm = A4"),
            "{l}"
        );
    }
}
