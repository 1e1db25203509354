//! [`parse`]: a study's text into the typed document, or a located,
//! explained error.
//!
//! The parser knows the line and column of what it refused but not the key
//! path; the location index ([`super::locate`]) supplies it, and the schema
//! ([`super::schema`]) says what would have been valid there.

use std::path::Path;

use serde_saphyr::Error as YamlError;

use super::error::{Problem, StudyError};
use super::format::StudyDoc;
use super::keypath::KeyPath;
use super::locate::{LocationIndex, Pos};
use super::schema;
use super::yaml::{MAX_ALIAS_REPLAY, MAX_DEPTH, parser_options};

/// Parses the text into the typed document.
pub fn parse(path: &Path, text: &str) -> Result<StudyDoc, StudyError> {
    serde_saphyr::from_str_with_options::<StudyDoc>(text, parser_options(false))
        .map_err(|err| parse_error(path, text, &err))
}

/// Turns a serde-saphyr error into a located, explained [`StudyError::Parse`].
///
/// When the typed parse fails on a type mismatch but the text is not even
/// well-formed YAML, the YAML error is the root cause (a missing `}` makes the
/// next line part of a number) and is reported instead.
fn parse_error(path: &Path, text: &str, typed: &YamlError) -> StudyError {
    let (err, index) = match LocationIndex::try_build(text) {
        Ok(index) => (typed, index),
        Err(yaml) if is_type_mismatch(innermost(typed)) => {
            return located_error(path, text, &yaml, &LocationIndex::default());
        }
        Err(_) => (typed, LocationIndex::default()),
    };
    located_error(path, text, err, &index)
}

/// Errors about the study format (as opposed to YAML syntax or limits).
fn is_type_mismatch(err: &YamlError) -> bool {
    matches!(
        err,
        YamlError::InvalidScalar { .. }
            | YamlError::SerdeInvalidType { .. }
            | YamlError::SerdeInvalidValue { .. }
            | YamlError::SerdeInvalidLength { .. }
            | YamlError::SerdeUnknownVariant { .. }
            | YamlError::SerdeUnknownField { .. }
            | YamlError::SerdeMissingField { .. }
            | YamlError::Unexpected { .. }
            | YamlError::NullIntoString { .. }
            | YamlError::Message { .. }
    )
}

fn located_error(path: &Path, text: &str, err: &YamlError, index: &LocationIndex) -> StudyError {
    let inner = innermost(err);
    let pos = err
        .location()
        .filter(|l| l.line() > 0)
        .map(|l| (l.line(), l.column()));
    let key = pos.and_then(|p| key_of_error(inner, p, index));
    let message = match inner {
        YamlError::Eof { .. } if text.lines().all(is_blank_or_comment) => format!(
            "the file has no YAML content; a study needs at least the keys {}",
            schema::required_top_level_keys().join(", ")
        ),
        _ => serde_saphyr::MessageFormatter::format_message(
            &serde_saphyr::UserMessageFormatter,
            inner,
        )
        .into_owned(),
    };
    let help = help_for(inner, key.as_ref());
    StudyError::Parse {
        path: path.to_owned(),
        problem: Box::new(Problem {
            key: key.map(|k| k.to_string()).unwrap_or_default(),
            line: pos.map(|p| p.0),
            column: pos.map(|p| p.1),
            message: match help {
                Some(help) => format!("{message}; {help}"),
                None => message,
            },
        }),
        snippet: snippet(path, err),
    }
}

/// The error behind snippet and alias wrappers.
fn innermost(mut err: &YamlError) -> &YamlError {
    loop {
        match err {
            YamlError::WithSnippet { error, .. } | YamlError::AliasError { error, .. } => {
                err = error;
            }
            other => return other,
        }
    }
}

/// The key path an error is about. A missing key is reported at the start of
/// the mapping that lacks it, so its path is that mapping's path plus the key.
fn key_of_error(err: &YamlError, pos: Pos, index: &LocationIndex) -> Option<KeyPath> {
    match err {
        YamlError::SerdeMissingField { field, .. } => {
            index.mapping_at(pos).map(|mapping| mapping.key(field))
        }
        _ => index.path_at(pos),
    }
}

/// A hint on what would be valid, from the schema where it knows.
fn help_for(err: &YamlError, key: Option<&KeyPath>) -> Option<String> {
    let node = key.and_then(|k| schema::node_at(k).ok());
    let described = |verb: &str| {
        node.map(|n| {
            let what = n.description().map(|d| format!(" ({})", first_sentence(d)));
            format!("{verb} {}{}", n.expected(), what.unwrap_or_default())
        })
    };
    match err {
        YamlError::SerdeMissingField { field, .. } => described(&format!("add `{field}`:")),
        YamlError::InvalidScalar { .. }
        | YamlError::SerdeInvalidType { .. }
        | YamlError::SerdeInvalidValue { .. }
        | YamlError::NullIntoString { .. }
        | YamlError::Unexpected { .. } => described("expected"),
        YamlError::NonFiniteFloat { .. } => Some("sweep values must be finite numbers".into()),
        YamlError::AliasReplayLimitExceeded { .. }
        | YamlError::AliasExpansionLimitExceeded { .. }
        | YamlError::AliasReplayStackDepthExceeded { .. } => Some(format!(
            "YAML aliases in this file expand to more than {MAX_ALIAS_REPLAY} nodes \
             (an alias bomb?); a study file needs few or no aliases"
        )),
        YamlError::Budget {
            breach: serde_saphyr::budget::BudgetBreach::Documents { .. },
            ..
        } => Some("a study file holds exactly one YAML document; remove the `---` separator and what follows".into()),
        YamlError::Budget { .. } => Some(format!(
            "study files are limited to {MAX_DEPTH} levels of nesting, 1 document and a few \
             thousand nodes"
        )),
        _ => None,
    }
}

fn is_blank_or_comment(line: &str) -> bool {
    let line = line.trim();
    line.is_empty() || line.starts_with('#')
}

fn first_sentence(text: &str) -> String {
    let flat = text.replace('\n', " ");
    match flat.find(". ") {
        Some(i) => flat[..i].to_owned(),
        None => flat.trim_end_matches('.').to_owned(),
    }
}

/// The parser's rendering of the offending lines, without its first line
/// (which repeats the message that the problem line already gives).
fn snippet(path: &Path, err: &YamlError) -> Option<String> {
    if !matches!(err, YamlError::WithSnippet { .. }) {
        return None;
    }
    let name = path.display().to_string();
    let options = serde_saphyr::render_options! {
        formatter: &serde_saphyr::UserMessageFormatter,
        source_name: Some(name.as_str()),
    };
    let rendered = err.render_with_options(options);
    let body = match rendered.split_once('\n') {
        Some((first, rest)) if first.starts_with("error:") => rest,
        _ => rendered.as_str(),
    };
    // Without a source window the renderer only repeats the message.
    Some(body.trim_end().to_owned()).filter(|s| s.contains("-->"))
}
