# yaml-language-server: $schema=../../schemas/study.schema.json
name: tiny
bridge:
  spans:
    - {length: 30.0, EI: 2.459e11, mass_per_length: 3.14e4, damping_ratio: 0.01}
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
frequency:
  min_hz: 0.6
  max_hz: 60.0
  points: 1000
time:
  end: 1.0
  step: 0.001
solver:
  method: exact
outputs:
  - {name: body_acc, dof: body.bounce, quantity: acceleration}
  - {name: mid1_disp, bridge_point: {span: 1, position: 0.5}, quantity: displacement}
  - {name: contact1, contact_force: 1}
sweep:
  speed: {from: 40, to: 100, step: 1.0e-6}
