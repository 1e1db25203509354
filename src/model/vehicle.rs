//! Rail vehicles as data: rigid bodies (one mass per DOF), suspension
//! elements (spring + dashpot between body points) and wheelsets.
//!
//! The paper's 10-DOF vehicle (Fig. 2, Appendix A) is one instance, built by
//! [`Vehicle::four_axle`]; its matrices come out of element assembly
//! `Σ k·BᵀB`, never typed in, so other vehicles only need other data.

use nalgebra::DMatrix;

/// One generalised coordinate of a vehicle.
#[derive(Debug, Clone, PartialEq)]
pub struct Dof {
    /// Name used by study outputs, e.g. `body.bounce`.
    pub name: String,
    /// Mass (kg) for a bounce DOF or pitch inertia (kg·m²) for a pitch DOF.
    pub inertia: f64,
    /// Whether gravity acts on this DOF (translations yes, rotations no).
    pub translational: bool,
}

/// A linear spring–dashpot whose elongation is `B·u` (`B` a sparse row).
#[derive(Debug, Clone, PartialEq)]
pub struct Element {
    pub stiffness: f64,
    pub damping: f64,
    /// Non-zero entries `(dof, coefficient)` of the row `B`.
    pub terms: Vec<(usize, f64)>,
}

/// A wheelset: the DOF that carries its vertical displacement and its
/// distance `e_i` behind the leading wheelset.
#[derive(Debug, Clone, PartialEq)]
pub struct Wheelset {
    pub dof: usize,
    /// `e_i` (m): wheelset i is at `x_i(t) = v·t − e_i`.
    pub offset: f64,
}

/// A vehicle: DOFs, suspension elements and wheelsets (front to back).
#[derive(Debug, Clone, PartialEq)]
pub struct Vehicle {
    pub dofs: Vec<Dof>,
    pub elements: Vec<Element>,
    pub wheelsets: Vec<Wheelset>,
}

/// Parameters of the paper's four-axle vehicle (Table 2).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FourAxleParams {
    pub body_mass: f64,
    pub body_pitch_inertia: f64,
    pub bogie_mass: f64,
    pub bogie_pitch_inertia: f64,
    pub wheelset_mass: f64,
    pub primary_stiffness: f64,
    pub primary_damping: f64,
    pub secondary_stiffness: f64,
    pub secondary_damping: f64,
    /// `a` (m): bogie centres at `±a` from the body centre.
    pub half_bogie_distance: f64,
    /// `b` (m): wheelsets at `±b` from their bogie centre.
    pub half_axle_distance: f64,
}

impl FourAxleParams {
    /// The vehicle of the seed paper (Table 2, after Wu & Yang 2003).
    pub const fn paper() -> Self {
        Self {
            body_mass: 41750.0,
            body_pitch_inertia: 2.08e6,
            bogie_mass: 3040.0,
            bogie_pitch_inertia: 3930.0,
            wheelset_mass: 1780.0,
            primary_stiffness: 1.18e6,
            primary_damping: 3.92e4,
            secondary_stiffness: 5.3e5,
            secondary_damping: 9.02e4,
            half_bogie_distance: 8.75,
            half_axle_distance: 1.25,
        }
    }
}

/// Parameters of a two-axle wagon (body on two wheelsets, one suspension stage).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TwoAxleParams {
    pub body_mass: f64,
    pub body_pitch_inertia: f64,
    pub wheelset_mass: f64,
    /// Suspension per wheelset (both sides), N/m and N·s/m.
    pub suspension_stiffness: f64,
    pub suspension_damping: f64,
    /// `a` (m): wheelsets at `±a` from the body centre.
    pub half_wheelbase: f64,
}

/// Parameters of an articulated unit (see [`Vehicle::articulated`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArticulatedParams {
    /// Number of car bodies `n ≥ 1` (on `n + 1` bogies).
    pub bodies: usize,
    pub body_mass: f64,
    pub body_pitch_inertia: f64,
    pub bogie_mass: f64,
    pub bogie_pitch_inertia: f64,
    pub wheelset_mass: f64,
    /// Per wheelset (both sides).
    pub primary_stiffness: f64,
    pub primary_damping: f64,
    /// Per body end (both sides).
    pub secondary_stiffness: f64,
    pub secondary_damping: f64,
    /// `a` (m): a body's bogie centres at `±a` from its centre.
    pub half_bogie_distance: f64,
    /// `b` (m): wheelsets at `±b` from their bogie centre.
    pub half_axle_distance: f64,
}

