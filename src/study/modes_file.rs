//! The CSV file of tabulated bridge modes (`bridge.modes_file.file`): read
//! once by the loader, kept by content hash so that every case of a sweep and
//! the model builder use the same parsed table.

use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use super::file_cache::FileCache;
use super::format::ModesFile;

/// The numbers of a modes file: `x` and one column per mode.
#[derive(Debug, Clone, PartialEq)]
pub struct ModeTable {
    pub x: Vec<f64>,
    /// `columns[m][i]`: mode `m` at `x[i]`.
    pub columns: Vec<Vec<f64>>,
}

/// Largest modes file read (a 1 cm table of a 1 km bridge with 50 modes is ~60 MB).
pub const MAX_BYTES: u64 = 256 << 20;

static CACHE: FileCache<ModeTable> = FileCache::new();

/// `file` relative to the folder of `study`.
pub fn locate(study: &Path, file: &str) -> PathBuf {
    let p = Path::new(file);
    if p.is_absolute() {
        p.to_owned()
    } else {
        study.parent().unwrap_or(Path::new(".")).join(p)
    }
}

/// Reads and parses `path`; returns the table and the file's SHA-256. The
/// message of an error names the file (and the line) and what is wrong.
pub fn read(path: &Path) -> Result<(Arc<ModeTable>, String), String> {
    let shown = path.display();
    let meta = std::fs::metadata(path).map_err(|e| format!("cannot read {shown}: {e}"))?;
    if meta.len() > MAX_BYTES {
        return Err(format!(
            "{shown} is {} bytes, more than the limit of {MAX_BYTES}",
            meta.len()
        ));
    }
    let bytes = std::fs::read(path).map_err(|e| format!("cannot read {shown}: {e}"))?;
    let sha = hex::encode(Sha256::digest(&bytes));
    if let Some(t) = cached(&sha) {
        return Ok((t, sha));
    }
    let text = String::from_utf8(bytes).map_err(|_| format!("{shown} is not UTF-8 text"))?;
    let table = Arc::new(parse(&text).map_err(|e| format!("{shown}:{e}"))?);
    CACHE.insert(&sha, table.clone());
    Ok((table, sha))
}

/// The table of a file already read, by its SHA-256.
pub fn cached(sha256: &str) -> Option<Arc<ModeTable>> {
    CACHE.get(sha256)
}

/// The table the loader read for `mf`, if it could read it.
pub fn loaded(mf: &ModesFile) -> Option<Arc<ModeTable>> {
    mf.resolved.as_ref().and_then(|r| cached(&r.sha256))
}

/// Parses the CSV text; errors start with `line:`.
pub fn parse(text: &str) -> Result<ModeTable, String> {
    let mut rows = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim()))
        .filter(|(_, l)| !l.is_empty() && !l.starts_with('#'));
    let Some((hline, header)) = rows.next() else {
        return Err(
            "1: the file is empty; it needs a header row `x, mode1, …` and data rows".into(),
        );
    };
    let width = header.split(',').count();
    if width < 2 {
        return Err(format!(
            "{hline}: the header `{header}` has one column; it needs x and at least one mode"
        ));
    }
    if header
        .split(',')
        .next()
        .is_some_and(|h| h.trim().parse::<f64>().is_ok())
    {
        return Err(format!(
            "{hline}: the first row is numbers; the file needs a header row (e.g. `x,mode1,mode2`)"
        ));
    }
    let mut table = ModeTable {
        x: Vec::new(),
        columns: vec![Vec::new(); width - 1],
    };
    for (line, row) in rows {
        let cells: Vec<&str> = row.split(',').map(str::trim).collect();
        if cells.len() != width {
            return Err(format!(
                "{line}: {} columns, but the header has {width}",
                cells.len()
            ));
        }
        for (c, cell) in cells.iter().enumerate() {
            let v: f64 = cell
                .parse()
                .ok()
                .filter(|v: &f64| v.is_finite())
                .ok_or_else(|| {
                    format!("{line}: column {} is `{cell}`, not a finite number", c + 1)
                })?;
            if c == 0 {
                table.x.push(v);
            } else {
                table.columns[c - 1].push(v);
            }
        }
    }
    if table.x.len() < 2 {
        return Err(format!("{hline}: the file needs at least two data rows"));
    }
    Ok(table)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_with_comments_and_reports_lines() {
        let t = parse("# from FE\nx,phi1,phi2\n0,0,0\n\n15,1,0.5\n30,0,0\n").unwrap();
        assert_eq!(t.x, vec![0.0, 15.0, 30.0]);
        assert_eq!(t.columns[1], vec![0.0, 0.5, 0.0]);
        assert!(
            parse("x,a\n0,0\n1,nan\n")
                .unwrap_err()
                .starts_with("3: column 2 is `nan`")
        );
        assert!(
            parse("x,a\n0,0,1\n")
                .unwrap_err()
                .starts_with("2: 3 columns")
        );
        assert!(
            parse("0,1\n1,2\n")
                .unwrap_err()
                .contains("needs a header row")
        );
        assert!(parse("x\n0\n").unwrap_err().contains("has one column"));
        assert!(parse("").unwrap_err().contains("empty"));
    }
}
