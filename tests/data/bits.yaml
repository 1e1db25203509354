# yaml-language-server: $schema=../../schemas/study.schema.json
name: bits
description: >
  The pinned-bits case (tests/bits.rs): small enough for CI, large enough
  that both methods run through tabulated step maps, with a support
  crossing inside the window and a Monte Carlo batch.
bridge:
  spans:
    - {length: 20.0, EI: 2.459e11, mass_per_length: 3.14e4, damping_ratio: 0.01}
    - {length: 20.0, EI: 2.459e11, mass_per_length: 3.14e4, damping_ratio: 0.01}
  modes_per_span: 3
vehicle:
  body:      {mass: 41750.0, pitch_inertia: 2.08e6}
  bogie:     {mass: 3040.0,  pitch_inertia: 3930.0}
  wheelset:  {mass: 1780.0}
  primary:   {stiffness: 1.18e6, damping: 3.92e4}
  secondary: {stiffness: 5.3e5,  damping: 9.02e4}
  contact:   {stiffness: 1.5e8,  damping: 1.8e5}
  half_bogie_distance: 8.75
  half_axle_distance: 1.25
speed: 60.0
track:
  spectrum: fra
  class: 6
  safety_factor: 1.0
frequency: {min_hz: 0.6, max_hz: 30.0, points: 300, spacing: linear}
time: {end: 0.4, step: 0.002}
solver: {method: exact, order: 2}
outputs:
  - {name: body_acc,  dof: body.bounce, quantity: acceleration}
  - {name: mid1_disp, bridge_point: {span: 1, position: 0.5}, quantity: displacement}
  - {name: contact1,  contact_force: 1}
monte_carlo: {samples: 64, seed: 7, run_in: 0.5, components: 200}
sweep:
  solver.method: [exact, perturbation]
