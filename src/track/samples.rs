//! Track irregularity samples for Monte Carlo (docs/validation.md, "Monte Carlo
//! validation"): `r(x) = Σ_k sqrt(2 S_r(Ω_k) ΔΩ) cos(Ω_k x + ϕ_k)` with `K`
//! equal bands `ΔΩ` over the study's band, `Ω_k` their midpoints and `ϕ_k`
//! uniform on `[0, 2π)`.
//!
//! Each sample draws its phases from its own ChaCha8 stream (`seed`,
//! stream = sample index), so a sample is the same whichever batch or
//! thread computes it. Because the `Ω_k` are equally spaced the sum is an
//! inverse DFT on a uniform grid of spacing `Δx = 2π/(N·ΔΩ)`: one FFT each
//! gives `r`, `r'` and `r''` exactly at the grid points, and cubic Hermite
//! interpolation (from `r, r'` for `r`, from `r', r''` for `r'`) evaluates
//! them anywhere with a relative error near `(Ω_max Δx)⁴/384` — below 1e-5
//! with at least 32 points per shortest wavelength.

use num_complex::Complex64;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rustfft::{Fft, FftPlanner};
use std::f64::consts::PI;
use std::sync::Arc;

/// Points per shortest wavelength of the sampled grid.
const POINTS_PER_WAVELENGTH: f64 = 32.0;

/// The spectral discretisation shared by every sample of a run.
#[derive(Debug, Clone, PartialEq)]
pub struct Components {
    /// `Ω_k` (rad/m), midpoints of equal bands.
    pub omega: Vec<f64>,
    /// `sqrt(2 S_r(Ω_k) ΔΩ)` (m).
    pub amplitude: Vec<f64>,
    pub d_omega: f64,
}

impl Components {
    /// `count` bands over `[lo, hi]` rad/m of the one-sided spectrum `s_r`.
    pub fn new(lo: f64, hi: f64, count: usize, s_r: impl Fn(f64) -> f64) -> Self {
        let d_omega = (hi - lo) / count as f64;
        let omega: Vec<f64> = (0..count)
            .map(|k| lo + (k as f64 + 0.5) * d_omega)
            .collect();
        let amplitude = omega
            .iter()
            .map(|&w| (2.0 * s_r(w) * d_omega).sqrt())
            .collect();
        Components {
            omega,
            amplitude,
            d_omega,
        }
    }

    /// The variance every sample has on average: `Σ a_k²/2`.
    pub fn variance(&self) -> f64 {
        self.amplitude.iter().map(|a| 0.5 * a * a).sum()
    }
}

/// A sample's table grid: the DFT length `n` (one period `2π/ΔΩ` of at
/// least [`POINTS_PER_WAVELENGTH`] points per shortest wavelength), its
/// spacing and the points covering `[start, end]`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Grid {
    start: f64,
    n: usize,
    dx: f64,
    points: usize,
}

impl Grid {
    fn new(c: &Components, start: f64, end: f64) -> Self {
        let k = c.omega.len();
        let omega_max = c.omega.last().copied().unwrap_or(1.0) + 0.5 * c.d_omega;
        let period = 2.0 * PI / c.d_omega;
        let want_dx = 2.0 * PI / omega_max / POINTS_PER_WAVELENGTH;
        let n = ((period / want_dx).ceil() as usize)
            .max(k)
            .max(2)
            .next_power_of_two();
        let dx = period / n as f64;
        let points = ((end - start) / dx).ceil() as usize + 2;
        Grid {
            start,
            n,
            dx,
            points,
        }
    }

