//! The study-file format: serde + JSON-Schema types for exactly the keys a
//! study file may hold. These types are the format's definition: the
//! committed `schemas/study.schema.json` is generated from them
//! (`vbi-study schema`), and `studies/` holds worked examples.
//!
//! Every struct denies unknown keys, so a typo is an error and not a silently
//! ignored setting. Doc comments on fields become the descriptions in
//! `schemas/study.schema.json`, which editors show as hover help; keep the
//! units in them. Physical constraints that a schema can express are added as
//! `minimum`/`maximum` so editors flag them early, but the authoritative
//! checks (which collect every problem at once) live in `validate/`.

use std::borrow::Cow;
use std::fmt;

use schemars::{JsonSchema, Schema, SchemaGenerator, json_schema};
use serde::de::{MapAccess, Visitor};
use serde::ser::SerializeMap;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// A vbi-study study file: one train–bridge random-vibration analysis (plus an
/// optional sweep over its parameters). SI units throughout.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct StudyDoc {
    /// Study name, `[a-z0-9_-]+`; names the output folder.
    #[schemars(regex(pattern = r"^[a-z0-9_-]+$"))]
    pub name: String,
    /// Free-text description of the study.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub description: Option<String>,
    /// The bridge: simply supported spans laid end to end.
    pub bridge: Bridge,
    /// The 10-DOF vehicle (body, two bogies, four wheelsets). Give exactly one of
    /// `vehicle` and `train`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub vehicle: Option<Vehicle>,
    /// A train: vehicles in running order (library presets or explicit four-axle
    /// vehicles), instead of `vehicle`. DOFs are named `vehicleK.<dof>` (K from 1),
    /// wheelsets numbered 1 (leading) to the last of the train.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schemars(length(min = 1))]
    pub train: Option<Vec<TrainEntry>>,
    /// Constant moving forces instead of a vehicle (no vehicle dynamics): an EN 1991-2
    /// HSLM-A train or a list of axles, for the deterministic dynamic check. Such a study
    /// has no `vehicle`/`train`, `track`, `frequency`, `solver`, `epsd`, `monte_carlo` or
    /// `checks`, and writes `history.parquet` and `peaks.parquet`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub moving_forces: Option<MovingForces>,
    /// Constant vehicle speed, m/s.
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub speed: f64,
    /// Gravitational acceleration for the static wheel loads, m/s² (default 9.81).
    #[serde(default = "default_gravity")]
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub gravity: f64,
    /// Track irregularity: a spectrum (random analysis) or a measured profile
    /// (deterministic time history). Required except with `moving_forces`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub track: Option<Track>,
    /// The analysis band and its frequency grid. Required for a spectrum; not with
    /// `moving_forces` or `track.profile`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub frequency: Option<Frequency>,
    /// The output time grid; t = 0 when the leading wheelset enters span 1.
    pub time: Time,
    /// How the time-dependent FRFs are computed. Required for a spectrum; not with
    /// `moving_forces` or `track.profile`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub solver: Option<Solver>,
    /// Bounds are mean ∓ bounds_sigma·σ (dimensionless, default 3).
    #[serde(default = "default_bounds_sigma")]
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub bounds_sigma: f64,
    /// The responses to report; each has exactly one of `dof`, `bridge_point`, `contact_force`.
    #[schemars(length(min = 1))]
    pub outputs: Vec<Output>,
    /// Evolutionary-PSD output settings (optional block).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub epsd: Option<Epsd>,
    /// A Monte Carlo run of the same case, for validation (optional block).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub monte_carlo: Option<MonteCarlo>,
    /// Engineering checks evaluated on every case (optional block): EN 1990 Annex A2 deck
    /// acceleration, car-body acceleration (comfort), wheel unloading.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub checks: Option<Checks>,
    /// Cartesian-product sweep: dotted key paths into this file (list indices as `spans[0]`
    /// or `spans.0`, 0-based) → list of values. First key outermost.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sweep: Option<Sweep>,
}

impl StudyDoc {
    /// Whether the study is a deterministic time history (`moving_forces` or
    /// `track.profile`) rather than a random analysis.
    pub fn is_deterministic(&self) -> bool {
        self.moving_forces.is_some() || self.track.as_ref().is_some_and(|t| t.profile.is_some())
    }

    /// The `track` block of a validated spectral study.
    pub fn track(&self) -> &Track {
        self.track
            .as_ref()
            .expect("a spectral study has `track`, validated by study::load")
    }

    /// The `frequency` block of a validated spectral study.
    pub fn frequency(&self) -> &Frequency {
        self.frequency
            .as_ref()
            .expect("a spectral study has `frequency`, validated by study::load")
    }

    /// The `solver` block of a validated spectral study.
    pub fn solver(&self) -> &Solver {
        self.solver
            .as_ref()
            .expect("a spectral study has `solver`, validated by study::load")
    }

    /// The EPSD time step actually used, s: `epsd.every`, else 0.01 s or
    /// `time.step` if that is larger (the documented default).
    pub fn epsd_every(&self) -> f64 {
        self.epsd
            .as_ref()
            .and_then(|e| e.every)
            .unwrap_or_else(|| DEFAULT_EPSD_EVERY.max(self.time.step))
    }
}

/// Contract default of `epsd.every` when it is not given, s.
pub const DEFAULT_EPSD_EVERY: f64 = 0.01;

fn default_gravity() -> f64 {
    9.81
}

fn default_bounds_sigma() -> f64 {
    3.0
}

/// The bridge model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Bridge {
    /// Spans in order along the track; x = 0 at the start of the first.
    #[schemars(length(min = 1))]
    pub spans: Vec<Span>,
    /// Number of bending modes kept per span (1..=50); with `continuous`, the beam keeps
    /// `modes_per_span × spans` modes. Required unless `modes_file` gives the modes.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schemars(range(min = 1, max = 50))]
    pub modes_per_span: Option<u32>,
    /// The spans as one continuous Euler–Bernoulli beam pinned on every support (exact
    /// modes of the whole beam) instead of simply supported spans (default false).
    #[serde(default, skip_serializing_if = "is_false")]
    pub continuous: bool,
    /// Modes tabulated along the track (e.g. from a finite-element model) instead of
    /// analytic ones; the spans then give only the supports (`length`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub modes_file: Option<ModesFile>,
}

