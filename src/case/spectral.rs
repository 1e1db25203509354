//! A random (spectral) case resolved into model objects: the system, the
//! time schedule, the frequency grid, the method, the track spectrum and the
//! Monte Carlo run — everything one solve needs. Pure: no I/O.

use std::f64::consts::PI;

use super::outputs::{NamedOutput, outputs};
use super::system::system;
use crate::model::{Observable, System};
use crate::solve::{Method, Schedule, TimeGrid, step_rule};
use crate::stats::{FrequencyGrid, Spacing};
use crate::study::{self, StudyDoc};
use crate::track::samples::Components;
use crate::track::{
    FraSpectrum, GermanSpectrum, Iso8608Spectrum, SncfSpectrum, TableSpectrum, TrackSpectrum,
};

/// Everything a solve of one case needs.
#[derive(Debug, Clone)]
pub struct ResolvedCase {
    pub system: System,
    pub schedule: Schedule,
    pub freqs: FrequencyGrid,
    pub outputs: Vec<NamedOutput>,
    pub method: Method,
    /// Error instead of warning when the perturbation series diverges.
    pub strict: bool,
    pub spectrum: TrackSpectrum,
    pub bounds_sigma: f64,
    /// The EPSD is written every `epsd_stride` output steps.
    pub epsd_stride: usize,
    /// The Monte Carlo run of the case, when the study asks for one.
    pub monte_carlo: Option<MonteCarlo>,
    /// What the user should know before the work starts.
    pub warnings: Vec<String>,
}

/// A resolved `monte_carlo` block.
#[derive(Debug, Clone)]
pub struct MonteCarlo {
    pub samples: u64,
    pub seed: u64,
    pub run_in: f64,
    /// The irregularity's cosine components over the study's band.
    pub components: Components,
}

impl ResolvedCase {
    /// Output-grid indices at which the EPSD is written.
    pub fn epsd_times(&self) -> Vec<usize> {
        (0..self.schedule.grid.len())
            .step_by(self.epsd_stride)
            .collect()
    }

    pub fn observables(&self) -> Vec<Observable> {
        self.outputs.iter().map(|o| o.observable.clone()).collect()
    }

    /// Each output's frequency weighting.
    pub fn weightings(&self) -> Vec<Option<crate::comfort::Weighting>> {
        self.outputs.iter().map(|o| o.weighting).collect()
    }
}

/// The spectrum of a validated `track` block (its table attached by `study::load`).
pub fn spectrum(t: &study::Track) -> TrackSpectrum {
    let k = t.safety_factor;
    let name = match &t.class {
        Some(study::TrackClass::Name(n)) => n.as_str(),
        _ => "",
    };
    match t
        .spectrum
        .expect("a spectral study's track has `spectrum`, validated by study::load")
    {
        study::Spectrum::Fra => {
            let class = match t.class {
                Some(study::TrackClass::Number(n)) => n,
                _ => 0,
            };
            TrackSpectrum::Fra(
                FraSpectrum::class(class, k).expect("track.class is validated to 1..=6"),
            )
        }
        study::Spectrum::GermanLow => TrackSpectrum::German(GermanSpectrum::new(false, k)),
        study::Spectrum::GermanHigh => TrackSpectrum::German(GermanSpectrum::new(true, k)),
        study::Spectrum::Sncf => TrackSpectrum::Sncf(SncfSpectrum::new(name == "poor", k)),
        study::Spectrum::Iso8608 => TrackSpectrum::Iso8608(
            Iso8608Spectrum::class(name, k).expect("track.class is validated to A..H"),
        ),
        study::Spectrum::Table => {
            let t = t
                .table
                .as_ref()
                .expect("study::load attaches the table of a table spectrum");
            TrackSpectrum::Table(TableSpectrum::new(k, &t.omega, &t.psd))
        }
    }
}

/// Resolves a validated case document.
pub fn resolve(doc: &StudyDoc) -> ResolvedCase {
    let system = system(doc);
    let grid = TimeGrid::new(doc.time.end, doc.time.step);
    let rate = step_rule::fastest_motion(&system, &grid, doc.frequency().max_hz);
    let auto = step_rule::substeps_for(rate, grid.step);
    let mut warnings = Vec::new();
    let substeps = match doc.solver().substeps {
        Some(n) => {
            let n = n as usize;
            if n < auto {
                warnings.push(format!(
                    "solver.substeps = {n} gives ω_max·h = {:.2} for the bound of the fastest motion \
                     ({:.1} Hz); the accuracy rule needs {auto} substeps (ω_max·h ≤ {}), and RK4 \
                     turns unstable once |λ|·h passes 2.8",
                    rate * doc.time.step / n as f64,
                    rate / (2.0 * PI),
                    step_rule::THETA
                ));
            }
            n
        }
        None => auto,
    };
    let schedule = Schedule::new(grid, substeps, &system.crossing_times(grid.end()));
    let spacing = match doc.frequency().spacing {
        study::Spacing::Linear => Spacing::Linear,
        study::Spacing::Log => Spacing::Log,
    };
    let freqs = FrequencyGrid::new(
        doc.frequency().min_hz,
        doc.frequency().max_hz,
        doc.frequency().points as usize,
        spacing,
    );
    let method = match doc.solver().method {
        study::Method::Exact => Method::Exact,
        study::Method::Perturbation => Method::Perturbation {
            order: doc.solver().order as usize,
        },
    };
    let spectrum = spectrum(doc.track());
    let epsd_stride = ((doc.epsd_every() / doc.time.step).round() as usize).max(1);
    let outputs = outputs(doc, &system);
    let monte_carlo = doc.monte_carlo.as_ref().map(|m| MonteCarlo {
        samples: u64::from(m.samples),
        seed: m.seed,
        run_in: m.run_in,
        components: Components::new(
            2.0 * PI * doc.frequency().min_hz / doc.speed,
            2.0 * PI * doc.frequency().max_hz / doc.speed,
            m.components as usize,
            |w| spectrum.spatial(w),
        ),
    });
    ResolvedCase {
        warnings,
        monte_carlo,
        system,
        schedule,
        freqs,
        outputs,
        method,
        strict: doc.solver().strict,
        spectrum,
        bounds_sigma: doc.bounds_sigma,
        epsd_stride,
    }
}