    /// `r`, `r'`, `r''` of the sample with phases `phases` at the grid's
    /// points into `tables[d][m]`.
    fn tabulate(
        &self,
        c: &Components,
        phases: &[f64],
        planner: &mut Transforms,
        mut tables: [&mut [f64]; 3],
    ) {
        let Grid {
            start,
            n,
            dx,
            points,
        } = *self;
        let k = c.omega.len();
        // r(x0 + mΔx) = Re[e^{iΩ_0 mΔx} Σ_k A_k e^{i2πkm/N}], A_k = a_k e^{i(Ω_k x0 + ϕ_k)}:
        // an inverse DFT per block of N points (Ω_0 the first component).
        let mut amplitudes = vec![Complex64::new(0.0, 0.0); k];
        let mut shifts = vec![Complex64::new(0.0, 0.0); n.min(points)];
        let mut inputs = vec![Complex64::new(0.0, 0.0); k];
        let mut out = vec![Complex64::new(0.0, 0.0); n.min(points)];
        // The grid may be longer than one period: tabulate block by block.
        let mut done = 0;
        while done < points {
            let x0 = start + done as f64 * dx;
            let count = (points - done).min(n);
            let dft = planner.dft(n, k, count);
            for (a, ((&w, &amp), &ph)) in amplitudes
                .iter_mut()
                .zip(c.omega.iter().zip(&c.amplitude).zip(phases))
            {
                *a = Complex64::from_polar(amp, w * x0 + ph);
            }
            // e^{iΩ_0 mΔx}, by rotation with an exact restart every 64 points.
            let rot = Complex64::from_polar(1.0, c.omega[0] * dx);
            let mut z = Complex64::new(1.0, 0.0);
            for (m, sh) in shifts.iter_mut().take(count).enumerate() {
                if m % 64 == 0 {
                    z = Complex64::from_polar(1.0, c.omega[0] * m as f64 * dx);
                }
                *sh = z;
                z *= rot;
            }
            for (deriv, table) in tables.iter_mut().enumerate() {
                for (j, (b, a)) in inputs.iter_mut().zip(&amplitudes).enumerate() {
                    let w = c.omega[j];
                    *b = match deriv {
                        0 => *a,
                        1 => Complex64::new(0.0, w) * a,
                        _ => -w * w * a,
                    };
                }
                dft.run(
                    &inputs,
                    &mut out[..count],
                    &mut planner.buf,
                    &mut planner.scratch,
                );
                for m in 0..count {
                    table[done + m] = (shifts[m] * out[m]).re;
                }
            }
            done += count;
        }
    }
}

/// One sample profile on `[start, start + len)`, tabulated for interpolation.
#[derive(Debug, Clone, PartialEq)]
pub struct Profile {
    start: f64,
    dx: f64,
    inv_dx: f64,
    r: Vec<f64>,
    r1: Vec<f64>,
    r2: Vec<f64>,
}

/// Phases `ϕ_k` of sample `index` of a run seeded `seed`.
pub fn phases(seed: u64, index: u64, count: usize) -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(index);
    (0..count).map(|_| 2.0 * PI * rng.random::<f64>()).collect()
}

impl Profile {
    /// Tabulates the sample with phases `phases` over `[start, end]` (m).
    pub fn new(c: &Components, phases: &[f64], start: f64, end: f64) -> Self {
        Self::with_planner(c, phases, start, end, &mut Transforms::default())
    }

    /// [`Profile::new`] with shared transforms: the samples of a batch
    /// share their plans and chirp kernels (which cost more than a sample's
    /// transform).
    pub fn with_planner(
        c: &Components,
        phases: &[f64],
        start: f64,
        end: f64,
        planner: &mut Transforms,
    ) -> Self {
        let g = Grid::new(c, start, end);
        let mut tables = [
            vec![0.0; g.points],
            vec![0.0; g.points],
            vec![0.0; g.points],
        ];
        let [r, r1, r2] = &mut tables;
        g.tabulate(c, phases, planner, [r, r1, r2]);
        let [r, r1, r2] = tables;
        Profile {
            start,
            dx: g.dx,
            inv_dx: 1.0 / g.dx,
            r,
            r1,
            r2,
        }
    }

