//! The HSLM-A universal trains of EN 1991-2 Annex E (moving point forces for
//! the dynamic check of high-speed railway bridges).
//!
//! Table E.1 (A1…A10): `N` intermediate coaches, coach length `D` (m), bogie
//! axle spacing `d` (m), point force `P` (kN) per axle. Layout (Figure E.1),
//! front to back: a power car with four axles at spacings 3 m, 11 m, 3 m;
//! 3.525 m to the first axle of the end coach; the end coach (its outer
//! bogie, `d`, then its articulated end); `N` articulated intermediate coaches
//! whose `N + 1` shared bogies are `D` apart centre to centre; the mirrored end
//! coach and power car. Bogies: `2 + (N + 1)`, so `2(N + 3) + 8 = 2N + 14`
//! axles. The end coach is `D` long from the coupling point (midway in the
//! 3.525 m gap) to the centre of its articulated bogie, so its outer bogie
//! centre lies `D − 3.525/2 − d/2` from that articulation.
//!
//! Source of the table: EN 1991-2:2003, Table E.1, as reproduced in the
//! Eurocode dynamic-analysis literature (e.g. ERRI D214/RP9). We could not
//! open the standard itself here; the values below are the ones widely
//! quoted, and the layout was cross-checked against the HSLM-A builder of the
//! public TrainLoad project (michalzeg/TrainLoad, `HSLMABuilder.ts`), which
//! uses the same 3/11/3 m power car, 3.525 m gap and end-coach length.

/// One HSLM-A train.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HslmTrain {
    /// `A1` … `A10`.
    pub name: &'static str,
    /// Number of intermediate coaches `N`.
    pub coaches: u32,
    /// Coach length `D` (m).
    pub coach_length: f64,
    /// Bogie axle spacing `d` (m).
    pub axle_spacing: f64,
    /// Point force `P` per axle (N).
    pub force: f64,
}

const fn t(name: &'static str, coaches: u32, d_big: f64, d: f64, p_kn: f64) -> HslmTrain {
    HslmTrain {
        name,
        coaches,
        coach_length: d_big,
        axle_spacing: d,
        force: p_kn * 1e3,
    }
}

/// EN 1991-2 Table E.1.
pub const HSLM_A: [HslmTrain; 10] = [
    t("A1", 18, 18.0, 2.0, 170.0),
    t("A2", 17, 19.0, 3.5, 200.0),
    t("A3", 16, 20.0, 2.0, 180.0),
    t("A4", 15, 21.0, 3.0, 190.0),
    t("A5", 14, 22.0, 2.0, 170.0),
    t("A6", 13, 23.0, 2.0, 180.0),
    t("A7", 13, 24.0, 2.0, 190.0),
    t("A8", 12, 25.0, 2.5, 190.0),
    t("A9", 11, 26.0, 2.0, 210.0),
    t("A10", 11, 27.0, 2.0, 210.0),
];

/// Power-car axle spacings (m), front to back.
const POWER_CAR: [f64; 3] = [3.0, 11.0, 3.0];
/// Last power-car axle to first end-coach axle (m).
const COUPLING_GAP: f64 = 3.525;

impl HslmTrain {
    /// `A1` … `A10` by name.
    pub fn by_name(name: &str) -> Option<HslmTrain> {
        HSLM_A.iter().copied().find(|t| t.name == name)
    }

    /// Distance of every axle behind the leading one (m), front to back:
    /// `e_k ≥ 0`, `e_0 = 0` (the model's wheel offsets).
    pub fn axle_offsets(&self) -> Vec<f64> {
        let d = self.axle_spacing;
        let big = self.coach_length;
        // Front: power car, coupling gap, end coach's outer bogie, then on
        // to the front axle of the first articulated bogie.
        let front = [
            POWER_CAR[0],
            POWER_CAR[1],
            POWER_CAR[2],
            COUPLING_GAP,
            d,
            big - COUPLING_GAP / 2.0 - 1.5 * d,
        ];
        let mut gaps: Vec<f64> = front.to_vec();
        for b in 0..=self.coaches {
            gaps.push(d);
            if b < self.coaches {
                gaps.push(big - d);
            }
        }
        gaps.extend(front.iter().rev());
        let mut x = 0.0;
        let mut offsets = vec![0.0];
        for g in gaps {
            x += g;
            offsets.push(x);
        }
        offsets
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axle_count_and_layout_follow_figure_e1() {
        for t in HSLM_A {
            let e = t.axle_offsets();
            let n = t.coaches as usize;
            assert_eq!(e.len(), 2 * n + 14, "{}", t.name);
            let gaps: Vec<f64> = e.windows(2).map(|w| w[1] - w[0]).collect();
            assert!(gaps.iter().all(|&g| g > 0.0), "{}: {gaps:?}", t.name);
            // Symmetric train.
            for (a, b) in gaps.iter().zip(gaps.iter().rev()) {
                assert!((a - b).abs() < 1e-12, "{}: not symmetric", t.name);
            }
            for (g, want) in gaps.iter().zip([3.0, 11.0, 3.0, 3.525]) {
                assert!((g - want).abs() < 1e-12, "{}: {gaps:?}", t.name);
            }
            // Articulated bogies (axle pairs 4..4+N+1) are D apart, centre to centre.
            let centre = |b: usize| 0.5 * (e[6 + 2 * b] + e[7 + 2 * b]);
            for b in 0..n {
                assert!((centre(b + 1) - centre(b) - t.coach_length).abs() < 1e-12);
            }
            // End coach: coupling point (mid gap) to the first articulation = D.
            let coupling = e[3] + 3.525 / 2.0;
            assert!((centre(0) - coupling - t.coach_length).abs() < 1e-12);
            // Total: two power cars (17 m of axles each), two gaps, two end
            // coaches (D from coupling to articulation) and N·D between.
            let total = 2.0 * 17.0
                + 2.0 * 3.525
                + 2.0 * (t.coach_length - 3.525 / 2.0)
                + n as f64 * t.coach_length;
            assert!((e[e.len() - 1] - total).abs() < 1e-9, "{}", t.name);
        }
        assert_eq!(HslmTrain::by_name("A4").map(|t| t.coaches), Some(15));
        assert!(HslmTrain::by_name("A11").is_none());
    }
}
