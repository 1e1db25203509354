//! The bridge's internal forces through the solvers, against what does
//! not depend on the modes: at crawl speed the mean moment, shear and
//! reactions are the static influence lines of the wheel loads (closed
//! forms for simply supported spans, the three-moment equation for a
//! continuous beam); the reactions balance the wheel loads and the
//! bridge's inertia;
//! at speed the moment's σ converges as modes are added; the narrowed and
//! plain kernels and the Monte Carlo engine agree.

use super::frf::{solve_exact, solve_exact_narrowed};
use super::mean::{solve_mean, solve_mean_narrowed};
use super::schedule::{Schedule, TimeGrid};
use super::step_rule::auto_substeps;
use crate::model::bridge::Target;
use crate::model::{
    Bridge, Contact, ForceKind, FourAxleParams, InternalForce, Observable, Quantity, System,
    Vehicle,
};
use std::f64::consts::PI;

const SPAN: (f64, f64, f64, f64) = (30.0, 2.459e11, 3.14e4, 0.01);

fn coach_on(bridge: Bridge, speed: f64) -> System {
    System::new(
        Vehicle::four_axle(&FourAxleParams::paper()),
        bridge,
        Contact {
            stiffness: 1.5e8,
            damping: 1.8e5,
        },
        speed,
        9.8,
    )
}

fn schedule(sys: &System, end: f64, step: f64, max_hz: f64) -> Schedule {
    let grid = TimeGrid::new(end, step);
    let substeps = auto_substeps(sys, &grid, max_hz);
    Schedule::new(grid, substeps, &sys.crossing_times(grid.end()))
}

fn section(sys: &System, span: usize, fraction: f64, kind: ForceKind) -> Observable {
    let f = InternalForce::section(&sys.bridge, sys.mode_dof(0), span, fraction, kind);
    Observable::Internal(Box::new(f.expect("analytic spans")))
}

fn reaction(sys: &System, support: usize) -> Observable {
    let f = InternalForce::reaction(&sys.bridge, sys.mode_dof(0), support);
    Observable::Internal(Box::new(f.expect("analytic spans")))
}

/// `Σ_i P_i IL(x_i(t))` over the wheels on the bridge at `t`.
fn static_sum(sys: &System, t: f64, il: impl Fn(usize, f64) -> f64) -> f64 {
    (0..sys.n_wheels())
        .filter_map(|i| {
            let x = sys.wheel_position(i, t);
            let span = sys.bridge.span_at(x)?;
            Some(sys.static_loads[i] * il(span, x - sys.bridge.spans[span].start))
        })
        .sum()
}

/// The largest gap between the mean and the static sum, over the peak.
fn crawl_error(sys: &System, sch: &Schedule, mean: &[f64], il: impl Fn(usize, f64) -> f64) -> f64 {
    let want: Vec<f64> = (0..sch.grid.len())
        .map(|n| static_sum(sys, sch.grid.time(n), &il))
        .collect();
    let peak = want.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    assert!(peak > 0.0);
    mean.iter()
        .zip(&want)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max)
        / peak
}

/// Simply supported spans, five modes each, the coach at 2.5 m/s over the
/// first span: the mean midspan and quarter-span moments, the quarter-span
/// shear and the end reaction are the closed-form influence lines of the
/// wheel loads within 1 % of their peaks (the modal sum alone misses the
/// moment by a few per cent and the reaction by tens).
#[test]
fn at_crawl_speed_the_mean_forces_are_the_static_influence_lines() {
    let sys = coach_on(Bridge::simply_supported(&[SPAN; 3], 5), 2.5);
    let end = (30.0 + sys.vehicle.wheelbase()) / sys.speed;
    let sch = schedule(&sys, end, 0.01, 20.0);
    let obs = vec![
        section(&sys, 0, 0.5, ForceKind::BendingMoment),
        section(&sys, 0, 0.25, ForceKind::BendingMoment),
        section(&sys, 0, 0.25, ForceKind::ShearForce),
        reaction(&sys, 0),
    ];
    let mean = solve_mean(&sys, &sch, &obs);
    let l = SPAN.0;
    // Sagging moment at ξ under a load at a; shear V = dM/dx (a load on
    // the section has passed it); upward end reaction.
    let moment = |xi: f64| {
        move |span: usize, a: f64| match span {
            0 if a <= xi => a * (l - xi) / l,
            0 => xi * (l - a) / l,
            _ => 0.0,
        }
    };
    let shear = |xi: f64| {
        move |span: usize, a: f64| match span {
            0 if a < xi => -a / l,
            0 => (l - a) / l,
            _ => 0.0,
        }
    };
    let end_reaction = |span: usize, a: f64| if span == 0 { (l - a) / l } else { 0.0 };
    let errors = [
        crawl_error(&sys, &sch, mean.series(0), moment(0.5 * l)),
        crawl_error(&sys, &sch, mean.series(1), moment(0.25 * l)),
        crawl_error(&sys, &sch, mean.series(2), shear(0.25 * l)),
        crawl_error(&sys, &sch, mean.series(3), end_reaction),
    ];
    for (o, e) in errors.iter().enumerate() {
        // The shear line jumps by P as a wheel passes the section, which an
        // output step of 2.5 cm cannot place exactly: within 2 % there.
        let tol = if o == 2 { 0.02 } else { 0.01 };
        assert!(*e < tol, "output {o}: {e:e} of the peak");
    }
}

