//! A measured vertical track profile `r(x)` (m, downward positive as in the
//! docs/study-format.md, "Deterministic studies"): tabulated points interpolated by a C¹ cubic Hermite
//! spline, so that the contact's rate `v·r'(x)` is continuous.

/// A profile tabulated at strictly increasing `x`.
#[derive(Debug, Clone, PartialEq)]
pub struct MeasuredProfile {
    x: Vec<f64>,
    r: Vec<f64>,
    /// `r'` at every point: the three-point (non-uniform) finite difference
    /// inside, one-sided at the ends — exact for quadratics.
    slope: Vec<f64>,
}

impl MeasuredProfile {
    /// The profile through `(x_i, r_i)`; `x` must increase strictly (the error
    /// names the first row, 1-based among the data rows, that does not).
    pub fn new(x: Vec<f64>, r: Vec<f64>) -> Result<Self, String> {
        if x.len() != r.len() || x.len() < 2 {
            return Err(format!(
                "a profile needs at least two rows of x, r; got {} x and {} r values",
                x.len(),
                r.len()
            ));
        }
        if let Some(i) = (1..x.len()).find(|&i| x[i] <= x[i - 1]) {
            return Err(format!(
                "x must increase from row to row: data row {} has x = {} m after x = {} m",
                i + 1,
                x[i],
                x[i - 1]
            ));
        }
        let n = x.len();
        let d = |i: usize| (r[i + 1] - r[i]) / (x[i + 1] - x[i]);
        let mut slope = vec![0.0; n];
        if n == 2 {
            slope.fill(d(0));
        } else {
            for i in 1..n - 1 {
                let (h0, h1) = (x[i] - x[i - 1], x[i + 1] - x[i]);
                slope[i] = (h1 * d(i - 1) + h0 * d(i)) / (h0 + h1);
            }
            let (h0, h1) = (x[1] - x[0], x[2] - x[1]);
            slope[0] = ((2.0 * h0 + h1) * d(0) - h0 * d(1)) / (h0 + h1);
            let (h0, h1) = (x[n - 2] - x[n - 3], x[n - 1] - x[n - 2]);
            slope[n - 1] = ((2.0 * h1 + h0) * d(n - 2) - h1 * d(n - 3)) / (h0 + h1);
        }
        Ok(MeasuredProfile { x, r, slope })
    }

    /// `(first x, last x)`, m.
    pub fn range(&self) -> (f64, f64) {
        (self.x[0], self.x[self.x.len() - 1])
    }

    /// Smallest spacing between rows, m.
    pub fn min_spacing(&self) -> f64 {
        self.x
            .windows(2)
            .map(|w| w[1] - w[0])
            .fold(f64::INFINITY, f64::min)
    }

    /// `(r(x), r'(x))`; constant extrapolation outside the table (the loader
    /// refuses a profile that does not cover the wheels' path).
    pub fn eval(&self, x: f64) -> (f64, f64) {
        let n = self.x.len();
        if x <= self.x[0] {
            return (self.r[0], 0.0);
        }
        if x >= self.x[n - 1] {
            return (self.r[n - 1], 0.0);
        }
        let i = self.x.partition_point(|&xi| xi <= x) - 1;
        let h = self.x[i + 1] - self.x[i];
        let s = (x - self.x[i]) / h;
        let (s2, s3) = (s * s, s * s * s);
        let (f0, f1, m0, m1) = (self.r[i], self.r[i + 1], self.slope[i], self.slope[i + 1]);
        let value = (2.0 * s3 - 3.0 * s2 + 1.0) * f0
            + (s3 - 2.0 * s2 + s) * h * m0
            + (-2.0 * s3 + 3.0 * s2) * f1
            + (s3 - s2) * h * m1;
        let deriv = ((6.0 * s2 - 6.0 * s) * f0
            + (3.0 * s2 - 4.0 * s + 1.0) * h * m0
            + (-6.0 * s2 + 6.0 * s) * f1
            + (3.0 * s2 - 2.0 * s) * h * m1)
            / h;
        (value, deriv)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reproduces_a_cubic_free_table_and_interpolates_a_cosine() {
        // Quadratics are exact (the slopes are exact, Hermite reproduces cubics).
        let x: Vec<f64> = vec![0.0, 0.3, 1.0, 1.2, 2.5, 3.0];
        let q = |x: f64| 2.0 - 0.5 * x + 0.75 * x * x;
        let p = MeasuredProfile::new(x.clone(), x.iter().map(|&x| q(x)).collect()).unwrap();
        for xs in [0.1, 0.7, 1.1, 2.0, 2.9] {
            let (r, d) = p.eval(xs);
            assert!((r - q(xs)).abs() < 1e-12, "r({xs})");
            assert!((d - (-0.5 + 1.5 * xs)).abs() < 1e-12, "r'({xs})");
        }
        // A 10 m wave sampled every 5 cm: errors O(h³) relative.
        let w = 2.0 * std::f64::consts::PI / 10.0;
        let x: Vec<f64> = (0..=400).map(|i| i as f64 * 0.05).collect();
        let p =
            MeasuredProfile::new(x.clone(), x.iter().map(|&x| (w * x).cos()).collect()).unwrap();
        for xs in [1.234, 7.777, 13.01] {
            let (r, d) = p.eval(xs);
            assert!((r - (w * xs).cos()).abs() < 1e-6, "r({xs})");
            assert!((d + w * (w * xs).sin()).abs() < 1e-4 * w, "r'({xs})");
        }
    }

    #[test]
    fn refuses_non_increasing_x_naming_the_row() {
        let e = MeasuredProfile::new(vec![0.0, 1.0, 1.0], vec![0.0; 3]).unwrap_err();
        assert!(
            e.contains("data row 3") && e.contains("x = 1 m after x = 1 m"),
            "{e}"
        );
        assert!(MeasuredProfile::new(vec![0.0], vec![0.0]).is_err());
    }
}
