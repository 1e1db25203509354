//! The coupled system of a study: the bridge (simply supported spans, a
//! continuous beam, or tabulated modes) and the vehicle running over it.

use std::f64::consts::PI;

use super::vehicle::vehicle;
use crate::model::{self, System, bridge::TabulatedShapes};
use crate::study::{self, StudyDoc, modes_file::ModeTable};

/// The bridge of a validated document: simply supported spans, a
/// continuous beam, or tabulated modes.
pub fn bridge(b: &study::Bridge) -> model::Bridge {
    if let Some(mf) = &b.modes_file {
        let resolved = mf
            .resolved
            .as_ref()
            .expect("study::load reads the modes file before resolution");
        let table = match study::modes_file::cached(&resolved.sha256) {
            Some(t) => t,
            None => {
                study::modes_file::read(std::path::Path::new(&resolved.path))
                    .expect("the modes file was read when the study was loaded")
                    .0
            }
        };
        let lengths: Vec<f64> = b.spans.iter().map(|s| s.length).collect();
        let shapes = tabulated_shapes(b, &table)
            .expect("the modes file is validated against the spans by case::check");
        let modes = mf
            .modes
            .iter()
            .enumerate()
            .map(|(i, m)| {
                model::Mode::global(
                    i + 1,
                    2.0 * PI * m.frequency_hz,
                    m.damping_ratio,
                    m.modal_mass,
                )
            })
            .collect();
        return model::Bridge::tabulated(&lengths, modes, shapes);
    }
    let spans: Vec<(f64, f64, f64, f64)> = b.spans.iter().map(study::Span::properties).collect();
    let n = b
        .modes_per_span
        .expect("modes_per_span is validated by study::load") as usize;
    if b.continuous {
        model::Bridge::continuous(&spans, n * spans.len())
    } else {
        model::Bridge::simply_supported(&spans, n)
    }
}

/// The mode shapes of a modes file laid over the bridge's spans; `Err` says
/// why the table does not fit them.
pub fn tabulated_shapes(b: &study::Bridge, table: &ModeTable) -> Result<TabulatedShapes, String> {
    let mut supports = vec![0.0];
    for s in &b.spans {
        supports.push(supports[supports.len() - 1] + s.length);
    }
    TabulatedShapes::new(table.x.clone(), table.columns.clone(), &supports)
}

/// The coupled system of a study document.
pub fn system(doc: &StudyDoc) -> System {
    let (vehicle, contacts) =
        vehicle(doc).expect("the vehicle is validated by case::check before resolution");
    System::with_contacts(
        vehicle,
        bridge(&doc.bridge),
        contacts,
        doc.speed,
        doc.gravity,
    )
}