/// DOF names of the four-axle vehicle in the model's order (docs/study-format.md).
pub const FOUR_AXLE_DOFS: [&str; 10] = [
    "body.bounce",
    "body.pitch",
    "bogie1.bounce",
    "bogie1.pitch",
    "bogie2.bounce",
    "bogie2.pitch",
    "wheel1",
    "wheel2",
    "wheel3",
    "wheel4",
];

impl Vehicle {
    /// The 10-DOF vehicle of paper Fig. 2, DOFs
    /// `[z_b, θ_b, z_t1, θ_t1, z_t2, θ_t2, z_w1..z_w4]`.
    ///
    /// Pitch is positive when the front goes down, so a point `s` ahead of a
    /// body centre moves by `z + s·θ`. Secondary elements join body point
    /// `±a` to bogie centres, primary elements join bogie point `±b` to
    /// wheelsets; wheelset offsets are `e = [0, 2b, 2a, 2a + 2b]`.
    pub fn four_axle(p: &FourAxleParams) -> Self {
        let (a, b) = (p.half_bogie_distance, p.half_axle_distance);
        let inertias = [
            p.body_mass,
            p.body_pitch_inertia,
            p.bogie_mass,
            p.bogie_pitch_inertia,
            p.bogie_mass,
            p.bogie_pitch_inertia,
            p.wheelset_mass,
            p.wheelset_mass,
            p.wheelset_mass,
            p.wheelset_mass,
        ];
        let dofs = FOUR_AXLE_DOFS
            .iter()
            .zip(inertias)
            .map(|(name, inertia)| Dof {
                name: (*name).to_string(),
                inertia,
                translational: !name.ends_with("pitch"),
            })
            .collect();
        let secondary = |bogie: usize, arm: f64| Element {
            stiffness: p.secondary_stiffness,
            damping: p.secondary_damping,
            terms: vec![(0, 1.0), (1, arm), (bogie, -1.0)],
        };
        let primary = |bogie: usize, arm: f64, wheel: usize| Element {
            stiffness: p.primary_stiffness,
            damping: p.primary_damping,
            terms: vec![(bogie, 1.0), (bogie + 1, arm), (wheel, -1.0)],
        };
        let elements = vec![
            secondary(2, a),
            secondary(4, -a),
            primary(2, b, 6),
            primary(2, -b, 7),
            primary(4, b, 8),
            primary(4, -b, 9),
        ];
        let offsets = [0.0, 2.0 * b, 2.0 * a, 2.0 * a + 2.0 * b];
        let wheelsets = offsets
            .iter()
            .enumerate()
            .map(|(i, &offset)| Wheelset { dof: 6 + i, offset })
            .collect();
        Vehicle {
            dofs,
            elements,
            wheelsets,
        }
    }

    /// A two-axle wagon (no bogies): DOFs `[z_b, θ_b, z_w1, z_w2]` named
    /// `body.bounce body.pitch wheel1 wheel2`; one suspension element joins
    /// body point `±a` to each wheelset, so the offsets are `e = [0, 2a]`.
    pub fn two_axle(p: &TwoAxleParams) -> Self {
        let a = p.half_wheelbase;
        let dof = |name: &str, inertia: f64| Dof {
            name: name.to_string(),
            inertia,
            translational: !name.ends_with("pitch"),
        };
        let dofs = vec![
            dof("body.bounce", p.body_mass),
            dof("body.pitch", p.body_pitch_inertia),
            dof("wheel1", p.wheelset_mass),
            dof("wheel2", p.wheelset_mass),
        ];
        let element = |arm: f64, wheel: usize| Element {
            stiffness: p.suspension_stiffness,
            damping: p.suspension_damping,
            terms: vec![(0, 1.0), (1, arm), (wheel, -1.0)],
        };
        Vehicle {
            dofs,
            elements: vec![element(a, 2), element(-a, 3)],
            wheelsets: vec![
                Wheelset {
                    dof: 2,
                    offset: 0.0,
                },
                Wheelset {
                    dof: 3,
                    offset: 2.0 * a,
                },
            ],
        }
    }

