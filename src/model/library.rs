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

/// The `vehicles` command's listing: one block per preset (name, title,
/// DOFs, wheelsets, mass, wheelbase, contact and source).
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
    s
}

#[cfg(test)]
mod tests {
    use super::*;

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
