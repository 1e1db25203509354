//! The vehicle library: named vehicles with published parameters, so that a
//! study can say `preset: ice3_trailer` instead of typing a table. Every
//! entry cites where its numbers come from; values are as published (SI),
//! with the per-what convention of the suspension stated in the docs.

use super::system::Contact;
use super::vehicle::{ArticulatedParams, FourAxleParams, TwoAxleParams, Vehicle};

/// How a preset is built.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Layout {
    FourAxle(FourAxleParams),
    TwoAxle(TwoAxleParams),
    Articulated(ArticulatedParams),
}

/// One vehicle of the library.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Preset {
    /// Name used in study files.
    pub name: &'static str,
    /// What it is, in a few words.
    pub title: &'static str,
    /// Where the parameters come from.
    pub source: &'static str,
    pub layout: Layout,
    /// Wheel–rail contact per wheelset.
    pub contact: Contact,
}

impl Preset {
    pub fn vehicle(&self) -> Vehicle {
        match &self.layout {
            Layout::FourAxle(p) => Vehicle::four_axle(p),
            Layout::TwoAxle(p) => Vehicle::two_axle(p),
            Layout::Articulated(p) => Vehicle::articulated(p),
        }
    }
}

/// The seed paper's contact (Table 2), used by presets whose source gives none.
pub const PAPER_CONTACT: Contact = Contact {
    stiffness: 1.5e8,
    damping: 1.8e5,
};

/// Every vehicle of the library.
pub fn presets() -> &'static [Preset] {
    PRESETS
}

/// The preset called `name`.
pub fn preset(name: &str) -> Option<&'static Preset> {
    PRESETS.iter().find(|p| p.name == name)
}

/// Names of every preset, for error messages.
pub fn names() -> Vec<&'static str> {
    PRESETS.iter().map(|p| p.name).collect()
}

/// The ICE 3 end and intermediate cars (the same set in TTB-2D's C1 and C2367 files).
const ICE3_CAR: FourAxleParams = FourAxleParams {
    body_mass: 47800.0,
    body_pitch_inertia: 1_957_888.0,
    bogie_mass: 3500.0,
    bogie_pitch_inertia: 1715.0,
    wheelset_mass: 1800.0,
    primary_stiffness: 2.4e6,
    primary_damping: 2.0e4,
    secondary_stiffness: 7.0e5,
    secondary_damping: 4.0e4,
    half_bogie_distance: 8.6875,
    half_axle_distance: 1.25,
};