    /// An articulated unit of `n` car bodies on `n + 1` bogies (Jacobs
    /// bogies): body `j` rests on bogie `j` at its front (`+a`) and on bogie
    /// `j + 1` at its rear (`−a`), so the inner bogies are shared. Each
    /// body end has its own secondary element (a shared bogie carries two);
    /// each bogie has two wheelsets at `±b` on primary elements.
    /// DOFs: `body1.bounce body1.pitch … bogie1.bounce bogie1.pitch …
    /// wheel1 … wheel{2n+2}`; offsets `e = 2a(k−1) + {0, 2b}` for bogie `k`.
    pub fn articulated(p: &ArticulatedParams) -> Self {
        let (n, a, b) = (p.bodies, p.half_bogie_distance, p.half_axle_distance);
        let mut dofs = Vec::new();
        let mut push = |name: String, inertia: f64| {
            dofs.push(Dof {
                translational: !name.ends_with("pitch"),
                name,
                inertia,
            });
            dofs.len() - 1
        };
        let bodies: Vec<usize> = (1..=n)
            .map(|j| {
                let z = push(format!("body{j}.bounce"), p.body_mass);
                push(format!("body{j}.pitch"), p.body_pitch_inertia);
                z
            })
            .collect();
        let bogies: Vec<usize> = (1..=n + 1)
            .map(|k| {
                let z = push(format!("bogie{k}.bounce"), p.bogie_mass);
                push(format!("bogie{k}.pitch"), p.bogie_pitch_inertia);
                z
            })
            .collect();
        let wheels: Vec<usize> = (1..=2 * (n + 1))
            .map(|w| push(format!("wheel{w}"), p.wheelset_mass))
            .collect();
        let mut elements = Vec::new();
        for (j, &body) in bodies.iter().enumerate() {
            for (arm, bogie) in [(a, bogies[j]), (-a, bogies[j + 1])] {
                elements.push(Element {
                    stiffness: p.secondary_stiffness,
                    damping: p.secondary_damping,
                    terms: vec![(body, 1.0), (body + 1, arm), (bogie, -1.0)],
                });
            }
        }
        let mut wheelsets = Vec::new();
        for (k, &bogie) in bogies.iter().enumerate() {
            for (m, arm) in [b, -b].into_iter().enumerate() {
                let wheel = wheels[2 * k + m];
                elements.push(Element {
                    stiffness: p.primary_stiffness,
                    damping: p.primary_damping,
                    terms: vec![(bogie, 1.0), (bogie + 1, arm), (wheel, -1.0)],
                });
                wheelsets.push(Wheelset {
                    dof: wheel,
                    offset: 2.0 * a * k as f64 + 2.0 * b * m as f64,
                });
            }
        }
        Vehicle {
            dofs,
            elements,
            wheelsets,
        }
    }

    /// Vehicles coupled into a train, in running order: `gaps[k]` (m) is the
    /// distance from the last wheelset of vehicle `k − 1` to the first
    /// wheelset of vehicle `k` (`gaps[0]` is ignored). Vehicles are not
    /// joined mechanically (couplers carry no vertical load in this model);
    /// they share the track and the bridge. DOFs are renamed
    /// `vehicle{k}.<name>` (1-based), wheelsets are numbered through the train.
    pub fn train(vehicles: &[Vehicle], gaps: &[f64]) -> Self {
        let mut train = Vehicle {
            dofs: Vec::new(),
            elements: Vec::new(),
            wheelsets: Vec::new(),
        };
        for (k, (v, &gap)) in vehicles.iter().zip(gaps).enumerate() {
            let base = train.dofs.len();
            let first = v.wheelsets.first().map_or(0.0, |w| w.offset);
            let shift = match train.wheelsets.last() {
                Some(last) => last.offset + gap - first,
                None => -first,
            };
            train.dofs.extend(v.dofs.iter().map(|d| Dof {
                name: format!("vehicle{}.{}", k + 1, d.name),
                ..d.clone()
            }));
            train.elements.extend(v.elements.iter().map(|e| Element {
                terms: e.terms.iter().map(|&(d, c)| (d + base, c)).collect(),
                ..e.clone()
            }));
            train.wheelsets.extend(v.wheelsets.iter().map(|w| Wheelset {
                dof: w.dof + base,
                offset: w.offset + shift,
            }));
        }
        train
    }

