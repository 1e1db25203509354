//! `vbi-study status DIR`: what an output folder holds — the finished jobs
//! on record and whether their results verify, then per study the cases
//! of its manifest and whether each written file still has the hash the
//! manifest recorded.

use std::path::Path;

use super::checkpoint::{Checkpoints, JobState};
use super::hash::sha256_hex;
use super::layout;
use super::manifest::{self, CaseInfo, Manifest};
use crate::error::{Error, Result};

/// Prints the status of output folder `dir`, study by study as it reads them.
pub fn show(dir: &Path) -> Result<()> {
    if !dir.is_dir() {
        return Err(Error::Usage(format!(
            "{} is not an output folder (run `vbi-study run STUDY --out {}` first)",
            dir.display(),
            dir.display()
        )));
    }
    let reader = Checkpoints::inspect(&layout::vbi(dir));
    let records = reader.records();
    let corrupt: Vec<String> = records
        .iter()
        .filter_map(|r| match reader.state(&r.key) {
            JobState::Corrupt(why) => Some(format!("{} job {}: {why}", r.kind, r.labels)),
            _ => None,
        })
        .collect();
    println!(
        "{}: {} finished job(s) on record ({} in .vbi/jobs; `vbi-study clean` removes those no study uses), {} corrupt",
        dir.display(),
        records.len(),
        super::clean::size_text(super::clean::store_bytes(dir)),
        corrupt.len()
    );
    for c in &corrupt {
        println!("  corrupt (will be recomputed by the next run): {c}");
    }
    for study_dir in manifest::study_dirs(dir)? {
        let m = Manifest::read(&study_dir)?;
        println!(
            "\nstudy {} — {} case(s), finished {} by vbi-study {}",
            m.study.name,
            m.cases.len(),
            m.run.finished,
            m.program.version
        );
        for c in &m.cases {
            println!("  {}", case_line(&study_dir, c));
        }
    }
    Ok(())
}

/// `id: file state, …` of one case, with its warning count.
fn case_line(study_dir: &Path, c: &CaseInfo) -> String {
    let states: Vec<String> = c
        .files
        .iter()
        .map(|f| {
            let state = match std::fs::read(study_dir.join(&f.path)) {
                Err(_) => "MISSING",
                Ok(b) if sha256_hex(&b) != f.sha256 => "MODIFIED",
                Ok(_) => "ok",
            };
            let name = f.path.rsplit('/').next().unwrap_or(&f.path);
            format!("{name} {state}")
        })
        .collect();
    let warn = c.warnings.len();
    format!(
        "{}: {}{}",
        c.id,
        states.join(", "),
        if warn > 0 {
            format!(" ({warn} warning(s))")
        } else {
            String::new()
        }
    )
}