fn is_false(b: &bool) -> bool {
    !*b
}

/// Tabulated bridge modes: a CSV file of shapes and, here, each mode's properties.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ModesFile {
    /// CSV file, relative to the study file: a header row, then rows `x, φ_1(x), …, φ_N(x)`
    /// with x in m along the track (0 at the first support, every support a row) and the
    /// shapes in any consistent scaling (the modal masses below use the same scaling).
    /// Lines starting with `#` are comments.
    pub file: String,
    /// One entry per shape column, in order.
    #[schemars(length(min = 1))]
    pub modes: Vec<TabulatedMode>,
    /// Filled in by the loader (absolute path and SHA-256 of the file), not by users:
    /// it puts the file's content into the job keys and the manifest.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schemars(skip)]
    pub resolved: Option<ResolvedFile>,
}

/// A file the loader has read.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ResolvedFile {
    pub path: String,
    pub sha256: String,
}

/// Properties of one tabulated mode.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct TabulatedMode {
    /// Natural frequency, Hz.
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub frequency_hz: f64,
    /// Modal damping ratio, in [0, 1).
    #[schemars(range(min = 0), extend("exclusiveMaximum" = 1))]
    pub damping_ratio: f64,
    /// Modal mass `∫ m φ² dx` for the shape as tabulated, kg.
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub modal_mass: f64,
}

/// One simply supported Euler–Bernoulli span.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Span {
    /// Span length, m.
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub length: f64,
    /// Flexural rigidity EI, N·m². (Not with `bridge.modes_file`, nor the next two.)
    #[serde(rename = "EI", default, skip_serializing_if = "Option::is_none")]
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub ei: Option<f64>,
    /// Mass per unit length, kg/m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub mass_per_length: Option<f64>,
    /// Modal damping ratio of every mode of this span, in [0, 1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schemars(range(min = 0), extend("exclusiveMaximum" = 1))]
    pub damping_ratio: Option<f64>,
}

impl Span {
    /// `(length, EI, m, ξ)` of a validated analytic span.
    pub fn properties(&self) -> (f64, f64, f64, f64) {
        let need = "span properties are validated by study::load";
        (
            self.length,
            self.ei.expect(need),
            self.mass_per_length.expect(need),
            self.damping_ratio.expect(need),
        )
    }
}

/// The vehicle: body, two identical bogies, four identical wheelsets.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Vehicle {
    /// The car body.
    pub body: RigidBody,
    /// Each of the two bogies.
    pub bogie: RigidBody,
    /// Each of the four wheelsets.
    pub wheelset: Wheelset,
    /// Primary suspension (bogie ↔ wheelset), per wheelset.
    pub primary: SpringDamper,
    /// Secondary suspension (body ↔ bogie), per bogie.
    pub secondary: SpringDamper,
    /// Linear wheel–rail contact spring and dashpot, per wheelset.
    pub contact: SpringDamper,
    /// Half the distance between the bogie centres (a), m.
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub half_bogie_distance: f64,
    /// Half the axle distance within a bogie (b), m; must be less than `half_bogie_distance`.
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub half_axle_distance: f64,
}

/// One entry of a `train`: a vehicle (exactly one of `preset` and `vehicle`),
/// repeated `count` times, each `gap` behind the one before.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct TrainEntry {
    /// A vehicle of the library by name, or a complete train of them (`ice3_8car`: its cars
    /// with their own gaps; `count` repeats the whole train); `vbi-study vehicles` lists them.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub preset: Option<String>,
    /// An explicit four-axle vehicle, with the same keys as the top-level `vehicle`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub vehicle: Option<Vehicle>,
    /// An explicit two-axle wagon (a body on two wheelsets, one suspension stage).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub two_axle: Option<TwoAxle>,
    /// An explicit articulated unit: `bodies` car bodies on `bodies + 1` (Jacobs) bogies.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub articulated: Option<Articulated>,
    /// Overrides a preset's wheel–rail contact spring and dashpot (per wheelset).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub contact: Option<SpringDamper>,
    /// Distance from the last wheelset of the vehicle in front to this vehicle's first
    /// wheelset, m (> 0). Required except for the train's first vehicle.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub gap: Option<f64>,
    /// How many such vehicles follow each other (default 1), each `gap` behind the last.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schemars(range(min = 1))]
    pub count: Option<u32>,
}

/// A two-axle wagon. DOFs `body.bounce body.pitch wheel1 wheel2`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct TwoAxle {
    /// The wagon body.
    pub body: RigidBody,
    /// Each of the two wheelsets.
    pub wheelset: Wheelset,
    /// Suspension between the body and each wheelset (both sides together).
    pub suspension: SpringDamper,
    /// Wheel–rail contact per wheelset.
    pub contact: SpringDamper,
    /// Half the wheelbase, m: wheelsets at ±half_wheelbase from the body centre.
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub half_wheelbase: f64,
}

/// An articulated unit: body `j` rests on bogie `j` (front) and `j + 1` (rear), so inner
/// bogies are shared. DOFs `body1.bounce body1.pitch … bogie1.bounce bogie1.pitch …
/// wheel1 … wheel{2·bodies+2}`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Articulated {
    /// Number of car bodies (1..=30).
    #[schemars(range(min = 1, max = 30))]
    pub bodies: u32,
    /// Each car body.
    pub body: RigidBody,
    /// Each bogie.
    pub bogie: RigidBody,
    /// Each wheelset.
    pub wheelset: Wheelset,
    /// Primary suspension (bogie ↔ wheelset), per wheelset.
    pub primary: SpringDamper,
    /// Secondary suspension per body end (a shared bogie carries two).
    pub secondary: SpringDamper,
    /// Wheel–rail contact per wheelset.
    pub contact: SpringDamper,
    /// Half the distance between a body's two bogie centres (a), m.
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub half_bogie_distance: f64,
    /// Half the axle distance within a bogie (b), m; must be less than `half_bogie_distance`.
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub half_axle_distance: f64,
}