    /// Distance from the first to the last wheelset (m).
    pub fn wheelbase(&self) -> f64 {
        match (self.wheelsets.first(), self.wheelsets.last()) {
            (Some(f), Some(l)) => l.offset - f.offset,
            _ => 0.0,
        }
    }

    pub fn n_dofs(&self) -> usize {
        self.dofs.len()
    }

    /// Index of a DOF by its output name (`body.bounce`, `wheel3`, …).
    pub fn dof_index(&self, name: &str) -> Option<usize> {
        self.dofs.iter().position(|d| d.name == name)
    }

    /// Diagonal mass matrix `m_v` (paper Eq. A1).
    pub fn mass_diagonal(&self) -> Vec<f64> {
        self.dofs.iter().map(|d| d.inertia).collect()
    }

    /// Assembled suspension matrices `(c_v, k_v) = Σ (c, k)·BᵀB`.
    pub fn suspension_matrices(&self) -> (DMatrix<f64>, DMatrix<f64>) {
        let n = self.n_dofs();
        let mut c = DMatrix::zeros(n, n);
        let mut k = DMatrix::zeros(n, n);
        for e in &self.elements {
            for &(i, bi) in &e.terms {
                for &(j, bj) in &e.terms {
                    c[(i, j)] += e.damping * bi * bj;
                    k[(i, j)] += e.stiffness * bi * bj;
                }
            }
        }
        (c, k)
    }

