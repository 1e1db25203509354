//! `vbi-study plot DIR`: figures from an output folder's files alone (no
//! re-solving). Per spectral case and output: μ(t) with μ ± κσ (and the
//! Monte Carlo mean ± sd and sample paths when present), σ(t) spectral vs
//! Monte Carlo, the EPSD time–frequency map (log colour scale, the paper's
//! Fig. 6) and EPSD slices at chosen times (Fig. 7); per deterministic case
//! and output, the time history with its peak; per swept study, the peak
//! (of `|μ| + κσ`, or of `|x|`) against the first swept parameter, with the
//! envelope and, for deterministic deck accelerations, the EN 1990 limits.
//! Cases are read, drawn and dropped one at a time, so memory does not grow
//! with the sweep.
//!
//! Text is drawn with the DejaVu Sans font embedded in the binary
//! (`assets/fonts`, plotters' `ab_glyph` feature), so no system font
//! library is needed.

pub mod draw;
pub mod figures;
pub mod load;
pub mod units;

use plotters::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::Once;

use crate::error::{Error, Result};
use crate::store::manifest::Manifest;
use crate::store::{Staging, layout};
use draw::{HeatMap, LineChart};
pub use figures::{SweepSet, case_figures, history_figures, sweep_figures};
pub use load::{Case, CaseData, Filter, HistoryData, load_case, study_dirs};
pub use units::pretty_unit;

/// Figure size in pixels (PNG) or user units (SVG).
pub const SIZE: (u32, u32) = (1000, 600);

static FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The font is shipped with the program; failing to parse it is a bug.
        if plotters::style::register_font("sans-serif", FontStyle::Normal, FONT).is_err() {
            panic!("the embedded DejaVu Sans font does not parse");
        }
    });
}

/// Image formats.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Format {
    Png,
    Svg,
}

impl Format {
    pub fn ext(self) -> &'static str {
        match self {
            Format::Png => "png",
            Format::Svg => "svg",
        }
    }
}

/// A figure ready to render.
pub enum Figure {
    Lines(LineChart),
    Heat(HeatMap),
}

mod shift {
    pub type Shift2D<DB> = plotters::drawing::DrawingArea<DB, plotters::coord::Shift>;
}
use shift::Shift2D;

impl Figure {
    fn render_on<DB: DrawingBackend>(&self, root: Shift2D<DB>) -> draw::DrawResult {
        match self {
            Figure::Lines(c) => draw::line_chart(&root, c),
            Figure::Heat(h) => draw::heat_map(&root, h),
        }
    }
}

fn plot_error(what: &str, e: String) -> Error {
    Error::io(format!("drawing {what}"), std::io::Error::other(e))
}

/// Renders a figure as PNG bytes.
pub fn png(fig: &Figure, what: &str) -> Result<Vec<u8>> {
    register_font();
    let (w, h) = SIZE;
    let mut buf = vec![0u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, SIZE).into_drawing_area();
        fig.render_on(root).map_err(|e| plot_error(what, e))?;
    }
    let img = image::RgbImage::from_raw(w, h, buf).expect("the buffer has w·h·3 bytes");
    let mut out = std::io::Cursor::new(Vec::new());
    img.write_to(&mut out, image::ImageOutputFormat::Png)
        .map_err(|e| plot_error(what, e.to_string()))?;
    Ok(out.into_inner())
}

/// Cells of an SVG map per axis: each cell is an SVG element, and a map
/// coarser than the PNG's keeps the file near a megabyte.
const SVG_CELLS: usize = 120;

/// Renders a figure as an SVG document.
pub fn svg(fig: &Figure, what: &str) -> Result<String> {
    register_font();
    let mut s = String::new();
    {
        let root = SVGBackend::with_string(&mut s, SIZE).into_drawing_area();
        match fig {
            Figure::Heat(h) => {
                let coarse = figures::downsample(h.clone(), SVG_CELLS, SVG_CELLS);
                draw::heat_map(&root, &coarse)
            }
            other => other.render_on(root),
        }
        .map_err(|e| plot_error(what, e))?;
    }
    Ok(s)
}

/// What `plot` draws.
#[derive(Debug, Clone)]
pub struct Options {
    pub formats: Vec<Format>,
    /// Times of the EPSD slices, s; empty: four evenly spaced in the window.
    pub times: Vec<f64>,
    /// The studies and cases drawn.
    pub filter: Filter,
}

/// The figures of one case: `(file stem, figure)`.
pub fn figures_of(case: &Case, opts: &Options) -> Vec<(String, Figure)> {
    match case {
        Case::Spectral(d) => case_figures(d, opts),
        Case::History(h) => history_figures(h),
    }
}

/// Reads each case of `m` that `filter` keeps, in manifest order, hands it
/// to `each` and drops it; returns the sweep figures' data.
pub fn for_each_case(
    study_dir: &Path,
    m: &Manifest,
    filter: &Filter,
    mut each: impl FnMut(&Case) -> Result<()>,
) -> Result<SweepSet> {
    let mut set = SweepSet::default();
    for info in filter.cases(m) {
        let case = load_case(study_dir, m, info)?;
        set.add(&case);
        each(&case)?;
    }
    Ok(set)
}

/// Draws every figure of every study in `dir` (or those `opts.filter`
/// keeps) into `DIR/<study>/plots/`, each file written atomically. Returns
/// the files written.
pub fn plot_dir(dir: &Path, opts: &Options) -> Result<Vec<PathBuf>> {
    let studies = opts.filter.study_dirs(dir)?;
    let manifests = studies
        .iter()
        .map(|sd| Manifest::read(sd))
        .collect::<Result<Vec<_>>>()?;
    opts.filter.check_cases(&manifests)?;
    let staging = private_staging(dir)?;
    let mut written = Vec::new();
    let mut draw = |sd: &Path, rel: &str, fig: &Figure| -> Result<()> {
        for f in &opts.formats {
            let path = sd.join(format!("{rel}.{}", f.ext()));
            let what = path.display().to_string();
            let bytes = match f {
                Format::Png => png(fig, &what)?,
                Format::Svg => svg(fig, &what)?.into_bytes(),
            };
            staging.write(&path, &bytes)?;
            written.push(path);
        }
        Ok(())
    };
    for (sd, m) in studies.iter().zip(&manifests) {
        let set = for_each_case(sd, m, &opts.filter, |case| {
            for (n, fig) in figures_of(case, opts) {
                draw(sd, &format!("plots/{}/{n}", case.head().case), &fig)?;
            }
            Ok(())
        })?;
        // A sweep figure spans the whole study: not redrawn for chosen cases.
        if opts.filter.cases.is_empty() {
            for (n, fig) in sweep_figures(&set) {
                draw(sd, &format!("plots/{n}"), &fig)?;
            }
        }
    }
    drop_staging(dir);
    Ok(written)
}

fn staging_dir(dir: &Path) -> PathBuf {
    layout::vbi(dir).join(format!("staging-{}", std::process::id()))
}

/// A staging folder of this process only, so that `plot` and `report`
/// never clear the one a concurrent `run` uses.
pub fn private_staging(dir: &Path) -> Result<Staging> {
    Staging::new(staging_dir(dir))
}

/// Removes the folder of [`private_staging`].
pub fn drop_staging(dir: &Path) {
    let _ = std::fs::remove_dir_all(staging_dir(dir));
}