/// A rigid body with bounce and pitch.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RigidBody {
    /// Mass, kg.
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub mass: f64,
    /// Pitch moment of inertia about the lateral axis through the centre, kg·m².
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub pitch_inertia: f64,
}

/// A wheelset (bounce only).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Wheelset {
    /// Mass, kg.
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub mass: f64,
}

/// A linear spring and viscous dashpot in parallel.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SpringDamper {
    /// Stiffness, N/m.
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub stiffness: f64,
    /// Viscous damping, N·s/m (≥ 0).
    #[schemars(range(min = 0))]
    pub damping: f64,
}

/// Constant moving forces (EN 1991-2 6.4.6): exactly one of `hslm` and `axles`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct MovingForces {
    /// An HSLM-A train of EN 1991-2 Annex E, `A1`..`A10`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub hslm: Option<String>,
    /// Axles in running order: each its distance behind the leading axle and its force.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schemars(length(min = 1))]
    pub axles: Option<Vec<Axle>>,
}

/// One axle of a `moving_forces.axles` list.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Axle {
    /// Distance behind the leading axle, m (≥ 0; the first axle's is 0).
    #[schemars(range(min = 0))]
    pub offset: f64,
    /// Constant downward force, N (> 0).
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub load: f64,
}

/// Track irregularity: a spectrum, or a measured profile.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Track {
    /// Irregularity spectrum family (required unless `profile` is given).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub spectrum: Option<Spectrum>,
    /// A measured vertical profile instead of a spectrum: CSV file relative to the study
    /// file, a header row then rows `x, r` (x in m along the track, 0 at the start of the
    /// first span, increasing; r in m, downward positive: a dip is positive). It must cover
    /// the wheels' path over `run_in` and the window. Gives a deterministic time history.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub profile: Option<String>,
    /// `profile` only: time the vehicle runs on the profile before t = 0, starting from
    /// rest, s (≥ 0, default 3).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schemars(range(min = 0))]
    pub run_in: Option<f64>,
    /// Filled in by the loader for `profile` (absolute path and SHA-256), not by users.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schemars(skip)]
    pub resolved: Option<ResolvedFile>,
    /// Track class: FRA 1..=6 (a number); ISO 8608 `A`..`H`; SNCF `good` or `poor`;
    /// not used by `german_low`, `german_high` and `table`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub class: Option<TrackClass>,
    /// Safety factor k multiplying the spectrum, in (0, 1] (default 0.25).
    #[serde(default = "default_safety_factor")]
    #[schemars(extend("exclusiveMinimum" = 0), range(max = 1))]
    pub safety_factor: f64,
    /// `table` only: CSV file of the spatial PSD, relative to the study file, with the
    /// columns `omega_rad_per_m` (rad/m, increasing) and `psd_m2_per_rad_per_m`
    /// (one-sided, m²/(rad/m), > 0); interpolated log–log.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub file: Option<String>,
    /// The table read from `file` by `study::load` (not a key of the file).
    #[serde(skip)]
    #[schemars(skip)]
    pub table: Option<std::sync::Arc<super::psd_table::PsdTable>>,
}

fn default_safety_factor() -> f64 {
    0.25
}

/// Default `track.run_in` of a profile study, s.
pub const DEFAULT_PROFILE_RUN_IN: f64 = 3.0;

/// A track class: a number (FRA) or a name (ISO 8608 letter, SNCF level).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(untagged)]
pub enum TrackClass {
    /// FRA class 1..=6.
    Number(u8),
    /// ISO 8608 `A`..`H`, or SNCF `good` / `poor`.
    Name(String),
}

impl fmt::Display for TrackClass {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        match self {
            TrackClass::Number(n) => write!(f, "{n}"),
            TrackClass::Name(s) => write!(f, "{s}"),
        }
    }
}

/// Irregularity spectrum families (formulas, units and sources in docs/physics.md).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Spectrum {
    /// US FRA vertical profile spectrum (class 1..=6).
    Fra,
    /// German high-speed spectrum, low interference.
    GermanLow,
    /// German high-speed spectrum, high interference.
    GermanHigh,
    /// SNCF vertical profile spectrum (class `good` or `poor`).
    Sncf,
    /// ISO 8608 road profile (class `A`..`H`), for road bridges.
    Iso8608,
    /// A tabulated spatial PSD read from `file`.
    Table,
}

/// The analysis band and its grid.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Frequency {
    /// Lowest analysis frequency, Hz (> 0).
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub min_hz: f64,
    /// Highest analysis frequency, Hz (> min_hz, below the Nyquist frequency 1/(2·time.step)).
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub max_hz: f64,
    /// Number of grid points including both ends (≥ 2).
    #[schemars(range(min = 2))]
    pub points: u32,
    /// Grid spacing (default linear).
    #[serde(default)]
    pub spacing: Spacing,
}

/// Frequency grid spacing.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum Spacing {
    /// Equal steps in Hz.
    #[default]
    Linear,
    /// Equal ratios between neighbouring points.
    Log,
}

/// The output time grid.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Time {
    /// End of the analysis window, s; t = 0 when the leading wheelset enters span 1.
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub end: f64,
    /// Output time step, s (< end).
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub step: f64,
}

/// Solver settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Solver {
    /// Exact time integration of the FRF equations, or the perturbation series.
    pub method: Method,
    /// Perturbation order (0..=10; used by `perturbation` only; default 2).
    #[serde(default = "default_order")]
    #[schemars(range(max = 10))]
    pub order: u32,
    /// If true, a diverging perturbation series is an error rather than a warning (default false).
    #[serde(default)]
    pub strict: bool,
    /// Internal integrator steps per output time step (≥ 1); absent = chosen automatically.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schemars(range(min = 1))]
    pub substeps: Option<u32>,
}