static PRESETS: &[Preset] = &[
    Preset {
        name: "paper",
        title: "Four-axle high-speed coach of the seed paper (= TTB-2D 'Shinkansen S300')",
        source: "Seed paper, Table 2, after Y.-S. Wu, Y.-B. Yang, Steady-state response and riding comfort of trains moving over a series of simply supported bridges, Engineering Structures 25 (2003) 251-265; the same set is TTB-2D's Shinkansen S300",
        layout: Layout::FourAxle(FourAxleParams::paper()),
        contact: PAPER_CONTACT,
    },
    Preset {
        name: "ice3_end",
        title: "ICE 3 / AVE S-103 (Siemens Velaro E) end car, C1 and C8",
        source: "D. Cantero, TTB-2D: Train-Track-Bridge interaction simulation tool for Matlab, SoftwareX 20 (2022) 101253, file TrainProp_AVE_S103_ICE3_Velaro_E_C1.m, after J. M. Goicolea (2014), Simplified mechanical description of AVE S-103 - ICE3 Velaro E high speed train, Universidad Politecnica de Madrid; the 3-D per-side suspension values doubled to one element per wheelset / per bogie as TTB-2D does",
        layout: Layout::FourAxle(ICE3_CAR),
        contact: PAPER_CONTACT,
    },
    Preset {
        name: "ice3_intermediate",
        title: "ICE 3 / AVE S-103 (Siemens Velaro E) intermediate car, C2, C3, C6, C7",
        source: "D. Cantero, TTB-2D: Train-Track-Bridge interaction simulation tool for Matlab, SoftwareX 20 (2022) 101253, file TrainProp_AVE_S103_ICE3_Velaro_E_C2367.m, after J. M. Goicolea (2014), Simplified mechanical description of AVE S-103 - ICE3 Velaro E high speed train, Universidad Politecnica de Madrid; the 3-D per-side suspension values doubled to one element per wheelset / per bogie as TTB-2D does",
        layout: Layout::FourAxle(ICE3_CAR),
        contact: PAPER_CONTACT,
    },
    Preset {
        name: "ice3_middle",
        title: "ICE 3 / AVE S-103 (Siemens Velaro E) middle car, C4, C5",
        source: "D. Cantero, TTB-2D: Train-Track-Bridge interaction simulation tool for Matlab, SoftwareX 20 (2022) 101253, file TrainProp_AVE_S103_ICE3_Velaro_E_C45.m, after J. M. Goicolea (2014), Simplified mechanical description of AVE S-103 - ICE3 Velaro E high speed train, Universidad Politecnica de Madrid; the 3-D per-side suspension values doubled to one element per wheelset / per bogie as TTB-2D does",
        layout: Layout::FourAxle(FourAxleParams {
            body_mass: 41200.0,
            body_pitch_inertia: 1_687_552.0,
            bogie_pitch_inertia: 1372.0,
            ..ICE3_CAR
        }),
        contact: PAPER_CONTACT,
    },
    Preset {
        name: "cn_emu_trailer",
        title: "Chinese high-speed EMU trailer car (Zeng et al. 2014)",
        source: "Z. Zeng, Z. Yu, Y. Zhao, W. Xu, L. Chen, P. Lou, Numerical simulation of vertical random vibration of train-slab track-bridge interaction system by PEM, Shock and Vibration 2014, 304219, Table 1 (2-D values: per wheelset / per bogie, confirmed by the natural frequencies the table prints)",
        layout: Layout::FourAxle(FourAxleParams {
            body_mass: 4.4e4,
            body_pitch_inertia: 2.7e6,
            bogie_mass: 2.4e3,
            bogie_pitch_inertia: 2.2e3,
            wheelset_mass: 2.4e3,
            primary_stiffness: 1.4e6,
            primary_damping: 8.0e4,
            secondary_stiffness: 6.0e5,
            secondary_damping: 8.0e4,
            half_bogie_distance: 8.6875,
            half_axle_distance: 1.25,
        }),
        contact: PAPER_CONTACT,
    },
    Preset {
        name: "cn_emu_motor",
        title: "Chinese high-speed EMU motor car (Zeng et al. 2014)",
        source: "Z. Zeng, Z. Yu, Y. Zhao, W. Xu, L. Chen, P. Lou, Numerical simulation of vertical random vibration of train-slab track-bridge interaction system by PEM, Shock and Vibration 2014, 304219, Table 1 (2-D values: per wheelset / per bogie, confirmed by the natural frequencies the table prints)",
        layout: Layout::FourAxle(FourAxleParams {
            body_mass: 4.8e4,
            body_pitch_inertia: 2.7e6,
            bogie_mass: 3.2e3,
            bogie_pitch_inertia: 7.2e3,
            wheelset_mass: 2.4e3,
            primary_stiffness: 2.08e6,
            primary_damping: 6.0e4,
            secondary_stiffness: 8.0e5,
            secondary_damping: 9.0e4,
            half_bogie_distance: 8.6875,
            half_axle_distance: 1.25,
        }),
        contact: PAPER_CONTACT,
    },
    Preset {
        name: "manchester_benchmark",
        title: "Manchester benchmark passenger coach (not high-speed; a standard reference vehicle)",
        source: "D. Cantero, TTB-2D: Train-Track-Bridge interaction simulation tool for Matlab, SoftwareX 20 (2022) 101253, file TrainProp_Manchester_BenchMark.m, after S. Iwnicki, Manchester benchmarks for rail vehicle simulation, Vehicle System Dynamics 30 (1998) 295-313; per-side values doubled as TTB-2D does",
        layout: Layout::FourAxle(FourAxleParams {
            body_mass: 32000.0,
            body_pitch_inertia: 1.97e6,
            bogie_mass: 2615.0,
            bogie_pitch_inertia: 1476.0,
            wheelset_mass: 1813.0,
            primary_stiffness: 2.4e6,
            primary_damping: 8.0e3,
            secondary_stiffness: 8.6e5,
            secondary_damping: 4.0e4,
            half_bogie_distance: 9.5,
            half_axle_distance: 1.28,
        }),
        contact: PAPER_CONTACT,
    },
];

/// A complete train of library vehicles: each car with the gap (m) from
/// the last wheelset of the car in front to its first (0 for the first).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Consist {
    pub name: &'static str,
    pub title: &'static str,
    pub source: &'static str,
    pub cars: &'static [(&'static str, f64)],
}

