//! A long train on a long viaduct through the narrowed kernels
//! ([`crate::model::Activity`]) and through the plain lane kernel: every
//! solve from rest gives the same bits both ways, while cars and spans
//! drop out and come in (CI-sized: six coaches, eight spans, 100
//! frequencies).

use super::frf::solve_exact_narrowed;
use super::mean::solve_mean_narrowed;
use super::monte_carlo::{LaneProfile, simulate_profiles_narrowed};
use super::schedule::{Schedule, TimeGrid};
use super::step_rule::auto_substeps;
use crate::model::{
    Activity, Bridge, Contact, FourAxleParams, Observable, Quantity, System, Vehicle,
};

const COACHES: usize = 6;
const SPANS: usize = 8;

/// Six of the paper's coaches at 100 m/s over eight of its spans, with
/// outputs on the first car, midspans 1 and 5 and the last wheel, and a
/// window until the train has left the bridge.
fn long_case() -> (System, Schedule, Vec<Observable>) {
    let coach = Vehicle::four_axle(&FourAxleParams::paper());
    let vehicle = Vehicle::train(&vec![coach; COACHES], &[7.5; COACHES]);
    let bridge = Bridge::simply_supported(&[(30.0, 2.459e11, 3.14e4, 0.01); SPANS], 5);
    let contact = Contact {
        stiffness: 1.5e8,
        damping: 1.8e5,
    };
    let sys = System::new(vehicle, bridge, contact, 100.0, 9.81);
    let end = (30.0 * SPANS as f64 + sys.vehicle.wheelbase()) / sys.speed + 0.05;
    let grid = TimeGrid::new(end, 0.002);
    let substeps = auto_substeps(&sys, &grid, 60.0);
    let schedule = Schedule::new(grid, substeps, &sys.crossing_times(grid.end()));
    let observables = vec![
        Observable::Dof {
            dof: 0,
            quantity: Quantity::Acceleration,
        },
        Observable::bridge_point(&sys, 0, 0.5, Quantity::Displacement),
        Observable::bridge_point(&sys, 4, 0.5, Quantity::Acceleration),
        Observable::ContactForce {
            wheel: sys.n_wheels() - 1,
        },
    ];
    (sys, schedule, observables)
}

/// The narrowing leaves out a large share of the rows over the window:
/// the test below exercises it, not a case where every row stays formed.
fn narrowed_share(sys: &System, schedule: &Schedule, obs: &[Observable]) -> f64 {
    let act = Activity::new(sys, obs).expect("a train moving forward over contiguous spans");
    let mut cfg = sys.new_configuration();
    let (mut formed, mut all) = (0, 0);
    for s in schedule.intervals.iter().flatten() {
        sys.configure(s.t, s.side(), &mut cfg);
        act.restrict(sys, s.side(), &mut cfg);
        formed += cfg.live.vehicle_dofs.len() + cfg.live.modes.len();
        all += sys.n_dofs();
    }
    1.0 - formed as f64 / all as f64
}

#[test]
fn a_long_train_gives_the_plain_kernels_bits() {
    let (sys, schedule, obs) = long_case();
    let share = narrowed_share(&sys, &schedule, &obs);
    assert!(share > 0.2, "only {share} of the rows left out");
    let freqs: Vec<f64> = (0..100).map(|j| 0.6 + 0.6 * j as f64).collect();
    let narrow = solve_exact_narrowed(&sys, &schedule, &freqs, &obs, true);
    let plain = solve_exact_narrowed(&sys, &schedule, &freqs, &obs, false);
    assert!(narrow.re.iter().any(|&x| x != 0.0));
    assert_eq!(narrow, plain);
    let narrow = solve_mean_narrowed(&sys, &schedule, &obs, true);
    assert_eq!(narrow, solve_mean_narrowed(&sys, &schedule, &obs, false));
    assert!(narrow.series(1).iter().any(|&x| x != 0.0));
}

/// A smooth track profile per lane.
struct Wave(f64);

impl LaneProfile for Wave {
    fn eval(&self, x: f64) -> (f64, f64) {
        let k = 0.2 + 0.05 * self.0;
        (1e-3 * (k * x).sin(), 1e-3 * k * (k * x).cos())
    }
}

#[test]
fn a_long_train_samples_the_plain_kernels_bits() {
    let (sys, schedule, obs) = long_case();
    let run = |narrow: bool| {
        let profiles: Vec<Wave> = (0..8).map(|l| Wave(l as f64)).collect();
        simulate_profiles_narrowed(&sys, &schedule, &obs, profiles, 0.5, &[], narrow)
    };
    let narrow = run(true);
    assert!(narrow.values.iter().any(|&x| x != 0.0));
    assert_eq!(narrow, run(false));
}