fn default_order() -> u32 {
    2
}

/// FRF solution methods.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// Integrate the complex FRF equations with the time-varying operator.
    Exact,
    /// Perturbation series around the time-averaged operator, up to `order`.
    Perturbation,
}

/// One reported response. Exactly one of `dof`, `bridge_point`, `contact_force`,
/// `support_reaction` must be given; `quantity` is required for `dof` and
/// `bridge_point` and not allowed for the two forces.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
#[schemars(transform = output_one_target)]
pub struct Output {
    // Three optional targets checked afterwards (see `Output::target`), rather
    // than an untagged enum, so that "two targets" or "no target" errors can
    // name the output instead of serde's "data did not match any variant".
    /// Output name, `[a-z0-9_]+`, unique within the study.
    #[schemars(regex(pattern = r"^[a-z0-9_]+$"))]
    pub name: String,
    /// A vehicle degree of freedom: `body.bounce body.pitch bogie1.bounce bogie1.pitch
    /// bogie2.bounce bogie2.pitch wheel1 … wheel4` for the four-axle vehicle; in a
    /// train `vehicleK.` + the name within vehicle K (e.g. `vehicle2.body.bounce`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schemars(regex(pattern = r"^(vehicle[1-9][0-9]*\.)?[a-z]+[0-9]*(\.(bounce|pitch))?$"))]
    pub dof: Option<String>,
    /// A point on the bridge deck.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bridge_point: Option<BridgePoint>,
    /// Dynamic wheel–rail contact force of this wheelset (1-based, 1 = leading, numbered
    /// through the train), N (compression positive; the mean includes the static load).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schemars(range(min = 1))]
    pub contact_force: Option<u32>,
    /// Reaction of this support on the bridge (1-based from x = 0, 1 … spans + 1), N,
    /// upward positive, from the train only (the bridge's self-weight is not included); at a
    /// support shared by two simply supported spans, the sum of both spans' end reactions.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schemars(range(min = 1))]
    pub support_reaction: Option<u32>,
    /// Displacement (m), velocity (m/s) or acceleration (m/s²); rad for pitch DOFs. On a
    /// `bridge_point` also `bending_moment` (N·m, sagging positive) or `shear_force`
    /// (N, V = dM/dx).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub quantity: Option<Quantity>,
    /// A frequency weighting of an acceleration output (ISO 2631 / EN 12299): `wb`
    /// (vertical, rail vehicles), `wk` (vertical), `wd` (horizontal). The output is then the
    /// weighted acceleration: its EPSD is |W(f)|²·S(f,t), its mean and Monte Carlo paths pass
    /// through the same filter in the time domain.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub weighting: Option<crate::comfort::Weighting>,
}

/// Schema transform: "exactly one target; quantity only where it applies".
fn output_one_target(schema: &mut Schema) {
    let rule = json_schema!({
        "oneOf": [
            {"required": ["dof", "quantity"]},
            {"required": ["bridge_point", "quantity"]},
            {"required": ["contact_force"], "not": {"required": ["quantity"]}},
            {"required": ["support_reaction"], "not": {"required": ["quantity"]}}
        ]
    });
    if let (Some(obj), Some(extra)) = (schema.as_object_mut(), rule.as_object()) {
        for (k, v) in extra {
            obj.insert(k.clone(), v.clone());
        }
    }
}

/// The checked target of an [`Output`] (what it observes).
#[derive(Debug, Clone, PartialEq)]
pub enum OutputTarget {
    /// A vehicle DOF, by name.
    Dof { dof: String, quantity: Quantity },
    /// A bridge deck point: 1-based span, position as a fraction of its length.
    BridgePoint {
        span: u32,
        position: f64,
        quantity: Quantity,
    },
    /// Contact force of a wheelset (1-based).
    ContactForce { wheelset: u32 },
    /// Reaction of a support (1-based from x = 0).
    SupportReaction { support: u32 },
}

impl Output {
    /// The output's target, or why the combination of keys is not valid
    /// (the message names the output and the keys to change).
    /// After [`crate::study::load`](fn@crate::study::load) succeeded this is always `Ok`.
    pub fn target(&self) -> Result<OutputTarget, String> {
        let given: Vec<&str> = [
            self.dof.is_some().then_some("dof"),
            self.bridge_point.is_some().then_some("bridge_point"),
            self.contact_force.is_some().then_some("contact_force"),
            self.support_reaction
                .is_some()
                .then_some("support_reaction"),
        ]
        .into_iter()
        .flatten()
        .collect();
        let name = &self.name;
        const TARGETS: &str = "dof, bridge_point, contact_force, support_reaction";
        if given.len() > 1 {
            return Err(format!(
                "output `{name}` has {} targets ({}); give exactly one of {TARGETS}",
                given.len(),
                given.join(", ")
            ));
        }
        let force = |what: &str| {
            format!(
                "output `{name}`: `quantity` is not allowed on a {what} output (it is always a \
                 force in N); remove it"
            )
        };
        let needs = |which: &str| format!("output `{name}` needs a `quantity`: one of {which}");
        match (
            self.dof.clone(),
            &self.bridge_point,
            self.contact_force,
            self.support_reaction,
            self.quantity,
        ) {
            (None, None, None, None, _) => Err(format!(
                "output `{name}` has no target; give exactly one of {TARGETS}"
            )),
            (_, _, Some(_), _, Some(_)) => Err(force("contact_force")),
            (_, _, Some(wheelset), _, None) => Ok(OutputTarget::ContactForce { wheelset }),
            (_, _, _, Some(_), Some(_)) => Err(force("support_reaction")),
            (_, _, _, Some(support), None) => Ok(OutputTarget::SupportReaction { support }),
            (Some(_), _, _, _, None) => Err(needs(Quantity::KINEMATIC)),
            (_, Some(_), _, _, None) => Err(needs(Quantity::ON_BRIDGE)),
            (Some(_), _, _, _, Some(q)) if !q.is_kinematic() => Err(format!(
                "output `{name}`: `quantity: {}` is a force in the bridge and needs a \
                 `bridge_point` target (a section of a span); a `dof` takes one of {}",
                q.name(),
                Quantity::KINEMATIC
            )),
            (Some(dof), _, _, _, Some(quantity)) => Ok(OutputTarget::Dof { dof, quantity }),
            (_, Some(p), _, _, Some(quantity)) => Ok(OutputTarget::BridgePoint {
                span: p.span,
                position: p.position,
                quantity,
            }),
        }
    }
}