/// A continuous beam over three spans (the middle one longer and stiffer):
/// at crawl speed the hogging moment over the first inner support, the
/// sagging moment in the middle span and the inner reaction are the
/// three-moment equation's influence lines of the wheel loads within 1 %.
#[test]
fn at_crawl_speed_a_continuous_beam_follows_its_influence_lines() {
    let spans = [SPAN, (40.0, 4.0e11, 3.6e4, 0.01), SPAN];
    let sys = coach_on(Bridge::continuous(&spans, 9), 4.0);
    let end = (100.0 + sys.vehicle.wheelbase()) / sys.speed;
    let sch = schedule(&sys, end, 0.01, 20.0);
    let obs = vec![
        section(&sys, 0, 1.0, ForceKind::BendingMoment),
        section(&sys, 1, 0.5, ForceKind::BendingMoment),
        reaction(&sys, 1),
    ];
    let targets = [
        Target::Moment { span: 0, xi: 30.0 },
        Target::Moment { span: 1, xi: 20.0 },
        Target::Reaction { support: 1 },
    ];
    let mean = solve_mean(&sys, &sch, &obs);
    for (o, t) in targets.into_iter().enumerate() {
        let line = sys.bridge.influence_line(t).unwrap();
        let e = crawl_error(&sys, &sch, mean.series(o), |s, a| line.at(s, a));
        assert!(e < 0.01, "output {o}: {e:e} of the peak");
    }
    // The support moment hogs while the coach is on the first span.
    let hog = mean.series(0).iter().fold(0.0f64, |m, &x| m.min(x));
    assert!(hog < -1e5, "{hog}");
}

/// The four reactions of three simply supported spans balance the wheel
/// forces on the bridge and the bridge's inertia and damping forces at
/// every time, at the paper's 60 m/s: `Σ_k R_k = Σ_i Q_i − Σ_n (∫ m φ_n dx
/// / m_n)(m_n q̈_n + c_n q̇_n)` (the distributed forces of each mode, `∫ m
/// φ_n = 2mL/(nπ)` for odd `n`, 0 for even), the loads and modes read
/// from the solve's other outputs.
#[test]
fn the_reactions_balance_the_loads_and_the_inertia() {
    let sys = coach_on(Bridge::simply_supported(&[SPAN; 3], 5), 60.0);
    let sch = schedule(&sys, 2.0, 0.002, 60.0);
    let mut obs: Vec<Observable> = (0..4).map(|k| reaction(&sys, k)).collect();
    obs.extend((0..4).map(|wheel| Observable::ContactForce { wheel }));
    let modes = sys.bridge.n_modes();
    for quantity in [Quantity::Velocity, Quantity::Acceleration] {
        obs.extend((0..modes).map(|m| Observable::Dof {
            dof: sys.mode_dof(m),
            quantity,
        }));
    }
    let mean = solve_mean(&sys, &sch, &obs);
    let total: f64 = sys.static_loads.iter().sum();
    let (l, m) = (SPAN.0, SPAN.2);
    let mut largest_inertia = 0.0f64;
    for k in 0..sch.grid.len() {
        let t = sch.grid.time(k);
        let at = |o: usize| mean.series(o)[k];
        let loads: f64 = (0..4)
            .filter(|&i| sys.bridge.span_at(sys.wheel_position(i, t)).is_some())
            .map(|i| at(4 + i))
            .sum();
        let inertia: f64 = sys
            .bridge
            .modes
            .iter()
            .enumerate()
            .map(|(j, mode)| {
                let n = mode.n as f64;
                let share = m * l * (1.0 - (n * PI).cos()) / (n * PI) / mode.mass;
                let (qd, qdd) = (at(8 + j), at(8 + modes + j));
                share * (mode.mass * qdd + mode.damping * qd)
            })
            .sum();
        largest_inertia = largest_inertia.max(inertia.abs());
        let sum: f64 = (0..4).map(at).sum();
        assert!(
            (sum - (loads - inertia)).abs() < 1e-9 * total,
            "t = {t}: {sum} vs {loads} − {inertia}"
        );
    }
    // The inertia matters at speed: the reactions alone are not the loads.
    assert!(largest_inertia > 1e-3 * total, "{largest_inertia}");
}