    /// `(r(x), r'(x))` by cubic Hermite interpolation.
    pub fn eval(&self, x: f64) -> (f64, f64) {
        self.eval_with(&self.basis(x))
    }

    /// The interpolation interval and Hermite weights at `x`.
    pub fn basis(&self, x: f64) -> Basis {
        let (i, s) = locate(self.start, self.inv_dx, self.r.len(), x);
        hermite(i, s, self.dx)
    }

    /// `(r(x), r'(x))` for a basis from [`Profile::basis`] of this grid.
    pub fn eval_with(&self, b: &Basis) -> (f64, f64) {
        let (i, w) = (b.i, &b.w);
        let at = |f: &[f64], d: &[f64]| interpolate(w, f[i], d[i], f[i + 1], d[i + 1]);
        (at(&self.r, &self.r1), at(&self.r1, &self.r2))
    }
}

/// The first `m` outputs of a length-`n` inverse DFT whose inputs are zero
/// past the first `k`: `X[p] = Σ_{j<k} b_j e^{i2πjp/n}`.
///
/// A sample's grid covers the track, far shorter than the period `2π/ΔΩ`
/// the DFT length is set by, and the components are a few thousand of its
/// bins; so unless `k + m` nears `n`, Bluestein's chirp-z transform is
/// cheaper: with `w = e^{iπ/n}`, `2jp = j² + p² − (p − j)²` gives
/// `X[p] = w^{p²} Σ_j (b_j w^{j²}) w^{−(p−j)²}`, a linear convolution taken
/// as a circular one of length `l ≥ k + m − 1` (two FFTs of `l`; the
/// chirp's own transform is computed once per batch). The paper case's
/// samples take `l = 16384` instead of `n = 65536`.
enum Dft {
    Plain(Arc<dyn Fft<f64>>),
    Chirp {
        /// `w^{j²}` for `j < max(k, m)`, phases reduced modulo `2n` exactly.
        chirp: Vec<Complex64>,
        /// The transform of `w^{−q²}` at `q ≡ p − j (mod l)`, divided by `l`.
        kernel: Vec<Complex64>,
        forward: Arc<dyn Fft<f64>>,
        inverse: Arc<dyn Fft<f64>>,
    },
}

impl Dft {
    fn new(n: usize, k: usize, m: usize, planner: &mut FftPlanner<f64>) -> Self {
        let l = (k + m).saturating_sub(1).max(1).next_power_of_two();
        if 2 * l > n {
            return Dft::Plain(planner.plan_fft_inverse(n));
        }
        let two_n = 2 * n as u64;
        let chirp: Vec<Complex64> = (0..k.max(m) as u64)
            .map(|j| Complex64::from_polar(1.0, PI * ((j * j) % two_n) as f64 / n as f64))
            .collect();
        let mut kernel = vec![Complex64::new(0.0, 0.0); l];
        for (q, c) in chirp.iter().enumerate().take(m) {
            kernel[q] = c.conj();
        }
        for (q, c) in chirp.iter().enumerate().take(k).skip(1) {
            kernel[l - q] = c.conj();
        }
        let forward = planner.plan_fft_forward(l);
        forward.process(&mut kernel);
        let scale = 1.0 / l as f64;
        kernel.iter_mut().for_each(|c| *c *= scale);
        Dft::Chirp {
            chirp,
            kernel,
            forward,
            inverse: planner.plan_fft_inverse(l),
        }
    }