/// A point on the bridge deck.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct BridgePoint {
    /// Span number, 1-based along the track.
    #[schemars(range(min = 1))]
    pub span: u32,
    /// Position as a fraction of that span's length, in [0, 1].
    #[schemars(range(min = 0, max = 1))]
    pub position: f64,
}

/// Which time derivative of the response to report.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Quantity {
    /// Displacement, m (or rad).
    Displacement,
    /// Velocity, m/s (or rad/s).
    Velocity,
    /// Acceleration, m/s² (or rad/s²).
    Acceleration,
    /// Bending moment at a `bridge_point`, N·m, sagging positive.
    BendingMoment,
    /// Shear force at a `bridge_point`, N, `V = dM/dx`.
    ShearForce,
}

impl Quantity {
    /// The quantities of a `dof`.
    pub const KINEMATIC: &'static str = "displacement, velocity, acceleration";
    /// The quantities of a `bridge_point`.
    pub const ON_BRIDGE: &'static str =
        "displacement, velocity, acceleration, bending_moment, shear_force";

    /// A time derivative of a displacement (not a force in the bridge).
    pub fn is_kinematic(self) -> bool {
        matches!(
            self,
            Quantity::Displacement | Quantity::Velocity | Quantity::Acceleration
        )
    }

    /// The name in a study file.
    pub fn name(self) -> &'static str {
        match self {
            Quantity::Displacement => "displacement",
            Quantity::Velocity => "velocity",
            Quantity::Acceleration => "acceleration",
            Quantity::BendingMoment => "bending_moment",
            Quantity::ShearForce => "shear_force",
        }
    }
}

/// Evolutionary-PSD output settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Epsd {
    /// Time step of the EPSD output, s (≥ time.step); default 0.01 s, or time.step if larger.
    /// Moments always stay on the full time grid.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub every: Option<f64>,
}

/// Monte Carlo validation run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct MonteCarlo {
    /// Number of irregularity samples (≥ 2).
    #[schemars(range(min = 2))]
    pub samples: u32,
    /// Random seed; the same seed reproduces the run (default 0).
    #[serde(default)]
    pub seed: u64,
    /// Run-in time on rigid track before t = 0, s (≥ 0, default 3).
    #[serde(default = "default_run_in")]
    #[schemars(range(min = 0))]
    pub run_in: f64,
    /// Cosine components per irregularity sample (≥ 1, default 2000).
    #[serde(default = "default_components")]
    #[schemars(range(min = 1))]
    pub components: u32,
    /// Sample histories kept for plots (`mc_paths.parquet`): the first `paths` samples,
    /// 0..=64 (default 3).
    #[serde(
        default = "default_mc_paths",
        skip_serializing_if = "is_default_mc_paths"
    )]
    #[schemars(range(max = MAX_MC_PATHS))]
    pub paths: u32,
}

/// Contract-free default of `monte_carlo.paths`.
pub const DEFAULT_MC_PATHS: u32 = 3;

/// Most `monte_carlo.paths`: the kept histories all come from the first
/// Monte Carlo batch, which the planner sizes to hold them.
pub const MAX_MC_PATHS: u32 = 64;

fn default_mc_paths() -> u32 {
    DEFAULT_MC_PATHS
}

// Left out of the serialised study when default, so job keys of studies
// written before the key existed do not change.
fn is_default_mc_paths(n: &u32) -> bool {
    *n == DEFAULT_MC_PATHS
}

fn default_run_in() -> f64 {
    3.0
}

fn default_components() -> u32 {
    2000
}

/// Engineering checks. Each check reports, per output, the worst `|μ| + κσ` (κ =
/// `bounds_sigma`) over the window against its limit, and the probability of exceeding the
/// limit at least once (Rice up-crossing rate with Vanmarcke's 1975 clumping correction).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Checks {
    /// EN 1990 Annex A2 (A2.4.4.2.1(4)P) peak vertical deck acceleration.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub deck_acceleration: Option<DeckAccelerationCheck>,
    /// Car-body vertical acceleration for passenger comfort (EN 1990 A2.4.4.3, Table A2.9).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub body_acceleration: Option<BodyAccelerationCheck>,
    /// Wheel unloading ratio ΔF/P = (P − F)/P, P the static wheel load.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wheel_unloading: Option<WheelUnloadingCheck>,
    /// Ride comfort of the car body: the vertical part of the EN 12299 mean comfort index
    /// (from the W_b-weighted acceleration) and Sperling's ride index Wz.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub comfort: Option<ComfortCheck>,
    /// Fatigue damage of a bending-moment output by the EN 1993-1-9 S–N curve, spectral
    /// estimate and (with `monte_carlo`) rainflow counts of the samples.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fatigue: Option<FatigueCheck>,
}

/// Ride comfort check of car-body vertical accelerations (unweighted outputs; the check
/// applies the weightings itself).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ComfortCheck {
    /// Names of `dof: body.bounce` outputs with `quantity: acceleration` and no `weighting`;
    /// default every such output.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub outputs: Option<Vec<String>>,
    /// EN 12299 comfort class the vertical comfort index N must stay below:
    /// very_comfortable 1, comfortable 2 (default), medium 4, uncomfortable 5.
    #[serde(default)]
    pub level: ComfortClass,
    /// Limit of the comfort index N (> 0); overrides the one of `level`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub limit: Option<f64>,
    /// Largest Sperling ride index Wz (> 0, default 2.5: "more pronounced but not unpleasant").
    #[serde(default = "default_sperling_limit")]
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub sperling_limit: f64,
}

