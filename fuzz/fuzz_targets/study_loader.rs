//! Fuzzes the study loader: any bytes must give a study or an error, never a
//! panic, a hang or unbounded memory. Run from the project root with
//! `cargo fuzz run study_loader -- -max_total_time=60` (see docs/validation.md, "Fuzzing").
#![no_main]

use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    if let Ok(study) = vbi_study::case::load_bytes(Path::new("fuzz.yaml"), data.to_vec()) {
        let _ = vbi_study::case::expand(&study, 1000);
    }
});
