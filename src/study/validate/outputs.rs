//! The outputs: unique names, exactly one target each, bridge points on a
//! span, reactions of a support, internal forces of a bridge whose
//! stiffness is known. Which DOFs and wheelsets exist depends on the built
//! vehicle and is checked in `case::check`.

use super::super::format::{Quantity, StudyDoc};
use super::super::keypath::{KeyPath, path};
use super::super::number::format_number as num;
use super::checker::Checker;

impl Checker {
    pub(super) fn outputs(&mut self, doc: &StudyDoc) {
        if doc.outputs.is_empty() {
            self.fail(path("outputs"), "the study needs at least one output");
        }
        let spans = doc.bridge.spans.len();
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
            if let Some(k) = out.support_reaction
                && !(1..=spans + 1).contains(&(k as usize))
            {
                self.fail(
                    at.key("support_reaction"),
                    format!(
                        "output `{}`: support {k} does not exist; supports are numbered 1 \
                         (at x = 0) to {} (the bridge's end)",
                        out.name,
                        spans + 1
                    ),
                );
            }
            if let Some(w) = out.weighting
                && out.quantity != Some(Quantity::Acceleration)
            {
                self.fail(
                    at.key("weighting"),
                    format!(
                        "output `{}`: `weighting: {}` weights an acceleration; it needs \
                         `quantity: acceleration` on a `dof` or `bridge_point`",
                        out.name,
                        w.name()
                    ),
                );
            }
            let force =
                out.support_reaction.is_some() || out.quantity.is_some_and(|q| !q.is_kinematic());
            if force && doc.bridge.modes_file.is_some() {
                let key = if out.support_reaction.is_some() {
                    "support_reaction"
                } else {
                    "quantity"
                };
                self.fail(
                    at.key(key),
                    format!(
                        "output `{}`: internal forces need the bridge's bending stiffness and \
                         its supports' static system, which `bridge.modes_file` does not give \
                         (its shapes have no curvature); use analytic spans (simply supported, \
                         or `continuous: true`) or report displacement, velocity or \
                         acceleration",
                        out.name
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
}