fn default_sperling_limit() -> f64 {
    2.5
}

/// The classes of the EN 12299 comfort scale, by their upper bound of N.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum ComfortClass {
    /// N < 1.
    VeryComfortable,
    /// N < 2.
    #[default]
    Comfortable,
    /// N < 4.
    Medium,
    /// N < 5.
    Uncomfortable,
}

impl ComfortClass {
    /// The class's upper bound of N.
    pub fn limit(self) -> f64 {
        match self {
            ComfortClass::VeryComfortable => 1.0,
            ComfortClass::Comfortable => 2.0,
            ComfortClass::Medium => 4.0,
            ComfortClass::Uncomfortable => 5.0,
        }
    }
}

/// Fatigue check of one bending-moment output (stress = M / W).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct FatigueCheck {
    /// Name of a `bridge_point` output with `quantity: bending_moment`.
    pub output: String,
    /// Elastic section modulus W at the detail, m³ (> 0): stress = M / W.
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub section_modulus: f64,
    /// Detail category Δσ_C of EN 1993-1-9 Tables 8.1–8.10, MPa (the stress range at
    /// 2·10⁶ cycles; > 0, e.g. 71).
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub detail_category: f64,
    /// Passages of this train in the design life (> 0).
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub passages: f64,
    /// Partial factor on the stress ranges γ_Ff (1 to 10, default 1).
    #[serde(default = "default_gamma_ff")]
    #[schemars(range(min = 1, max = 10))]
    pub gamma_ff: f64,
    /// Partial factor on the fatigue strength γ_Mf (EN 1993-1-9 Table 3.1: 1.0 to 1.35;
    /// 1 to 10, default 1.35, safe life with high consequence of failure).
    #[serde(default = "default_gamma_mf")]
    #[schemars(range(min = 1, max = 10))]
    pub gamma_mf: f64,
}

fn default_gamma_ff() -> f64 {
    1.0
}

fn default_gamma_mf() -> f64 {
    1.35
}

/// Deck vertical acceleration check (two-sided: |a| ≤ limit).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct DeckAccelerationCheck {
    /// Names of `bridge_point` outputs with `quantity: acceleration`; default every such output.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub outputs: Option<Vec<String>>,
    /// Track form, which sets the EN 1990 A2 limit: ballasted 3.5 m/s², direct_fastening
    /// 5 m/s² (default ballasted).
    #[serde(default)]
    pub track: DeckTrack,
    /// Limit, m/s² (> 0); overrides the one of `track`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub limit: Option<f64>,
}

/// Track forms of EN 1990 A2.4.4.2.1(4)P.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum DeckTrack {
    /// Ballasted track: γ_bt = 3.5 m/s².
    #[default]
    Ballasted,
    /// Direct-fastened track: γ_df = 5 m/s².
    DirectFastening,
}

impl DeckTrack {
    /// The EN 1990 A2 limit, m/s².
    pub fn limit(self) -> f64 {
        match self {
            DeckTrack::Ballasted => 3.5,
            DeckTrack::DirectFastening => 5.0,
        }
    }
}

/// Car-body vertical acceleration check (two-sided: |a| ≤ limit).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct BodyAccelerationCheck {
    /// Names of `dof: body.bounce` outputs with `quantity: acceleration`; default every such output.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub outputs: Option<Vec<String>>,
    /// Comfort level of EN 1990 Table A2.9: very_good 1.0, good 1.3, acceptable 2.0 m/s²
    /// (default very_good).
    #[serde(default)]
    pub level: ComfortLevel,
    /// Limit, m/s² (> 0); overrides the one of `level`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub limit: Option<f64>,
}

/// Comfort levels of EN 1990 Table A2.9 (recommended b_v).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum ComfortLevel {
    /// b_v = 1.0 m/s².
    #[default]
    VeryGood,
    /// b_v = 1.3 m/s².
    Good,
    /// b_v = 2.0 m/s².
    Acceptable,
}

impl ComfortLevel {
    /// The Table A2.9 acceleration, m/s².
    pub fn limit(self) -> f64 {
        match self {
            ComfortLevel::VeryGood => 1.0,
            ComfortLevel::Good => 1.3,
            ComfortLevel::Acceptable => 2.0,
        }
    }
}

/// Wheel unloading check (one-sided: (P − F)/P ≤ limit).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct WheelUnloadingCheck {
    /// Names of `contact_force` outputs; default every contact-force output.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub outputs: Option<Vec<String>>,
    /// Largest allowed ΔF/P, in (0, 1] (default 0.6).
    #[serde(default = "default_unloading_limit")]
    #[schemars(extend("exclusiveMinimum" = 0), range(max = 1))]
    pub limit: f64,
}

fn default_unloading_limit() -> f64 {
    0.6
}

/// A sweep: dotted key → list of values, in the file's order (first key outermost).
///
/// Stored as pairs rather than a map so the file's key order survives without an
/// order-preserving map crate. Duplicate keys are refused by the YAML parser.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Sweep(pub Vec<(String, Vec<serde_json::Value>)>);

impl Serialize for Sweep {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        let mut map = serializer.serialize_map(Some(self.0.len()))?;
        for (key, values) in &self.0 {
            map.serialize_entry(key, values)?;
        }
        map.end()
    }
}

impl<'de> Deserialize<'de> for Sweep {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        deserializer.deserialize_map(SweepVisitor)
    }
}

/// Reads the sweep mapping entry by entry, keeping the order.
struct SweepVisitor;

impl<'de> Visitor<'de> for SweepVisitor {
    type Value = Sweep;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a mapping of dotted keys to lists of values, e.g. `speed: [40, 60]`")
    }

    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Sweep, A::Error> {
        let mut pairs: Vec<(String, Vec<serde_json::Value>)> = Vec::new();
        while let Some(key) = map.next_key::<String>()? {
            if pairs.iter().any(|(k, _)| *k == key) {
                // The YAML parser already refuses this; JSON input may not.
                return Err(serde::de::Error::custom(format!(
                    "duplicate sweep key `{key}`"
                )));
            }
            let SweepValues(values) = map.next_value()?;
            pairs.push((key, values));
        }
        Ok(Sweep(pairs))
    }
}