    /// Static wheel loads `P_i` (N) from gravity `g`: the vehicle resting on
    /// rigid track with contact springs `k_c` under every wheelset. For a
    /// statically determinate vehicle such as the paper's this is
    /// `(m_b/4 + m_t/2 + m_w)·g` whatever `k_c`. `contact_stiffness[i]` is
    /// the contact spring under wheelset `i`.
    pub fn static_wheel_loads(&self, contact_stiffness: &[f64], g: f64) -> Vec<f64> {
        let n = self.n_dofs();
        let (_, mut k) = self.suspension_matrices();
        for (w, &kc) in self.wheelsets.iter().zip(contact_stiffness) {
            k[(w.dof, w.dof)] += kc;
        }
        let weight = nalgebra::DVector::from_iterator(
            n,
            self.dofs
                .iter()
                .map(|d| if d.translational { d.inertia * g } else { 0.0 }),
        );
        let settle = k
            .lu()
            .solve(&weight)
            .expect("a vehicle with contact springs under every wheelset is statically stable");
        self.wheelsets
            .iter()
            .zip(contact_stiffness)
            .map(|(w, &kc)| kc * settle[w.dof])
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn assembly_reproduces_appendix_a_entries() {
        let p = FourAxleParams::paper();
        let v = Vehicle::four_axle(&p);
        let (c, k) = v.suspension_matrices();
        let (a, b) = (p.half_bogie_distance, p.half_axle_distance);
        let (k1, k2) = (p.primary_stiffness, p.secondary_stiffness);
        assert_eq!(k[(0, 0)], 2.0 * k2);
        assert_eq!(k[(1, 1)], 2.0 * a * a * k2);
        assert_eq!(k[(0, 2)], -k2);
        assert_eq!(k[(1, 2)], -a * k2);
        assert_eq!(k[(1, 4)], a * k2);
        assert_eq!(k[(2, 2)], k2 + 2.0 * k1);
        assert_eq!(k[(3, 3)], 2.0 * b * b * k1);
        assert_eq!(k[(3, 6)], -b * k1);
        assert_eq!(k[(3, 7)], b * k1);
        assert_eq!(k[(6, 6)], k1);
        assert_eq!(c[(2, 2)], p.secondary_damping + 2.0 * p.primary_damping);
        assert!((&k - k.transpose()).abs().max() == 0.0);
    }

    #[test]
    fn train_shifts_offsets_and_renames() {
        let v = Vehicle::four_axle(&FourAxleParams::paper());
        let t = Vehicle::train(&[v.clone(), v.clone(), v.clone()], &[0.0, 7.5, 7.5]);
        assert_eq!(t.n_dofs(), 30);
        assert_eq!(t.wheelsets.len(), 12);
        assert_eq!(t.dof_index("vehicle2.body.bounce"), Some(10));
        assert_eq!(t.dof_index("vehicle3.wheel4"), Some(29));
        // vehicle 2's first wheelset: 20 m (vehicle 1's wheelbase) + 7.5 m.
        assert_eq!(t.wheelsets[4].offset, 27.5);
        assert_eq!(t.wheelsets[11].offset, 3.0 * 20.0 + 2.0 * 7.5);
        assert_eq!(t.elements[6].terms, vec![(10, 1.0), (11, 8.75), (12, -1.0)]);
        // Uncoupled vehicles: the train's static loads are each vehicle's.
        let loads = t.static_wheel_loads(&[1.5e8; 12], 9.8);
        for l in loads {
            assert!((l - 134_627.5).abs() < 1e-6, "{l}");
        }
    }

    #[test]
    fn two_axle_static_loads_split_the_weight() {
        let p = TwoAxleParams {
            body_mass: 20_000.0,
            body_pitch_inertia: 1e5,
            wheelset_mass: 1_000.0,
            suspension_stiffness: 1e6,
            suspension_damping: 1e4,
            half_wheelbase: 4.5,
        };
        let v = Vehicle::two_axle(&p);
        assert_eq!(v.wheelbase(), 9.0);
        for l in v.static_wheel_loads(&[1e9; 2], 10.0) {
            assert!((l - 110_000.0).abs() < 1e-6, "{l}");
        }
    }

    #[test]
    fn articulated_shared_bogies_carry_two_half_bodies() {
        let p = ArticulatedParams {
            bodies: 3,
            body_mass: 30_000.0,
            body_pitch_inertia: 1e6,
            bogie_mass: 2_000.0,
            bogie_pitch_inertia: 2e3,
            wheelset_mass: 1_500.0,
            primary_stiffness: 1e6,
            primary_damping: 1e4,
            secondary_stiffness: 5e5,
            secondary_damping: 1e4,
            half_bogie_distance: 9.35,
            half_axle_distance: 1.5,
        };
        let v = Vehicle::articulated(&p);
        assert_eq!(v.n_dofs(), 3 * 2 + 4 * 2 + 8);
        assert_eq!(v.wheelsets.len(), 8);
        assert_eq!(v.wheelsets[2].offset, 18.7);
        assert_eq!(v.wheelsets[7].offset, 3.0 * 18.7 + 3.0);
        let g = 10.0;
        let loads = v.static_wheel_loads(&[1e9; 8], g);
        // End bogies carry half a body, inner bogies two halves.
        let end = (p.body_mass / 2.0 + p.bogie_mass) * g / 2.0 + p.wheelset_mass * g;
        let inner = (p.body_mass + p.bogie_mass) * g / 2.0 + p.wheelset_mass * g;
        for (i, l) in loads.iter().enumerate() {
            let want = if (2..6).contains(&i) { inner } else { end };
            assert!((l - want).abs() < 1e-6 * want, "wheel {i}: {l} vs {want}");
        }
    }

    #[test]
    fn static_loads_are_a_quarter_of_the_weight() {
        let p = FourAxleParams::paper();
        let v = Vehicle::four_axle(&p);
        let loads = v.static_wheel_loads(&[1.5e8; 4], 9.8);
        let total = p.body_mass + 2.0 * p.bogie_mass + 4.0 * p.wheelset_mass;
        for l in loads {
            assert!((l - total * 9.8 / 4.0).abs() < 1e-6, "{l}");
            assert!((l - 134_627.5).abs() < 1e-6);
        }
    }
}
