//! Static influence lines of the bridge's beam: the bending moment or shear
//! at a section, or a support's reaction, under a unit downward load at
//! any point of the bridge, in closed form.
//!
//! Sign conventions (docs/physics.md): loads and deflections downward
//! positive; the bending moment sagging positive (tension at the bottom
//! fibre); the shear `V = dM/dx`; a reaction is the upward force the
//! support exerts on the bridge.
//!
//! On a span of length `l` (local `ξ` of the section, `a` of the load) with
//! end moments `M_L`, `M_R` the moment is the simply supported span's plus
//! the line between the end moments:
//!
//! ```text
//! M(ξ) = a(l − ξ)/l  (a ≤ ξ),   ξ(l − a)/l  (a > ξ),   + M_L (1 − ξ/l) + M_R ξ/l
//! V(ξ) = −a/l        (a < ξ),   (l − a)/l   (a ≥ ξ),   + (M_R − M_L)/l
//! ```
//!
//! (at `a = ξ` the shear takes its value just after the load has passed
//! the section, as outputs report right limits in time). Simply supported
//! spans have no end moments. A continuous beam pinned on every support
//! has its support moments from Clapeyron's three-moment equation, with
//! `f_s = l_s/EI_s`, at each inner support `k` between spans `k − 1` and `k`:
//!
//! ```text
//! f_{k−1} M_{k−1} + 2(f_{k−1} + f_k) M_k + f_k M_{k+1}
//!     = −a(l²_{k−1} − a²)/(l_{k−1} EI_{k−1})   (the load on span k − 1, a from its left end)
//!       −b(l²_k − b²)/(l_k EI_k)               (the load on span k, b from its right end)
//! ```
//!
//! and `M = 0` at the two ends. A support's reaction is the jump of the
//! shear over it, `R_k = V(X_k⁺) − V(X_k⁻)` (`V = 0` off the bridge): at a
//! support shared by two simply supported spans, the sum of both end
//! reactions.

/// What an influence line gives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Target {
    /// Bending moment (N·m per N) at `xi` (m) into span `span`.
    Moment { span: usize, xi: f64 },
    /// Shear force (N per N) at `xi` (m) into span `span`.
    Shear { span: usize, xi: f64 },
    /// Reaction (N per N) of support `support` (0-based from `x = 0`).
    Reaction { support: usize },
}

/// One span as the statics sees it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BeamSpan {
    pub length: f64,
    /// `EI` (N·m²).
    pub bending_stiffness: f64,
}

/// The influence line of one target, ready to evaluate at any load position.
#[derive(Debug, Clone, PartialEq)]
pub struct InfluenceLine {
    target: Target,
    spans: Vec<BeamSpan>,
    /// Continuous beams: for each support moment the target reads, its
    /// support and its row of the three-moment matrix's inverse (over the
    /// inner supports `1 … S − 1`). Empty for simply supported spans.
    rows: Vec<(usize, Vec<f64>)>,
}

impl InfluenceLine {
    /// The influence line of `target` on `spans` laid end to end, simply
    /// supported (`continuous = false`) or one beam pinned on every support.
    pub fn new(spans: &[BeamSpan], continuous: bool, target: Target) -> Self {
        let n = spans.len();
        let read: Vec<usize> = match target {
            Target::Moment { span, .. } | Target::Shear { span, .. } => vec![span, span + 1],
            Target::Reaction { support } => {
                (support.saturating_sub(1)..=(support + 1).min(n)).collect()
            }
        };
        let rows = if continuous && n > 1 {
            read.into_iter()
                .filter(|&k| k > 0 && k < n)
                .map(|k| (k, inverse_row(spans, k)))
                .collect()
        } else {
            Vec::new()
        };
        InfluenceLine {
            target,
            spans: spans.to_vec(),
            rows,
        }
    }

    /// The target's value under a unit downward load at `a` (m) into span
    /// `span`.
    pub fn at(&self, span: usize, a: f64) -> f64 {
        // A wheel counted on a span within rounding of its ends stands on
        // the span: outside it, the closed forms would drop its load.
        let a = a.clamp(0.0, self.spans[span].length);
        let support_moment = |k: usize| self.support_moment(k, span, a);
        // Shear just inside span `s` at `xi` (0 for a span off the bridge).
        let shear = |s: usize, xi: f64| {
            let l = self.spans[s].length;
            let free = match span == s {
                false => 0.0,
                true if a < xi => -a / l,
                true => (l - a) / l,
            };
            free + (support_moment(s + 1) - support_moment(s)) / l
        };
        match self.target {
            Target::Moment { span: s, xi } => {
                let l = self.spans[s].length;
                let free = match span == s {
                    false => 0.0,
                    true if a <= xi => a * (l - xi) / l,
                    true => xi * (l - a) / l,
                };
                free + support_moment(s) * (1.0 - xi / l) + support_moment(s + 1) * xi / l
            }
            Target::Shear { span: s, xi } => shear(s, xi),
            Target::Reaction { support: k } => {
                let after = if k < self.spans.len() {
                    shear(k, 0.0)
                } else {
                    0.0
                };
                let before = if k > 0 {
                    // Just before the span's end: a load exactly there has passed.
                    let s = k - 1;
                    let l = self.spans[s].length;
                    let free = if span == s { -a / l } else { 0.0 };
                    free + (support_moment(k) - support_moment(s)) / l
                } else {
                    0.0
                };
                after - before
            }
        }
    }