/// The values of one swept key: a list, or a range
/// `{from, to, step}` / `{from, to, count}` expanded into its list.
struct SweepValues(Vec<serde_json::Value>);

/// A sweep range as written.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SweepRange {
    from: f64,
    to: f64,
    #[serde(default)]
    step: Option<f64>,
    #[serde(default)]
    count: Option<u64>,
}

/// The most values one range may give (a range is expanded before the
/// sweep's case count is checked, so its size is bounded here).
pub const MAX_RANGE_VALUES: u64 = 1_000_000;

impl SweepRange {
    /// The range's values, each rounded so that it prints as the decimal
    /// a person would write (`40 + 3·0.1` is `40.3`, not `40.300000000000004`).
    fn values(&self) -> Result<Vec<f64>, String> {
        let (from, to) = (self.from, self.to);
        if !from.is_finite() || !to.is_finite() {
            return Err("a range's `from` and `to` must be finite numbers".into());
        }
        match (self.step, self.count) {
            (Some(step), None) => {
                if !step.is_finite() || step == 0.0 || (to - from) * step < 0.0 {
                    return Err(format!(
                        "a range from {} to {} needs a step of that sign, not {}",
                        crate::study::format_number(from),
                        crate::study::format_number(to),
                        crate::study::format_number(step)
                    ));
                }
                let span = (to - from) / step;
                let n = (span + 1e-9 * span.abs().max(1.0)).floor() + 1.0;
                if n > MAX_RANGE_VALUES as f64 {
                    return Err(format!(
                        "the range gives {n:.0} values; at most {MAX_RANGE_VALUES} (a larger step, or fewer values)"
                    ));
                }
                let d = decimals(from).max(decimals(step));
                Ok((0..n as u64)
                    .map(|i| round_decimals(from + i as f64 * step, d))
                    .collect())
            }
            (None, Some(count)) => {
                if count == 0 || count > MAX_RANGE_VALUES || (count == 1 && from != to) {
                    return Err(format!(
                        "`count` must be 2 to {MAX_RANGE_VALUES} (or 1 when from = to), got {count}"
                    ));
                }
                if count == 1 {
                    return Ok(vec![from]);
                }
                let h = (to - from) / (count - 1) as f64;
                Ok((0..count)
                    .map(|i| {
                        let v = if i == count - 1 {
                            to
                        } else {
                            from + i as f64 * h
                        };
                        round_significant(v)
                    })
                    .collect())
            }
            _ => Err("a range gives exactly one of `step` and `count`".into()),
        }
    }
}

/// A range value as a list would hold it: a whole number as an integer
/// (so integer keys such as `track.class` or `frequency.points` take it),
/// anything else as a float.
fn number(v: f64) -> serde_json::Value {
    const EXACT: f64 = 9_007_199_254_740_992.0; // 2^53
    if v.fract() == 0.0 && v.abs() < EXACT {
        serde_json::Value::from(v as i64)
    } else {
        serde_json::Value::from(v)
    }
}

/// Decimal places of `x`'s shortest form (`0.25` → 2; `1e-3` → 3).
fn decimals(x: f64) -> i32 {
    let s = format!("{:e}", x.abs());
    let (mantissa, exp) = s.split_once('e').unwrap_or((&s, "0"));
    let digits = mantissa.split_once('.').map_or(0, |(_, f)| f.len() as i32);
    (digits - exp.parse::<i32>().unwrap_or(0)).clamp(0, 15)
}

fn round_decimals(x: f64, d: i32) -> f64 {
    format!("{x:.*}", d as usize).parse().unwrap_or(x)
}

/// `x` to 12 significant figures (below the step's size, above its noise).
fn round_significant(x: f64) -> f64 {
    format!("{x:.11e}").parse().unwrap_or(x)
}

impl<'de> Deserialize<'de> for SweepValues {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = SweepValues;

            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str(
                    "a list of values (e.g. `[40, 60]`) or a range `{from: 40, to: 100, step: 10}` \
                     or `{from: 40, to: 100, count: 7}`",
                )
            }

            fn visit_seq<A: serde::de::SeqAccess<'de>>(
                self,
                seq: A,
            ) -> Result<SweepValues, A::Error> {
                Vec::deserialize(serde::de::value::SeqAccessDeserializer::new(seq)).map(SweepValues)
            }

            fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<SweepValues, A::Error> {
                let r = SweepRange::deserialize(serde::de::value::MapAccessDeserializer::new(map))?;
                let values = r.values().map_err(serde::de::Error::custom)?;
                Ok(SweepValues(values.into_iter().map(number).collect()))
            }
        }
        deserializer.deserialize_any(V)
    }
}