/// Between two ICE 3 cars: the body overhangs beyond the bogie centres
/// (3.7 m at an intermediate end, TTB-2D's `Body.Le`) less half a bogie's
/// axle spacing on each side: 3.7 + 3.7 − 2·1.25.
const ICE3_GAP: f64 = 4.9;
/// Between the cab ends of two coupled ICE 3 units (4.76 m overhang each).
const ICE3_COUPLED_GAP: f64 = 4.76 + 4.76 - 2.5;

const ICE3_SOURCE: &str = "D. Cantero, TTB-2D (SoftwareX 20 (2022) 101253), files TrainProp_AVE_S103_ICE3_Velaro_E_C1/C2367/C45/C8.m, after J. M. Goicolea (2014): the cars C1 … C8 and their overhangs Body.Le, placed end to end as TTB-2D's B43_ModelGeometry.m does";

/// One ICE 3 unit, C1 … C8.
const ICE3_UNIT: [(&str, f64); 8] = [
    ("ice3_end", 0.0),
    ("ice3_intermediate", ICE3_GAP),
    ("ice3_intermediate", ICE3_GAP),
    ("ice3_middle", ICE3_GAP),
    ("ice3_middle", ICE3_GAP),
    ("ice3_intermediate", ICE3_GAP),
    ("ice3_intermediate", ICE3_GAP),
    ("ice3_end", ICE3_GAP),
];

/// Two units, the second `gap` behind the first.
const fn coupled(unit: [(&'static str, f64); 8], gap: f64) -> [(&'static str, f64); 16] {
    let mut out = [("", 0.0); 16];
    let mut i = 0;
    while i < 8 {
        out[i] = unit[i];
        out[i + 8] = unit[i];
        i += 1;
    }
    out[8].1 = gap;
    out
}

const ICE3_DOUBLE: [(&str, f64); 16] = coupled(ICE3_UNIT, ICE3_COUPLED_GAP);

static CONSISTS: &[Consist] = &[
    Consist {
        name: "ice3_8car",
        title: "ICE 3 / AVE S-103 (Velaro E) unit of 8 cars: C1 end, C2–C3 intermediate, C4–C5 middle, C6–C7 intermediate, C8 end",
        source: ICE3_SOURCE,
        cars: &ICE3_UNIT,
    },
    Consist {
        name: "ice3_16car",
        title: "Two coupled ICE 3 / AVE S-103 units (double traction), 16 cars",
        source: ICE3_SOURCE,
        cars: &ICE3_DOUBLE,
    },
];

/// Every complete train of the library.
pub fn consists() -> &'static [Consist] {
    CONSISTS
}

/// The complete train called `name`.
pub fn consist(name: &str) -> Option<&'static Consist> {
    CONSISTS.iter().find(|c| c.name == name)
}

/// Names of every preset and consist, for error messages.
pub fn all_names() -> Vec<&'static str> {
    names()
        .into_iter()
        .chain(CONSISTS.iter().map(|c| c.name))
        .collect()
}

