//! The perturbation series' convergence report: per output, per frequency
//! band and per order `k ≥ 1`, the ratio `max |o_k| / max |o_0|` (maxima over
//! the band's frequencies and the output times the figures are taken at,
//! [`crate::solve::method::TERMS_EVERY`] apart and the last). A series whose terms do not
//! shrink (`ratio_k ≥ ratio_{k−1}`, with `ratio_0 = 1`) is flagged diverging.

use crate::solve::PerturbationFigures;

/// The convergence figures of one output in one frequency band.
#[derive(Debug, Clone, PartialEq)]
pub struct ConvergenceBand {
    pub output: usize,
    pub lo_hz: f64,
    pub hi_hz: f64,
    /// `ratios[k − 1] = max|o_k| / max|o_0|` for `k = 1 … order`.
    pub ratios: Vec<f64>,
    /// Some term is not smaller than the one before it.
    pub diverging: bool,
}

/// Decade bands (`[1, 10)`, `[10, 100)` Hz …, cut to the grid) of every
/// output, from the figures of all chunks of a case.
pub fn convergence_bands(chunks: &[PerturbationFigures]) -> Vec<ConvergenceBand> {
    let Some(first) = chunks.first() else {
        return Vec::new();
    };
    let (order, outputs) = (first.order, first.outputs);
    let decade = |f: f64| f.log10().floor() as i32;
    let mut decades: Vec<i32> = chunks
        .iter()
        .flat_map(|c| c.freqs_hz.iter().map(|&f| decade(f)))
        .collect();
    decades.sort_unstable();
    decades.dedup();
    let mut bands = Vec::new();
    for o in 0..outputs {
        for &d in &decades {
            let mut term = vec![0.0f64; order + 1];
            let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
            for c in chunks {
                for (j, &f) in c.freqs_hz.iter().enumerate() {
                    if decade(f) != d {
                        continue;
                    }
                    lo = lo.min(f);
                    hi = hi.max(f);
                    for (k, t) in term.iter_mut().enumerate() {
                        *t = t.max(c.term(o, k, j));
                    }
                }
            }
            let ratios: Vec<f64> = term[1..]
                .iter()
                .map(|t| if term[0] > 0.0 { t / term[0] } else { 0.0 })
                .collect();
            let diverging = term.windows(2).any(|w| w[1] >= w[0] && w[1] > 0.0);
            bands.push(ConvergenceBand {
                output: o,
                lo_hz: lo,
                hi_hz: hi,
                ratios,
                diverging,
            });
        }
    }
    bands
}
