//! Which rows a solve from rest must form at a time: on a long viaduct
//! under a long train, the spans ahead of the leading wheel are still at
//! rest, and the cars and spans the train has left touch nothing it
//! computes unless an output reads them.
//!
//! The bridge starts at rest in every solve from rest (the FRF from the
//! stationary state on rigid track, the mean, Monte Carlo and the
//! deterministic paths). A mode that no wheel has yet loaded is then an
//! exact zero, and forming its row would give zero again; a car whose
//! wheels have all left the bridge is on rigid track and drives nothing
//! but itself. Leaving those rows out of a step ([`Activity::restrict`])
//! changes no bit of any row that is formed: each row's arithmetic reads
//! only rows that are formed with it. The unit-input tabulation of the
//! step maps starts from unit states, not from rest, and never narrows.

use super::observable::{Observable, Quantity};
use super::operator::{Configuration, LiveRows};
use super::system::System;

/// What the restriction needs of a system and its outputs (built once per solve).
#[derive(Debug, Clone, PartialEq)]
pub struct Activity {
    /// Per group of the vehicle (a car): its wheels, DOFs and runs of
    /// elements, and whether an output reads it.
    groups: Vec<Group>,
    /// Per bridge mode: the first and last span whose wheels load it, and
    /// whether an output reads it.
    modes: Vec<ModeReach>,
    /// The rows an output time forms whatever the wheels' places: the
    /// vehicle DOFs read as accelerations with their cars' runs and their
    /// wheels, and the wheels whose contact forces are read
    /// ([`Self::restrict_to_outputs`] adds the wheels on `mode_accelerations`).
    output_rows: LiveRows,
    /// The modes read as accelerations.
    mode_accelerations: Vec<usize>,
}

#[derive(Debug, Clone, PartialEq)]
struct Group {
    wheels: Vec<usize>,
    dofs: Vec<usize>,
    runs: Vec<usize>,
    observed: bool,
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct ModeReach {
    first_span: usize,
    last_span: usize,
    observed: bool,
}

impl Activity {
    /// The groups and modes of `sys`, and which of them `observables` read;
    /// `None` unless the train moves forward (`v > 0`) over spans that
    /// follow each other without gaps, the motion the narrowing assumes
    /// (every wheel meets the spans in order, and each once).
    pub fn new(sys: &System, observables: &[Observable]) -> Option<Self> {
        let spans = &sys.bridge.spans;
        let tol = 1e-9 * sys.bridge.end().abs().max(1.0);
        let contiguous = spans
            .windows(2)
            .all(|w| (w[0].start + w[0].length - w[1].start).abs() <= tol);
        (sys.speed > 0.0 && contiguous).then(|| Self::of(sys, observables))
    }

