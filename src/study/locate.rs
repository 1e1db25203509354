//! Where each key of a study file is: key path ↔ line and column.
//!
//! serde-saphyr reports the line and column of an error but not the key path,
//! and physics problems found after parsing know the key path but not the line.
//! This index bridges both: it re-reads the same text into a tree of spanned
//! nodes (no typed target, so it succeeds whenever the YAML itself is well
//! formed) and flattens it into entries in document order.

use std::fmt;

use serde::Deserialize;
use serde::de::{self, Deserializer, IgnoredAny, MapAccess, SeqAccess, Visitor};
use serde_saphyr::Spanned;

use super::keypath::KeyPath;

/// A 1-based (line, column) position.
pub type Pos = (u64, u64);

/// One node of the file: its path, where its key starts and where its value starts.
#[derive(Debug, Clone)]
struct Entry {
    path: KeyPath,
    key: Pos,
    value: Pos,
    is_map: bool,
}

/// Key paths of a parsed file with their positions.
#[derive(Debug, Clone, Default)]
pub struct LocationIndex {
    entries: Vec<Entry>,
}

impl LocationIndex {
    /// Builds the index, or an empty one when the text is not well-formed YAML
    /// (then the parser's own error has the position).
    pub fn build(text: &str) -> Self {
        Self::try_build(text).unwrap_or_default()
    }

    /// Builds the index, or returns the YAML-level error (syntax, limits) that
    /// prevents it; that error is independent of the study format.
    pub fn try_build(text: &str) -> Result<Self, serde_saphyr::Error> {
        let options = super::yaml::parser_options(true);
        let root = serde_saphyr::from_str_with_options::<Spanned<Node>>(text, options)?;
        let mut entries = Vec::new();
        let pos = to_pos(&root.referenced);
        flatten(KeyPath::root(), pos, &root, &mut entries);
        Ok(LocationIndex { entries })
    }

    /// Position of the value at `path`, or of its nearest ancestor present in
    /// the file (a defaulted key has no line of its own).
    pub fn position_of(&self, path: &KeyPath) -> Option<Pos> {
        let mut segs = path.0.clone();
        loop {
            let probe = KeyPath(segs.clone());
            if let Some(e) = self.entries.iter().find(|e| e.path == probe) {
                return Some(if segs.is_empty() { e.value } else { e.key });
            }
            segs.pop()?;
        }
    }

    /// The key path an error at `pos` is about: the last key starting at or
    /// before it.
    pub fn path_at(&self, pos: Pos) -> Option<KeyPath> {
        self.entries
            .iter()
            .filter(|e| e.key <= pos)
            .max_by_key(|e| e.key)
            .map(|e| e.path.clone())
    }

    /// The mapping whose value starts at `pos` (serde reports a missing key
    /// at the start of the mapping that lacks it); the innermost one wins.
    pub fn mapping_at(&self, pos: Pos) -> Option<KeyPath> {
        self.entries
            .iter()
            .filter(|e| e.is_map && e.value == pos)
            .max_by_key(|e| e.path.0.len())
            .map(|e| e.path.clone())
    }
}

fn to_pos(location: &serde_saphyr::Location) -> Pos {
    (location.line(), location.column())
}

fn flatten(path: KeyPath, key: Pos, node: &Spanned<Node>, out: &mut Vec<Entry>) {
    out.push(Entry {
        path: path.clone(),
        key,
        value: to_pos(&node.referenced),
        is_map: matches!(node.value, Node::Map(_)),
    });
    match &node.value {
        Node::Map(pairs) => {
            for (k, v) in pairs {
                flatten(path.key(&k.value), to_pos(&k.referenced), v, out);
            }
        }
        Node::Seq(items) => {
            for (i, v) in items.iter().enumerate() {
                flatten(path.index(i), to_pos(&v.referenced), v, out);
            }
        }
        Node::Leaf => {}
    }
}

/// An untyped YAML node that keeps positions of keys and values.
#[derive(Debug)]
enum Node {
    Map(Vec<(Spanned<String>, Spanned<Node>)>),
    Seq(Vec<Spanned<Node>>),
    Leaf,
}

impl<'de> Deserialize<'de> for Node {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        deserializer.deserialize_any(NodeVisitor)
    }
}

struct NodeVisitor;

