//! The result of one FRF job: every output's complex amplitude `o(ω, t_n)`
//! over a chunk of frequencies and the output grid, in split real and
//! imaginary arrays, with buffers reused from the worker's last chunk.

use num_complex::Complex64;
use std::cell::RefCell;

/// Output amplitudes `o(ω, t)` of a chunk of frequencies on the output grid.
#[derive(Debug, Clone, PartialEq)]
pub struct FrfChunk {
    pub freqs_hz: Vec<f64>,
    /// Number of output times.
    pub times: usize,
    /// Number of outputs.
    pub outputs: usize,
    /// Real parts, `re[(o * times + n) * freqs + j]`.
    pub re: Vec<f64>,
    /// Imaginary parts, same layout.
    pub im: Vec<f64>,
}

thread_local! {
    /// The buffers of this thread's last dropped chunk. A worker runs chunk
    /// after chunk of one size; a fresh allocation each time costs more in
    /// page faults (the allocator hands large blocks back to the kernel)
    /// than the solve's output writes.
    static SPARE: RefCell<Vec<Vec<f64>>> = const { RefCell::new(Vec::new()) };
}

/// Largest buffer kept for reuse (values, 32 MB): the chunks of long,
/// many-output cases are left to the allocator rather than pinned per
/// worker for the rest of the run.
const SPARE_MAX: usize = 1 << 22;

/// `len` zeros, in a spare buffer of this thread when it has one.
fn zeroed_buffer(len: usize) -> Vec<f64> {
    let spare = SPARE.try_with(|s| s.borrow_mut().pop()).ok().flatten();
    match spare {
        Some(mut v) => {
            v.clear();
            v.resize(len, 0.0);
            v
        }
        None => vec![0.0; len],
    }
}

impl Drop for FrfChunk {
    fn drop(&mut self) {
        let bufs = [std::mem::take(&mut self.re), std::mem::take(&mut self.im)];
        // Fails only while the thread itself is going away.
        let _ = SPARE.try_with(|s| {
            let mut s = s.borrow_mut();
            for v in bufs {
                if s.len() < 2 && v.capacity() > 0 && v.capacity() <= SPARE_MAX {
                    s.push(v);
                }
            }
        });
    }
}

impl FrfChunk {
    pub(crate) fn zeros(freqs_hz: &[f64], times: usize, outputs: usize) -> Self {
        let len = outputs * times * freqs_hz.len();
        FrfChunk {
            freqs_hz: freqs_hz.to_vec(),
            times,
            outputs,
            re: zeroed_buffer(len),
            im: zeroed_buffer(len),
        }
    }

    fn index(&self, output: usize, n: usize, j: usize) -> usize {
        (output * self.times + n) * self.freqs_hz.len() + j
    }

    /// `o(ω_j, t_n)` of output `output`.
    pub fn amplitude(&self, output: usize, n: usize, j: usize) -> Complex64 {
        let i = self.index(output, n, j);
        Complex64::new(self.re[i], self.im[i])
    }

    /// `|o(ω_j, t_n)|²`.
    pub fn norm_sqr(&self, output: usize, n: usize, j: usize) -> f64 {
        let i = self.index(output, n, j);
        self.re[i] * self.re[i] + self.im[i] * self.im[i]
    }

    /// The largest difference from `other` in output `output`, over the
    /// largest magnitude of that output here (tests of one solve against
    /// another).
    #[cfg(test)]
    pub(crate) fn max_diff_over_peak(&self, other: &FrfChunk, output: usize) -> f64 {
        let per = self.times * self.freqs_hz.len();
        let r = output * per..(output + 1) * per;
        let (re, im) = (&self.re[r.clone()], &self.im[r.clone()]);
        let peak = re.iter().chain(im).fold(0.0f64, |m, x| m.max(x.abs()));
        let diff = r
            .map(|i| {
                (self.re[i] - other.re[i])
                    .abs()
                    .max((self.im[i] - other.im[i]).abs())
            })
            .fold(0.0f64, f64::max);
        diff / peak
    }

    /// Stores lanes `[re_0 … re_{L−1}, im_0 … im_{L−1}]` of one output at `t_n`.
    pub(crate) fn store(&mut self, output: usize, n: usize, lanes: &[f64]) {
        let l = self.freqs_hz.len();
        let i = self.index(output, n, 0);
        self.re[i..i + l].copy_from_slice(&lanes[..l]);
        self.im[i..i + l].copy_from_slice(&lanes[l..]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_chunk_after_a_dropped_one_gets_its_buffers_back_zeroed() {
        let f = [1.0, 2.0, 3.0];
        let mut a = FrfChunk::zeros(&f, 4, 2);
        a.re.fill(7.0);
        a.im.fill(-7.0);
        let (pr, pi) = (a.re.as_ptr(), a.im.as_ptr());
        drop(a);
        let b = FrfChunk::zeros(&f, 3, 2);
        assert_eq!((b.re.len(), b.im.len()), (18, 18));
        assert!(b.re.iter().chain(&b.im).all(|&x| x == 0.0));
        let mut reused = [b.re.as_ptr(), b.im.as_ptr()];
        reused.sort();
        let mut spare = [pr, pi];
        spare.sort();
        assert_eq!(
            reused, spare,
            "the same thread reuses the dropped chunk's buffers"
        );
    }
}