    fn of(sys: &System, observables: &[Observable]) -> Self {
        let elements = sys.elements();
        let group_of = elements.groups();
        let count = group_of
            .iter()
            .chain(elements.run_groups())
            .map(|g| g + 1)
            .max()
            .unwrap_or(0);
        let mut groups: Vec<Group> = (0..count)
            .map(|_| Group {
                wheels: Vec::new(),
                dofs: Vec::new(),
                runs: Vec::new(),
                observed: false,
            })
            .collect();
        for (d, &g) in group_of.iter().enumerate() {
            groups[g].dofs.push(d);
        }
        for (r, &g) in elements.run_groups().iter().enumerate() {
            groups[g].runs.push(r);
        }
        for (i, w) in sys.vehicle.wheelsets.iter().enumerate() {
            groups[group_of[w.dof]].wheels.push(i);
        }
        let n_modes = sys.bridge.n_modes();
        let mut modes = vec![
            ModeReach {
                first_span: usize::MAX,
                last_span: 0,
                observed: false,
            };
            n_modes
        ];
        for s in 0..sys.bridge.spans.len() {
            let (first, len) = sys.bridge.touched(s);
            for m in &mut modes[first..first + len] {
                m.first_span = m.first_span.min(s);
                m.last_span = m.last_span.max(s);
            }
        }
        let nv = sys.vehicle.n_dofs();
        let (mut accelerations, mut forces) = (Vec::new(), Vec::new());
        let mut read = |d: usize, accelerated: bool| {
            match d.checked_sub(nv) {
                None => groups[group_of[d]].observed = true,
                Some(m) => modes[m].observed = true,
            }
            if accelerated {
                accelerations.push(d);
            }
        };
        for o in observables {
            let accelerated = |q: &Quantity| *q == Quantity::Acceleration;
            match o {
                Observable::Dof { dof, quantity } => read(*dof, accelerated(quantity)),
                Observable::BridgePoint {
                    first,
                    shapes,
                    quantity,
                } => (*first..first + shapes.len()).for_each(|d| read(d, accelerated(quantity))),
                Observable::ContactForce { wheel } => {
                    read(sys.vehicle.wheelsets[*wheel].dof, false);
                    forces.push(*wheel);
                }
                // The load of any wheel on the bridge: a car that has left it
                // (frozen) weighs nothing, so no car is kept for it.
                Observable::Internal(f) => {
                    f.dofs().for_each(|d| read(d, false));
                    forces.extend(0..sys.n_wheels());
                }
            }
        }
        accelerations.sort_unstable();
        accelerations.dedup();
        let split = accelerations.partition_point(|&d| d < nv);
        let mode_accelerations = accelerations
            .split_off(split)
            .iter()
            .map(|d| d - nv)
            .collect();
        let read_cars = groups.iter().filter(|g| {
            g.dofs
                .iter()
                .any(|d| accelerations.binary_search(d).is_ok())
        });
        let mut runs: Vec<usize> = read_cars.flat_map(|g| g.runs.iter().copied()).collect();
        runs.sort_unstable();
        let wheels_of = elements.wheels_of_dofs();
        forces.extend(accelerations.iter().filter_map(|&d| wheels_of[d]));
        forces.sort_unstable();
        forces.dedup();
        Activity {
            groups,
            modes,
            output_rows: LiveRows {
                vehicle_dofs: accelerations,
                runs,
                wheels: forces,
                modes: Vec::new(),
            },
            mode_accelerations,
        }
    }

    /// Narrows `cfg` (configured for an output time) to the rows the
    /// outputs read of the response there ([`super::Response`]): the
    /// accelerations of the DOFs and modes read as accelerations and the
    /// contact forces read, with what forming them needs (the elements of
    /// those DOFs' cars, the contact rows of their wheels and of every
    /// wheel on those modes). Displacements and velocities are the state
    /// itself. The rows left out of the response are zeros no output reads.
    pub fn restrict_to_outputs(&self, cfg: &mut Configuration) {
        let live = &mut cfg.live;
        live.vehicle_dofs.clone_from(&self.output_rows.vehicle_dofs);
        live.runs.clone_from(&self.output_rows.runs);
        live.wheels.clone_from(&self.output_rows.wheels);
        live.wheels.extend(
            cfg.wheels
                .iter()
                .enumerate()
                .filter(|(_, w)| {
                    self.mode_accelerations
                        .iter()
                        .any(|&m| (w.first_mode..w.first_mode + w.len).contains(&m))
                })
                .map(|(i, _)| i),
        );
        live.wheels.sort_unstable();
        live.wheels.dedup();
        live.modes.clone_from(&self.mode_accelerations);
    }