/// `σ²(t) = Σ_f w_f |H(f,t)|² S(f)` of output `o` with the trapezoid
/// weights of an even grid and an FRA-shaped input spectrum.
fn sigma(chunk: &super::FrfChunk, o: usize, n: usize, speed: f64) -> f64 {
    let f = &chunk.freqs_hz;
    let df = f[1] - f[0];
    let (oc, two_pi) = (0.8245, 2.0 * std::f64::consts::PI);
    (0..f.len())
        .map(|j| {
            let w = if j == 0 || j + 1 == f.len() { 0.5 } else { 1.0 } * df;
            let om = two_pi * f[j] / speed;
            let s = oc * oc / (om * om * (om * om + oc * oc)) / speed;
            w * chunk.norm_sqr(o, n, j) * s
        })
        .sum::<f64>()
        .sqrt()
}

/// At the paper's 60 m/s the σ of the midspan moment and of the inner
/// reaction converge as modes are added: 10 modes per span are within
/// 1 % of 20, and closer than 5 are.
#[test]
fn moment_sigma_converges_in_modes() {
    let freqs: Vec<f64> = (0..24).map(|j| 0.6 + 59.4 * j as f64 / 23.0).collect();
    let times = [250, 500, 750];
    let run = |modes: usize| {
        let sys = coach_on(Bridge::simply_supported(&[SPAN; 3], modes), 60.0);
        let sch = schedule(&sys, 0.8, 0.001, 60.0);
        let obs = vec![
            section(&sys, 0, 0.5, ForceKind::BendingMoment),
            reaction(&sys, 1),
        ];
        let chunk = solve_exact(&sys, &sch, &freqs, &obs);
        (0..2)
            .flat_map(|o| times.map(|n| sigma(&chunk, o, n, 60.0)))
            .collect::<Vec<f64>>()
    };
    let (s5, s10, s20) = (run(5), run(10), run(20));
    for k in 0..s20.len() {
        let (e5, e10) = ((s5[k] / s20[k] - 1.0).abs(), (s10[k] / s20[k] - 1.0).abs());
        assert!(s20[k] > 0.0);
        assert!(
            e10 < 0.01 && e10 <= e5,
            "value {k}: 5 modes {e5:e}, 10 modes {e10:e}"
        );
    }
}

/// A train of three coaches over four spans: internal forces through the
/// narrowed kernels give the plain kernels' bits (their loads come from
/// every wheel, including the cars left frozen behind the bridge).
#[test]
fn narrowed_internal_forces_keep_the_bits() {
    let coach = Vehicle::four_axle(&FourAxleParams::paper());
    let vehicle = Vehicle::train(&vec![coach; 3], &[7.5; 3]);
    let sys = System::new(
        vehicle,
        Bridge::simply_supported(&[SPAN; 4], 5),
        Contact {
            stiffness: 1.5e8,
            damping: 1.8e5,
        },
        100.0,
        9.8,
    );
    let end = (120.0 + sys.vehicle.wheelbase()) / sys.speed + 0.1;
    let sch = schedule(&sys, end, 0.002, 60.0);
    let obs = vec![
        section(&sys, 1, 0.5, ForceKind::BendingMoment),
        section(&sys, 3, 0.3, ForceKind::ShearForce),
        reaction(&sys, 2),
    ];
    let freqs: Vec<f64> = (0..16).map(|j| 0.6 + 3.7 * j as f64).collect();
    let narrow = solve_exact_narrowed(&sys, &sch, &freqs, &obs, true);
    assert!(narrow.re.iter().any(|&x| x != 0.0));
    assert_eq!(
        narrow,
        solve_exact_narrowed(&sys, &sch, &freqs, &obs, false)
    );
    let mean = solve_mean_narrowed(&sys, &sch, &obs, true);
    assert_eq!(mean, solve_mean_narrowed(&sys, &sch, &obs, false));
}