    /// `out[p] = X[p]` for `p < out.len()` from the `k` inputs `b`, with
    /// `buf` and `scratch` as work space.
    fn run(
        &self,
        b: &[Complex64],
        out: &mut [Complex64],
        buf: &mut Vec<Complex64>,
        scratch: &mut Vec<Complex64>,
    ) {
        let zero = Complex64::new(0.0, 0.0);
        let mut process = |fft: &Arc<dyn Fft<f64>>, buf: &mut [Complex64]| {
            scratch.resize(fft.get_inplace_scratch_len(), zero);
            fft.process_with_scratch(buf, scratch);
        };
        match self {
            Dft::Plain(fft) => {
                buf.clear();
                buf.resize(fft.len(), zero);
                buf[..b.len()].copy_from_slice(b);
                process(fft, buf);
                out.copy_from_slice(&buf[..out.len()]);
            }
            Dft::Chirp {
                chirp,
                kernel,
                forward,
                inverse,
            } => {
                buf.clear();
                buf.resize(kernel.len(), zero);
                for ((x, b), c) in buf.iter_mut().zip(b).zip(chirp) {
                    *x = b * c;
                }
                process(forward, buf);
                buf.iter_mut().zip(kernel).for_each(|(x, c)| *x *= c);
                process(inverse, buf);
                for ((o, x), c) in out.iter_mut().zip(buf.iter()).zip(chirp) {
                    *o = x * c;
                }
            }
        }
    }
}

/// FFT plans and chirp kernels shared by the samples of a batch.
pub struct Transforms {
    planner: FftPlanner<f64>,
    dfts: Vec<((usize, usize, usize), Arc<Dft>)>,
    buf: Vec<Complex64>,
    /// The FFTs' scratch, kept between calls (`Fft::process` would
    /// allocate and zero one per call).
    scratch: Vec<Complex64>,
}

impl Default for Transforms {
    fn default() -> Self {
        Transforms {
            planner: FftPlanner::new(),
            dfts: Vec::new(),
            buf: Vec::new(),
            scratch: Vec::new(),
        }
    }
}

impl Transforms {
    /// The transform of `n` points, `k` inputs and `m` outputs.
    fn dft(&mut self, n: usize, k: usize, m: usize) -> Arc<Dft> {
        if let Some((_, d)) = self.dfts.iter().find(|(key, _)| *key == (n, k, m)) {
            return d.clone();
        }
        let d = Arc::new(Dft::new(n, k, m, &mut self.planner));
        self.dfts.push(((n, k, m), d.clone()));
        d
    }
}

/// The profiles of a batch on one grid, their tables interleaved by lane
/// (`r[m * lanes + l]` for point `m`, lane `l`): one evaluation reads a
/// few contiguous rows instead of one scattered line per profile.
#[derive(Debug, Clone, PartialEq)]
pub struct ProfileBatch {
    grid: Profile,
    lanes: usize,
}

impl ProfileBatch {
    /// The samples of phases `phases` (one per lane) over `[start, end]`
    /// (m), tabulated straight into the interleaved tables: each lane's
    /// values are those of [`Profile::with_planner`].
    pub fn tabulate(
        c: &Components,
        phases: &[Vec<f64>],
        start: f64,
        end: f64,
        planner: &mut Transforms,
    ) -> Self {
        let g = Grid::new(c, start, end);
        let lanes = phases.len();
        let mut tables = [(); 3].map(|_| vec![0.0; g.points * lanes]);
        // Eight samples at a time into scratch tables, then written a
        // cache line (eight lanes) per point: scattering each sample over
        // the lanes' stride missed the cache on every value.
        const GROUP: usize = 8;
        let mut scratch = vec![[(); 3].map(|_| vec![0.0; g.points]); GROUP.min(lanes)];
        for (first, group) in phases
            .chunks(GROUP)
            .enumerate()
            .map(|(i, p)| (i * GROUP, p))
        {
            for (ph, own) in group.iter().zip(scratch.iter_mut()) {
                let [r, r1, r2] = own;
                g.tabulate(c, ph, planner, [r, r1, r2]);
            }
            for (t, table) in tables.iter_mut().enumerate() {
                for m in 0..g.points {
                    let row = &mut table[m * lanes + first..][..group.len()];
                    for (x, own) in row.iter_mut().zip(&scratch) {
                        *x = own[t][m];
                    }
                }
            }
        }
        let [r, r1, r2] = tables;
        ProfileBatch {
            grid: Profile {
                start,
                dx: g.dx,
                inv_dx: 1.0 / g.dx,
                r,
                r1,
                r2,
            },
            lanes,
        }
    }

