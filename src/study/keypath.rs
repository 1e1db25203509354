//! Dotted key paths such as `bridge.spans[1].EI`.
//!
//! Errors print paths in one canonical form (`a.b[0].c`, 0-based indices);
//! sweep keys may also write indices as plain segments (`a.b.0.c`), which
//! [`KeyPath::parse`] accepts as well.

use std::fmt;

/// One step of a key path.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub enum Seg {
    /// A mapping key.
    Key(String),
    /// A 0-based list index.
    Index(usize),
}

/// A path from the document root to one node.
#[derive(Debug, Clone, PartialEq, Eq, Hash, Default)]
pub struct KeyPath(pub Vec<Seg>);

impl KeyPath {
    /// The empty path (the whole document).
    pub fn root() -> Self {
        KeyPath(Vec::new())
    }

    /// This path extended by a mapping key.
    pub fn key(&self, key: &str) -> Self {
        let mut segs = self.0.clone();
        segs.push(Seg::Key(key.to_owned()));
        KeyPath(segs)
    }

    /// This path extended by a list index.
    pub fn index(&self, index: usize) -> Self {
        let mut segs = self.0.clone();
        segs.push(Seg::Index(index));
        KeyPath(segs)
    }

    /// Whether `self` is `other` or lies inside it.
    pub fn starts_with(&self, other: &KeyPath) -> bool {
        self.0.starts_with(&other.0)
    }

    /// Parses `a.b[0].c` or `a.b.0.c`. Returns why when the text is not a path.
    pub fn parse(text: &str) -> Result<Self, String> {
        if text.is_empty() {
            return Err("the key is empty".into());
        }
        let mut segs = Vec::new();
        for piece in text.split('.') {
            parse_piece(piece, &mut segs)
                .map_err(|why| format!("`{text}` is not a dotted key path: {why}"))?;
        }
        Ok(KeyPath(segs))
    }
}

/// The path of a key written as a literal in the code (`path("track.file")`).
/// A malformed literal is a bug, not user input, so it falls back to the
/// root rather than panic.
pub fn path(text: &str) -> KeyPath {
    KeyPath::parse(text).unwrap_or_default()
}

/// Parses one dot-separated piece: `name`, `name[0][1]` or `0`.
fn parse_piece(piece: &str, segs: &mut Vec<Seg>) -> Result<(), String> {
    let (name, mut rest) = match piece.find('[') {
        Some(i) => (&piece[..i], &piece[i..]),
        None => (piece, ""),
    };
    if name.is_empty() && rest.is_empty() {
        return Err(
            "it has an empty segment (two dots in a row, or a leading/trailing dot)".into(),
        );
    }
    if !name.is_empty() {
        segs.push(match name.parse::<usize>() {
            Ok(i) if name.bytes().all(|b| b.is_ascii_digit()) => Seg::Index(i),
            _ => Seg::Key(name.to_owned()),
        });
    }
    while !rest.is_empty() {
        let close = rest
            .find(']')
            .ok_or_else(|| format!("`{piece}` has an unclosed `[`"))?;
        let inner = &rest[1..close];
        let index = inner
            .parse::<usize>()
            .map_err(|_| format!("`[{inner}]` is not a list index (0, 1, 2, …)"))?;
        segs.push(Seg::Index(index));
        rest = &rest[close + 1..];
        if !rest.is_empty() && !rest.starts_with('[') {
            return Err(format!("unexpected `{rest}` after `]`"));
        }
    }
    Ok(())
}

impl fmt::Display for KeyPath {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, seg) in self.0.iter().enumerate() {
            match seg {
                Seg::Key(k) if i == 0 => write!(f, "{k}")?,
                Seg::Key(k) => write!(f, ".{k}")?,
                Seg::Index(n) => write!(f, "[{n}]")?,
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn both_index_spellings_parse_to_the_same_path() {
        let a = KeyPath::parse("bridge.spans[1].EI");
        let b = KeyPath::parse("bridge.spans.1.EI");
        assert_eq!(a, b);
        assert_eq!(
            a.map(|p| p.to_string()),
            Ok("bridge.spans[1].EI".to_owned())
        );
    }

    #[test]
    fn bad_paths_are_refused_with_a_reason() {
        for bad in ["", "a..b", ".a", "a.", "a[x]", "a[1", "a[1]b"] {
            assert!(KeyPath::parse(bad).is_err(), "{bad:?} should be refused");
        }
    }

    #[test]
    fn display_and_prefix() {
        let p = KeyPath::root().key("outputs").index(3).key("name");
        assert_eq!(p.to_string(), "outputs[3].name");
        assert!(p.starts_with(&KeyPath::root().key("outputs")));
        assert!(!KeyPath::root().key("outputs").starts_with(&p));
    }
}