/// The `vehicles` command's listing: one block per preset (name, title,
/// DOFs, wheelsets, mass, wheelbase, contact and source), then the
/// complete trains.
pub fn listing() -> String {
    let mut s = String::new();
    for p in presets() {
        let v = p.vehicle();
        let mass: f64 = v
            .dofs
            .iter()
            .filter(|d| d.translational)
            .map(|d| d.inertia)
            .sum();
        s += &format!(
            "{}\n  {}\n  {} DOFs, {} wheelsets, {:.1} t, wheelbase {} m; contact k_c = {:e} N/m, c_c = {:e} N·s/m\n  source: {}\n\n",
            p.name,
            p.title,
            v.n_dofs(),
            v.wheelsets.len(),
            mass / 1000.0,
            v.wheelbase(),
            p.contact.stiffness,
            p.contact.damping,
            p.source
        );
    }
    s += "Complete trains (`train: [{preset: NAME}]`; `count` repeats the whole train):\n\n";
    for c in consists() {
        let cars: Vec<Vehicle> = c
            .cars
            .iter()
            .map(|(n, _)| preset(n).expect("consists name library presets").vehicle())
            .collect();
        let gaps: Vec<f64> = c.cars.iter().map(|x| x.1).collect();
        let train = Vehicle::train(&cars, &gaps);
        let mass: f64 = train
            .dofs
            .iter()
            .filter(|d| d.translational)
            .map(|d| d.inertia)
            .sum();
        let names: Vec<&str> = c.cars.iter().map(|x| x.0).collect();
        s += &format!(
            "{}\n  {}\n  {} cars ({}), {} wheelsets, {:.1} t, {} m from first to last wheelset; gaps {} m\n  source: {}\n\n",
            c.name,
            c.title,
            c.cars.len(),
            names.join(", "),
            train.wheelsets.len(),
            mass / 1000.0,
            crate::study::format_number(crate::study::number::round_sig(train.wheelbase())),
            gaps[1..]
                .iter()
                .map(|g| crate::study::format_number(*g))
                .collect::<Vec<_>>()
                .join(", "),
            c.source
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The ICE 3 unit: 8 cars of 19.875 m wheelbase with 4.9 m gaps, so
    /// 193.3 m from first to last wheelset; the overall length of the cars
    /// (2 × 25.835 + 6 × 24.775 = 200.32 m) is the unit's 200 m.
    #[test]
    fn the_ice3_unit_has_its_cars_and_gaps() {
        let c = consist("ice3_8car").unwrap();
        let cars: Vec<Vehicle> = c
            .cars
            .iter()
            .map(|(n, _)| preset(n).unwrap().vehicle())
            .collect();
        let gaps: Vec<f64> = c.cars.iter().map(|x| x.1).collect();
        let t = Vehicle::train(&cars, &gaps);
        assert_eq!(t.wheelsets.len(), 32);
        assert!((cars[0].wheelbase() - 19.875).abs() < 1e-12);
        assert!(
            (t.wheelbase() - (8.0 * 19.875 + 7.0 * 4.9)).abs() < 1e-9,
            "{}",
            t.wheelbase()
        );
        let overall: f64 = 2.0 * (17.375 + 4.76 + 3.7) + 6.0 * (17.375 + 2.0 * 3.7);
        assert!((overall - 200.32).abs() < 1e-9);
        for name in all_names() {
            assert_eq!(
                all_names().iter().filter(|n| **n == name).count(),
                1,
                "{name}"
            );
        }
        let d = consist("ice3_16car").unwrap();
        assert_eq!(d.cars.len(), 16);
        assert!((d.cars[8].1 - 7.02).abs() < 1e-12);
    }

    #[test]
    fn names_are_unique_and_vehicles_are_statically_stable() {
        let names = names();
        for (i, n) in names.iter().enumerate() {
            assert!(!names[..i].contains(n), "duplicate preset {n}");
        }
        for p in presets() {
            let v = p.vehicle();
            let loads = v.static_wheel_loads(&vec![p.contact.stiffness; v.wheelsets.len()], 9.81);
            let weight: f64 = v
                .dofs
                .iter()
                .filter(|d| d.translational)
                .map(|d| d.inertia * 9.81)
                .sum();
            let total: f64 = loads.iter().sum();
            assert!((total - weight).abs() < 1e-9 * weight, "{}", p.name);
            assert!(loads.iter().all(|&l| l > 0.0), "{}", p.name);
        }
    }

    /// The uncoupled bounce frequency of the car body,
    /// `sqrt(2 k_eff / m_b)/2π` with `k_eff = (1/k_2 + 1/(2 k_1))⁻¹`, is what
    /// Zeng et al. (2014) print in their Table 1: the check that the values
    /// are per wheelset / per bogie as our elements need.
    #[test]
    fn zeng_trailer_body_bounce_matches_the_printed_frequency() {
        let Layout::FourAxle(p) = preset("cn_emu_trailer").unwrap().layout else {
            panic!("four-axle");
        };
        let k = 1.0 / (1.0 / p.secondary_stiffness + 1.0 / (2.0 * p.primary_stiffness));
        let f = (2.0 * k / p.body_mass).sqrt() / (2.0 * std::f64::consts::PI);
        assert!((f - 0.75).abs() < 0.005, "{f}");
        let fb = ((2.0 * p.primary_stiffness + p.secondary_stiffness) / p.bogie_mass).sqrt()
            / (2.0 * std::f64::consts::PI);
        assert!((fb - 6.00).abs() < 0.02, "{fb}");
    }

    #[test]
    fn the_paper_preset_is_the_contract_vehicle() {
        let p = preset("paper").unwrap();
        assert_eq!(p.vehicle(), Vehicle::four_axle(&FourAxleParams::paper()));
    }
}