    pub fn lanes(&self) -> usize {
        self.lanes
    }

    /// `r(x)` and `r'(x)` of every lane into `r`, `d`: the arithmetic of
    /// [`Profile::eval_with`], so the same bits.
    pub fn eval_into(&self, x: f64, r: &mut [f64], d: &mut [f64]) {
        let n = self.lanes;
        if n == 0 {
            return;
        }
        let g = &self.grid;
        let (i, s) = locate(g.start, g.inv_dx, g.r.len() / n.max(1), x);
        let Basis { w, .. } = hermite(i, s, g.dx);
        let (f0, f1) = (lane_row(&g.r, n, i), lane_row(&g.r, n, i + 1));
        let (d0, d1) = (lane_row(&g.r1, n, i), lane_row(&g.r1, n, i + 1));
        let (e0, e1) = (lane_row(&g.r2, n, i), lane_row(&g.r2, n, i + 1));
        for l in 0..n.min(r.len()).min(d.len()) {
            r[l] = interpolate(&w, f0[l], d0[l], f1[l], d1[l]);
            d[l] = interpolate(&w, d0[l], e0[l], d1[l], e1[l]);
        }
    }
}

/// Point `k`'s row of an interleaved table of `n` lanes.
fn lane_row(t: &[f64], n: usize, k: usize) -> &[f64] {
    &t[k * n..(k + 1) * n]
}

/// The interval `i` of a table of `points` points from `start`, spacing
/// `1/inv_dx`, holding `x`, and where in it (`0 ≤ s ≤ 1`, clamped to the
/// table).
fn locate(start: f64, inv_dx: f64, points: usize, x: f64) -> (usize, f64) {
    let s = ((x - start) * inv_dx).max(0.0);
    let i = (s.floor() as usize).min(points - 2);
    (i, s - i as f64)
}

/// The cubic Hermite interpolant of values `f0, f1` and slopes `d0, d1` at
/// an interval's ends, for weights from [`hermite`].
#[inline(always)]
fn interpolate(w: &[f64; 4], f0: f64, d0: f64, f1: f64, d1: f64) -> f64 {
    w[0] * f0 + w[1] * d0 + w[2] * f1 + w[3] * d1
}

/// The cubic Hermite weights at `s` of interval `i` of spacing `h`.
fn hermite(i: usize, s: f64, h: f64) -> Basis {
    let (s2, s3) = (s * s, s * s * s);
    Basis {
        i,
        w: [
            2.0 * s3 - 3.0 * s2 + 1.0,
            (s3 - 2.0 * s2 + s) * h,
            -2.0 * s3 + 3.0 * s2,
            (s3 - s2) * h,
        ],
    }
}