impl JsonSchema for Sweep {
    fn schema_name() -> Cow<'static, str> {
        "Sweep".into()
    }

    fn json_schema(_generator: &mut SchemaGenerator) -> Schema {
        json_schema!({
            "description": "Dotted key path into this file (e.g. `speed`, `track.class`, `bridge.spans[0].length`) → non-empty list of values (numbers, strings or booleans), or a numeric range `{from, to, step}` (from, from + step, … up to to) or `{from, to, count}` (count evenly spaced values, both ends included). `name` and `sweep` cannot be swept. Cases are the cartesian product, first key outermost.",
            "type": "object",
            "propertyNames": {"not": {"enum": ["name", "sweep"]}},
            "additionalProperties": {
                "oneOf": [
                    {
                        "type": "array",
                        "minItems": 1,
                        "items": {"type": ["number", "string", "boolean"]}
                    },
                    {
                        "type": "object",
                        "properties": {
                            "from": {"type": "number", "description": "First value."},
                            "to": {"type": "number", "description": "Last value (included when the steps reach it)."},
                            "step": {"type": "number", "description": "Spacing, of the sign of to − from."},
                            "count": {"type": "integer", "minimum": 1, "description": "Number of evenly spaced values, both ends included."}
                        },
                        "required": ["from", "to"],
                        "oneOf": [{"required": ["step"]}, {"required": ["count"]}],
                        "additionalProperties": false
                    }
                ]
            }
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn output(yaml: &str) -> Output {
        match serde_saphyr::from_str::<Output>(yaml) {
            Ok(o) => o,
            Err(e) => panic!("test YAML did not parse: {e}"),
        }
    }

    #[test]
    fn target_accepts_each_kind() {
        let o = output("{name: a, dof: wheel3, quantity: velocity}");
        assert_eq!(
            o.target(),
            Ok(OutputTarget::Dof {
                dof: "wheel3".to_string(),
                quantity: Quantity::Velocity
            })
        );
        let o =
            output("{name: a, bridge_point: {span: 2, position: 0.25}, quantity: displacement}");
        assert!(matches!(
            o.target(),
            Ok(OutputTarget::BridgePoint { span: 2, .. })
        ));
        let o = output("{name: a, contact_force: 4}");
        assert_eq!(o.target(), Ok(OutputTarget::ContactForce { wheelset: 4 }));
    }

    #[test]
    fn target_refuses_bad_combinations_naming_the_output() {
        let two = output("{name: two, dof: wheel1, contact_force: 1, quantity: velocity}");
        let msg = two.target().unwrap_err();
        assert!(
            msg.contains("`two`") && msg.contains("dof, contact_force"),
            "{msg}"
        );
        let none = output("{name: none, quantity: velocity}");
        assert!(none.target().unwrap_err().contains("no target"));
        let q = output("{name: cf, contact_force: 1, quantity: acceleration}");
        assert!(
            q.target()
                .unwrap_err()
                .contains("not allowed on a contact_force")
        );
        let missing = output("{name: m, dof: body.pitch}");
        assert!(missing.target().unwrap_err().contains("needs a `quantity`"));
    }

    fn swept(yaml: &str) -> Result<Vec<serde_json::Value>, String> {
        serde_saphyr::from_str::<Sweep>(yaml)
            .map(|s| s.0.into_iter().next().unwrap().1)
            .map_err(|e| e.to_string())
    }

    #[test]
    fn ranges_expand_to_the_lists_a_person_would_write() {
        let list = swept("speed: [40, 50, 60, 70, 80, 90, 100]").unwrap();
        let by_step = swept("speed: {from: 40, to: 100, step: 10}").unwrap();
        let by_count = swept("speed: {from: 40, to: 100, count: 7}").unwrap();
        let f = |v: &[serde_json::Value]| v.iter().map(|x| x.as_f64().unwrap()).collect::<Vec<_>>();
        assert_eq!(f(&by_step), f(&list));
        assert_eq!(f(&by_count), f(&list));
        // Exact decimals, never 40.300000000000004.
        let v = f(&swept("v: {from: 40, to: 41, step: 0.1}").unwrap());
        assert_eq!(v.len(), 11);
        assert_eq!(v[3], 40.3);
        assert_eq!(v[10], 41.0);
        let v = f(&swept("v: {from: 0.6, to: 0.9, count: 4}").unwrap());
        assert_eq!(v, [0.6, 0.7, 0.8, 0.9]);
        let v = f(&swept("v: {from: 100, to: 40, step: -30}").unwrap());
        assert_eq!(v, [100.0, 70.0, 40.0]);
        // Whole numbers are integers, as in a list (integer keys take them).
        let v = swept("track.class: {from: 4, to: 6, step: 1}").unwrap();
        assert_eq!(
            v,
            [
                serde_json::json!(4),
                serde_json::json!(5),
                serde_json::json!(6)
            ]
        );
        assert!(swept("v: {from: 0.5, to: 1, step: 0.5}").unwrap()[0].is_f64());
    }

    #[test]
    fn bad_ranges_say_what_is_valid() {
        for (yaml, says) in [
            ("v: {from: 1, to: 2, step: 0}", "needs a step of that sign"),
            ("v: {from: 1, to: 2, step: -1}", "needs a step of that sign"),
            ("v: {from: 1, to: 2}", "exactly one of `step` and `count`"),
            ("v: {from: 1, to: 2, step: 1, count: 2}", "exactly one of"),
            ("v: {from: 1, to: 2, count: 0}", "`count` must be 2 to"),
            ("v: {from: 0, to: 1, step: 1e-9}", "at most 1000000"),
            ("v: {from: 1, to: 2, by: 1}", "by"),
            ("v: 3", "a list of values"),
        ] {
            let e = swept(yaml).unwrap_err();
            assert!(e.contains(says), "{yaml}: {e}");
        }
    }

    #[test]
    fn sweep_keeps_file_order_and_round_trips() {
        let s: Sweep = match serde_saphyr::from_str("z: [1]\na: [2, 3]\nm.k: [x]\n") {
            Ok(s) => s,
            Err(e) => panic!("{e}"),
        };
        let keys: Vec<&str> = s.0.iter().map(|(k, _)| k.as_str()).collect();
        assert_eq!(keys, ["z", "a", "m.k"]);
        let json = serde_json::to_value(&s).map_err(|e| e.to_string());
        let back: Result<Sweep, String> =
            json.and_then(|j| serde_json::from_value(j).map_err(|e| e.to_string()));
        assert_eq!(back.map(|b| b.0.len()), Ok(3));
    }

    #[test]
    fn epsd_every_defaults_follow_the_contract() {
        let mut doc = crate::study::tests_support::tiny_doc();
        doc.epsd = None;
        doc.time.step = 0.001;
        assert_eq!(doc.epsd_every(), 0.01);
        doc.time.step = 0.02;
        assert_eq!(doc.epsd_every(), 0.02);
        doc.epsd = Some(Epsd { every: Some(0.05) });
        assert_eq!(doc.epsd_every(), 0.05);
    }
}