    /// The bending moment over support `k` under a unit load at `a` into
    /// span `span` (0 at the ends and on simply supported spans).
    fn support_moment(&self, k: usize, span: usize, a: f64) -> f64 {
        let Some((_, row)) = self.rows.iter().find(|(s, _)| *s == k) else {
            return 0.0;
        };
        let n = self.spans.len();
        let BeamSpan {
            length: l,
            bending_stiffness: ei,
        } = self.spans[span];
        // The load is on the right span of inner support `span` (b from the
        // span's right end) and on the left span of inner support `span + 1`.
        let mut m = 0.0;
        if span > 0 {
            let b = l - a;
            m -= row[span - 1] * b * (l * l - b * b) / (l * ei);
        }
        if span + 1 < n {
            m -= row[span] * a * (l * l - a * a) / (l * ei);
        }
        m
    }
}

/// Row `k` (an inner support, `1 … S − 1`) of the inverse of the
/// three-moment equation's matrix: the solution for the unit right-hand
/// side at `k` (the matrix is symmetric), by the Thomas algorithm (it is
/// diagonally dominant, so no pivoting).
fn inverse_row(spans: &[BeamSpan], k: usize) -> Vec<f64> {
    let n = spans.len() - 1;
    let f: Vec<f64> = spans
        .iter()
        .map(|s| s.length / s.bending_stiffness)
        .collect();
    // Equation j (0-based) is inner support j + 1.
    let diag: Vec<f64> = (0..n).map(|j| 2.0 * (f[j] + f[j + 1])).collect();
    let off: Vec<f64> = (0..n.saturating_sub(1)).map(|j| f[j + 1]).collect();
    let mut c = vec![0.0; n];
    let mut d = vec![0.0; n];
    for j in 0..n {
        let rhs = if j + 1 == k { 1.0 } else { 0.0 };
        let (sub, prev_c, prev_d) = if j == 0 {
            (0.0, 0.0, 0.0)
        } else {
            (off[j - 1], c[j - 1], d[j - 1])
        };
        let denom = diag[j] - sub * prev_c;
        c[j] = if j + 1 < n { off[j] / denom } else { 0.0 };
        d[j] = (rhs - sub * prev_d) / denom;
    }
    for j in (0..n.saturating_sub(1)).rev() {
        d[j] -= c[j] * d[j + 1];
    }
    d
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn equal(n: usize, l: f64) -> Vec<BeamSpan> {
        vec![
            BeamSpan {
                length: l,
                bending_stiffness: 2.0e11,
            };
            n
        ]
    }

    fn close(a: f64, b: f64, tol: f64) {
        assert!((a - b).abs() <= tol, "{a} vs {b}");
    }

    /// A simply supported span's moment line against its Fourier series
    /// (the static modal solution with every mode, `M = Σ (2/l) sin(k a)
    /// sin(k ξ)/k²`, `k = nπ/l`, whose tail is below `2l/(π²N)`), and the
    /// shear line against the moment line's slope in `ξ`.
    #[test]
    fn simply_supported_lines_are_the_sums_of_all_modes() {
        let spans = equal(1, 30.0);
        let l = 30.0;
        let n_terms = 20_000;
        for xi in [7.5, 15.0, 21.0] {
            let m = InfluenceLine::new(&spans, false, Target::Moment { span: 0, xi });
            let v = InfluenceLine::new(&spans, false, Target::Shear { span: 0, xi });
            let h = 1e-4;
            let slope = |a: f64| {
                let at =
                    |x: f64| InfluenceLine::new(&spans, false, Target::Moment { span: 0, xi: x });
                (at(xi + h).at(0, a) - at(xi - h).at(0, a)) / (2.0 * h)
            };
            for a in [1.0, 7.0, 15.0, 16.0, 29.0] {
                let series: f64 = (1..=n_terms)
                    .map(|n| {
                        let k = n as f64 * PI / l;
                        2.0 / l * (k * a).sin() * (k * xi).sin() / (k * k)
                    })
                    .sum();
                close(m.at(0, a), series, 2.0 * l / (PI * PI * n_terms as f64));
                if (a - xi).abs() > 2.0 * h {
                    close(v.at(0, a), slope(a), 1e-9);
                }
            }
        }
        // At the section the shear is the right limit: the load has passed.
        let v = InfluenceLine::new(&spans, false, Target::Shear { span: 0, xi: 10.0 });
        close(v.at(0, 10.0), 2.0 / 3.0, 1e-15);
        close(v.at(0, 10.0 - 1e-9), -1.0 / 3.0, 1e-9);
    }

    #[test]
    fn reactions_of_simply_supported_spans_share_the_load() {
        let spans = equal(3, 30.0);
        let r: Vec<InfluenceLine> = (0..4)
            .map(|k| InfluenceLine::new(&spans, false, Target::Reaction { support: k }))
            .collect();
        // 10 m into span 2 (span index 1): supports 1 and 2 carry it.
        let at: Vec<f64> = r.iter().map(|r| r.at(1, 10.0)).collect();
        close(at[0], 0.0, 1e-15);
        close(at[1], 2.0 / 3.0, 1e-15);
        close(at[2], 1.0 / 3.0, 1e-15);
        close(at[3], 0.0, 1e-15);
        // On a shared support the whole load, from either side, also for a
        // wheel counted on a span within rounding of its end.
        close(r[1].at(0, 30.0), 1.0, 1e-15);
        close(r[1].at(1, 0.0), 1.0, 1e-15);
        close(r[1].at(1, -1e-12), 1.0, 1e-15);
        close(r[1].at(0, 30.0 + 1e-12), 1.0, 1e-15);
    }

    /// Two equal spans, the load at the middle of the first: the classical
    /// `M_B = −3PL/32`, `R_A = 13P/32`, `R_B = 11P/16`, `R_C = −3P/32`, the
    /// moment under the load `13PL/64`.
    #[test]
    fn two_continuous_spans_match_the_textbook() {
        let l = 30.0;
        let spans = equal(2, l);
        let line = |t| InfluenceLine::new(&spans, true, t);
        let mb = line(Target::Moment { span: 0, xi: l });
        close(mb.at(0, l / 2.0), -3.0 * l / 32.0, 1e-12);
        let under = line(Target::Moment {
            span: 0,
            xi: l / 2.0,
        });
        close(under.at(0, l / 2.0), 13.0 * l / 64.0, 1e-12);
        for (k, r) in [(0, 13.0 / 32.0), (1, 11.0 / 16.0), (2, -3.0 / 32.0)] {
            close(
                line(Target::Reaction { support: k }).at(0, l / 2.0),
                r,
                1e-14,
            );
        }
    }

    /// Three equal spans, the load at the middle of the centre span:
    /// `M_B = M_C = −0.075 PL`.
    #[test]
    fn three_continuous_spans_match_the_table() {
        let l = 20.0;
        let spans = equal(3, l);
        for (span, xi) in [(0, l), (2, 0.0)] {
            let m = InfluenceLine::new(&spans, true, Target::Moment { span, xi });
            close(m.at(1, l / 2.0), -0.075 * l, 1e-12);
        }
    }

    /// Unequal spans and stiffnesses: the reactions balance the load and its
    /// moment about `x = 0`, and the moment over each inner support found
    /// from the reactions to its left is the line's.
    #[test]
    fn continuous_lines_are_in_equilibrium() {
        let spans = [
            BeamSpan {
                length: 25.0,
                bending_stiffness: 1.5e11,
            },
            BeamSpan {
                length: 40.0,
                bending_stiffness: 4.0e11,
            },
            BeamSpan {
                length: 30.0,
                bending_stiffness: 2.0e11,
            },
        ];
        let starts = [0.0, 25.0, 65.0, 95.0];
        let r: Vec<InfluenceLine> = (0..4)
            .map(|k| InfluenceLine::new(&spans, true, Target::Reaction { support: k }))
            .collect();
        for (span, a) in [(0, 5.0), (1, 13.0), (1, 39.0), (2, 29.5)] {
            let x = starts[span] + a;
            let rs: Vec<f64> = r.iter().map(|r| r.at(span, a)).collect();
            close(rs.iter().sum::<f64>(), 1.0, 1e-12);
            close(
                rs.iter().zip(starts).map(|(r, xk)| r * xk).sum::<f64>(),
                x,
                1e-10,
            );
            for k in 1..3 {
                let from_left: f64 = (0..k).map(|j| rs[j] * (starts[k] - starts[j])).sum::<f64>()
                    - (starts[k] - x).max(0.0);
                let m = InfluenceLine::new(
                    &spans,
                    true,
                    Target::Moment {
                        span: k - 1,
                        xi: spans[k - 1].length,
                    },
                );
                close(m.at(span, a), from_left, 1e-10);
            }
        }
    }
}