    /// Narrows `cfg` (configured at `side` by [`System::configure`]) to the
    /// rows a solve from rest forms over a step whose wheels stand where
    /// they are at `side`: every mode from the first step a wheel loads it
    /// (the bridge ahead of the train is at rest) until the train has left
    /// all its spans, every car until its last wheel has left the bridge;
    /// modes and cars an output reads stay formed after that.
    pub fn restrict(&self, sys: &System, side: f64, cfg: &mut Configuration) {
        let spans = sys.bridge.spans.len();
        // Where each wheel is: 0 before the bridge, s + 1 on span s,
        // spans + 1 past it.
        let place = |i: usize| {
            let x = sys.wheel_position(i, side);
            match sys.bridge.span_at(x) {
                Some(s) => s + 1,
                None if x < sys.bridge.spans.first().map_or(0.0, |s| s.start) => 0,
                None => spans + 1,
            }
        };
        let (lead, last) = (0..sys.n_wheels())
            .map(place)
            .fold((0, usize::MAX), |(lead, last), p| {
                (lead.max(p), last.min(p))
            });
        let live = &mut cfg.live;
        live.vehicle_dofs.clear();
        live.runs.clear();
        live.wheels.clear();
        for g in &self.groups {
            if g.observed || g.wheels.iter().any(|&i| place(i) <= spans) {
                live.vehicle_dofs.extend_from_slice(&g.dofs);
                live.runs.extend_from_slice(&g.runs);
                live.wheels.extend_from_slice(&g.wheels);
            }
        }
        live.vehicle_dofs.sort_unstable();
        live.runs.sort_unstable();
        live.wheels.sort_unstable();
        live.modes.clear();
        live.modes.extend(
            self.modes
                .iter()
                .enumerate()
                .filter(|(_, m)| lead > m.first_span && (m.observed || last <= m.last_span + 1))
                .map(|(k, _)| k),
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::testing::paper_system_with;
    use crate::model::{FourAxleParams, Vehicle};

    fn three_coaches() -> System {
        let coach = Vehicle::four_axle(&FourAxleParams::paper());
        paper_system_with(Vehicle::train(&vec![coach; 3], &[7.5; 3]))
    }

    /// The narrowing assumes the train moves forward over contiguous spans:
    /// otherwise there is none.
    #[test]
    fn no_narrowing_backwards_or_over_gaps() {
        let mut sys = three_coaches();
        assert!(Activity::new(&sys, &[]).is_some());
        sys.speed = -sys.speed;
        assert!(Activity::new(&sys, &[]).is_none());
        sys.speed = -sys.speed;
        sys.bridge.spans[2].start += 1.0;
        assert!(Activity::new(&sys, &[]).is_none());
    }

    /// The cars of a train are its groups, and the rows formed follow the
    /// train along the bridge: spans ahead at rest, cars and spans behind
    /// left out unless read.
    #[test]
    fn the_rows_follow_the_train() {
        let sys = three_coaches();
        let per_car = sys.vehicle.n_dofs() / 3;
        let groups = sys.elements().groups();
        assert!((0..sys.vehicle.n_dofs()).all(|d| groups[d] == d / per_car));
        // An output on the first car's body and one at midspan 1.
        let obs = [
            Observable::Dof {
                dof: 0,
                quantity: Quantity::Acceleration,
            },
            Observable::bridge_point(&sys, 0, 0.5, Quantity::Displacement),
        ];
        let act = Activity::new(&sys, &obs).expect("a train moving forward over contiguous spans");
        let mut cfg = sys.new_configuration();
        let live_at = |t: f64, cfg: &mut Configuration| {
            sys.configure(t, t, cfg);
            act.restrict(&sys, t, cfg);
            cfg.live.clone()
        };
        // The leading wheel on span 1: its modes, every car.
        let l = live_at(0.1, &mut cfg);
        assert_eq!(l.modes, (0..5).collect::<Vec<_>>());
        assert_eq!(l.vehicle_dofs.len(), sys.vehicle.n_dofs());
        // Spans 1 to 3 loaded (the wheels from 80 m back to 5 m): every mode.
        let at = |x: f64| x / sys.speed;
        let length = sys.vehicle.wheelbase();
        assert_eq!(length, 75.0);
        let l = live_at(at(80.0), &mut cfg);
        assert_eq!(l.modes, (0..15).collect::<Vec<_>>());
        // The leading wheel at 138 m: cars 1 and 2 have left, car 3 is on
        // span 3 (83 m to 63 m). Car 1 and span 1 are read; car 2 and
        // span 2 are behind the train and nobody reads them.
        let l = live_at(at(138.0), &mut cfg);
        let car = |k: usize| k * per_car..(k + 1) * per_car;
        assert_eq!(l.vehicle_dofs, car(0).chain(car(2)).collect::<Vec<_>>());
        assert_eq!(l.wheels, [0, 1, 2, 3, 8, 9, 10, 11]);
        assert_eq!(l.modes, [0, 1, 2, 3, 4, 10, 11, 12, 13, 14]);
        // All gone: car 1 and span 1 only.
        let l = live_at(at(90.0 + length + 1.0), &mut cfg);
        assert_eq!(l.vehicle_dofs, (0..per_car).collect::<Vec<_>>());
        assert_eq!(l.modes, (0..5).collect::<Vec<_>>());
        assert_eq!(l.wheels, [0, 1, 2, 3]);
    }
}