/// Where `x` falls in a profile's table and its cubic Hermite weights.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Basis {
    i: usize,
    w: [f64; 4],
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::track::FraSpectrum;

    fn direct(c: &Components, ph: &[f64], x: f64) -> (f64, f64) {
        c.omega
            .iter()
            .zip(&c.amplitude)
            .zip(ph)
            .fold((0.0, 0.0), |(r, d), ((&w, &a), &p)| {
                (r + a * (w * x + p).cos(), d - a * w * (w * x + p).sin())
            })
    }

    #[test]
    fn fft_profile_matches_the_direct_sum() {
        let s = FraSpectrum::class(6, 1.0).unwrap();
        let c = Components::new(2.0 * PI / 100.0, 2.0 * PI, 500, |w| s.spatial(w));
        let ph = phases(42, 3, 500);
        // Longer than one period 2π/ΔΩ ≈ 505 m: exercises the blocks.
        let p = Profile::new(&c, &ph, -300.0, 400.0);
        let (scale_r, scale_d) = (c.variance().sqrt(), 1e-3_f64);
        for x in [-299.9, -123.456, 0.0, 0.013, 77.7, 250.0, 399.0] {
            let (r, d) = p.eval(x);
            let (re, de) = direct(&c, &ph, x);
            assert!((r - re).abs() < 1e-5 * scale_r, "r({x}) {r} vs {re}");
            assert!(
                (d - de).abs() < 1e-4 * scale_d.max(de.abs()),
                "r'({x}) {d} vs {de}"
            );
        }
    }

    /// At its grid points the table is the sum of the cosines itself, to
    /// rounding, whichever transform built it: the chirp-z one for a short
    /// stretch of track, the plain FFT for whole periods (with the chirp-z
    /// one for the rest).
    #[test]
    fn grid_values_are_the_direct_sum() {
        let s = FraSpectrum::class(6, 1.0).unwrap();
        let c = Components::new(2.0 * PI / 100.0, 2.0 * PI, 500, |w| s.spatial(w));
        let ph = phases(42, 3, 500);
        let scale = c.variance().sqrt();
        for (start, end) in [(-20.0, 40.0), (-300.0, 900.0)] {
            let mut t = Transforms::default();
            let p = Profile::with_planner(&c, &ph, start, end, &mut t);
            let chirps = t
                .dfts
                .iter()
                .filter(|(_, d)| matches!(**d, Dft::Chirp { .. }));
            assert!(chirps.count() >= 1, "[{start}, {end}]");
            for m in (0..p.r.len()).step_by(37) {
                let x = start + m as f64 * p.dx;
                let (r, d) = direct(&c, &ph, x);
                assert!((p.r[m] - r).abs() < 1e-12 * scale, "r({x})");
                assert!((p.r1[m] - d).abs() < 1e-12 * scale * 2.0 * PI, "r'({x})");
            }
        }
    }

    /// The interleaved batch gives each sample's own profile values, bit
    /// for bit, inside the table and clamped at its ends.
    #[test]
    fn batch_evaluates_each_profile_exactly() {
        let s = FraSpectrum::class(6, 1.0).unwrap();
        let c = Components::new(2.0 * PI / 100.0, 2.0 * PI, 300, |w| s.spatial(w));
        let ph: Vec<Vec<f64>> = (0..5).map(|k| phases(7, k, 300)).collect();
        let profiles: Vec<Profile> = ph
            .iter()
            .map(|p| Profile::new(&c, p, -50.0, 80.0))
            .collect();
        let batch = ProfileBatch::tabulate(&c, &ph, -50.0, 80.0, &mut Transforms::default());
        assert_eq!(batch.lanes(), 5);
        let (mut r, mut d) = (vec![0.0; 5], vec![0.0; 5]);
        for x in [-60.0, -50.0, -12.345, 0.0, 33.3, 79.99, 95.0] {
            batch.eval_into(x, &mut r, &mut d);
            for (l, p) in profiles.iter().enumerate() {
                let (rv, dv) = p.eval(x);
                assert_eq!(
                    (r[l].to_bits(), d[l].to_bits()),
                    (rv.to_bits(), dv.to_bits())
                );
            }
        }
    }

    #[test]
    fn components_variance_matches_the_spectrum() {
        let s = FraSpectrum::class(5, 0.5).unwrap();
        let (lo, hi) = (2.0 * PI * 0.6 / 60.0, 2.0 * PI * 60.0 / 60.0);
        let c = Components::new(lo, hi, 2000, |w| s.spatial(w));
        let exact = s.variance_between(lo, hi);
        assert!(
            (c.variance() - exact).abs() < 5e-3 * exact,
            "{} vs {exact}",
            c.variance()
        );
    }

    #[test]
    fn streams_are_per_sample() {
        assert_eq!(phases(1, 5, 10), phases(1, 5, 10));
        assert_ne!(phases(1, 5, 10), phases(1, 6, 10));
        assert_ne!(phases(1, 5, 10), phases(2, 5, 10));
    }
}