impl<'de> Visitor<'de> for NodeVisitor {
    type Value = Node;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("any YAML node")
    }

    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Node, A::Error> {
        let mut pairs = Vec::new();
        while let Some(key) = map.next_key::<Spanned<KeyText>>()? {
            let value = map.next_value::<Spanned<Node>>()?;
            let key = Spanned::new(key.value.0, key.referenced, key.defined);
            pairs.push((key, value));
        }
        Ok(Node::Map(pairs))
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Node, A::Error> {
        let mut items = Vec::new();
        while let Some(item) = seq.next_element::<Spanned<Node>>()? {
            items.push(item);
        }
        Ok(Node::Seq(items))
    }

    fn visit_bool<E: de::Error>(self, _: bool) -> Result<Node, E> {
        Ok(Node::Leaf)
    }
    fn visit_i64<E: de::Error>(self, _: i64) -> Result<Node, E> {
        Ok(Node::Leaf)
    }
    fn visit_u64<E: de::Error>(self, _: u64) -> Result<Node, E> {
        Ok(Node::Leaf)
    }
    fn visit_i128<E: de::Error>(self, _: i128) -> Result<Node, E> {
        Ok(Node::Leaf)
    }
    fn visit_u128<E: de::Error>(self, _: u128) -> Result<Node, E> {
        Ok(Node::Leaf)
    }
    fn visit_f64<E: de::Error>(self, _: f64) -> Result<Node, E> {
        Ok(Node::Leaf)
    }
    fn visit_str<E: de::Error>(self, _: &str) -> Result<Node, E> {
        Ok(Node::Leaf)
    }
    fn visit_bytes<E: de::Error>(self, _: &[u8]) -> Result<Node, E> {
        Ok(Node::Leaf)
    }
    fn visit_unit<E: de::Error>(self) -> Result<Node, E> {
        Ok(Node::Leaf)
    }
    fn visit_none<E: de::Error>(self) -> Result<Node, E> {
        Ok(Node::Leaf)
    }
    fn visit_some<D: Deserializer<'de>>(self, d: D) -> Result<Node, D::Error> {
        d.deserialize_any(NodeVisitor)
    }
    fn visit_enum<A: de::EnumAccess<'de>>(self, data: A) -> Result<Node, A::Error> {
        // Tagged nodes: keep the position, not the tag's payload.
        let (IgnoredAny, variant) = data.variant::<IgnoredAny>()?;
        de::VariantAccess::newtype_variant::<IgnoredAny>(variant)?;
        Ok(Node::Leaf)
    }
}

/// A mapping key as text, whatever its YAML type (`1: x` has key "1").
struct KeyText(String);

impl<'de> Deserialize<'de> for KeyText {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        deserializer.deserialize_any(KeyTextVisitor)
    }
}

struct KeyTextVisitor;

impl<'de> Visitor<'de> for KeyTextVisitor {
    type Value = KeyText;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a mapping key")
    }
    fn visit_str<E: de::Error>(self, v: &str) -> Result<KeyText, E> {
        Ok(KeyText(v.to_owned()))
    }
    fn visit_bool<E: de::Error>(self, v: bool) -> Result<KeyText, E> {
        Ok(KeyText(v.to_string()))
    }
    fn visit_i64<E: de::Error>(self, v: i64) -> Result<KeyText, E> {
        Ok(KeyText(v.to_string()))
    }
    fn visit_u64<E: de::Error>(self, v: u64) -> Result<KeyText, E> {
        Ok(KeyText(v.to_string()))
    }
    fn visit_i128<E: de::Error>(self, v: i128) -> Result<KeyText, E> {
        Ok(KeyText(v.to_string()))
    }
    fn visit_u128<E: de::Error>(self, v: u128) -> Result<KeyText, E> {
        Ok(KeyText(v.to_string()))
    }
    fn visit_f64<E: de::Error>(self, v: f64) -> Result<KeyText, E> {
        Ok(KeyText(v.to_string()))
    }
    fn visit_unit<E: de::Error>(self) -> Result<KeyText, E> {
        Ok(KeyText("null".into()))
    }
    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<KeyText, A::Error> {
        while map.next_entry::<IgnoredAny, IgnoredAny>()?.is_some() {}
        Ok(KeyText("{…}".into()))
    }
    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<KeyText, A::Error> {
        while seq.next_element::<IgnoredAny>()?.is_some() {}
        Ok(KeyText("[…]".into()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const TEXT: &str = "# comment\nname: a\nbridge:\n  spans:\n    - {length: 30, EI: 2}\n    - length: 31\n      EI: x\n  modes_per_span: 5\n";

    fn path(p: &str) -> KeyPath {
        match KeyPath::parse(p) {
            Ok(p) => p,
            Err(e) => panic!("{e}"),
        }
    }

    #[test]
    fn positions_of_keys_flow_and_block() {
        let index = LocationIndex::build(TEXT);
        assert_eq!(index.position_of(&path("name")), Some((2, 1)));
        assert_eq!(
            index.position_of(&path("bridge.spans[0].EI")),
            Some((5, 20))
        );
        assert_eq!(index.position_of(&path("bridge.spans[1].EI")), Some((7, 7)));
        // A key absent from the file falls back to its nearest ancestor.
        assert_eq!(
            index.position_of(&path("bridge.spans[1].damping_ratio")),
            Some((6, 7))
        );
    }

    #[test]
    fn error_positions_map_back_to_paths() {
        let index = LocationIndex::build(TEXT);
        assert_eq!(index.path_at((7, 11)), Some(path("bridge.spans[1].EI")));
        assert_eq!(index.path_at((5, 24)), Some(path("bridge.spans[0].EI")));
        assert_eq!(index.mapping_at((6, 7)), Some(path("bridge.spans[1]")));
        assert_eq!(index.mapping_at((2, 1)), Some(KeyPath::root()));
    }

    #[test]
    fn malformed_yaml_gives_an_empty_index() {
        let index = LocationIndex::build("a: [1, 2\n");
        assert_eq!(index.path_at((1, 5)), None);
    }
}
