# yaml-language-server: $schema=../schemas/study.schema.json
name: speed-sweep                 # [a-z0-9_-]+, names the output folder
description: Seed paper case study, FRA class 6, speeds 40 to 100 m/s
bridge:
  spans:                          # in order along the track, x = 0 at the start of the first
    - {length: 30.0, EI: 2.459e11, mass_per_length: 3.14e4, damping_ratio: 0.01}
    - {length: 30.0, EI: 2.459e11, mass_per_length: 3.14e4, damping_ratio: 0.01}
    - {length: 30.0, EI: 2.459e11, mass_per_length: 3.14e4, damping_ratio: 0.01}
  modes_per_span: 5
vehicle:
  body:      {mass: 41750.0, pitch_inertia: 2.08e6}
  bogie:     {mass: 3040.0,  pitch_inertia: 3930.0}
  wheelset:  {mass: 1780.0}
  primary:   {stiffness: 1.18e6, damping: 3.92e4}
  secondary: {stiffness: 5.3e5,  damping: 9.02e4}
  contact:   {stiffness: 1.5e8,  damping: 1.8e5}
  half_bogie_distance: 8.75       # a
  half_axle_distance: 1.25        # b
speed: 60.0                       # m/s
gravity: 9.8                      # optional, default 9.81
track:
  spectrum: fra                   # US FRA vertical profile
  class: 6                        # 1..6
  safety_factor: 1.0              # k, optional, default 0.25
frequency:                        # the band of the analysis and its grid
  min_hz: 0.6
  max_hz: 60.0
  points: 1000
  spacing: linear                 # linear | log
time:
  end: 3.0                        # s; t = 0 when the leading wheelset enters span 1
  step: 0.001                     # s; the output time grid
solver:
  method: exact                   # exact | perturbation
  order: 2                        # perturbation order (used by perturbation only)
bounds_sigma: 3.0                 # optional, default 3
outputs:                          # each has exactly one of dof / bridge_point / contact_force
  - {name: body_disp, dof: body.bounce, quantity: displacement}
  - {name: body_acc,  dof: body.bounce, quantity: acceleration}
  - {name: mid1_disp, bridge_point: {span: 1, position: 0.5}, quantity: displacement}
  - {name: mid1_acc,  bridge_point: {span: 1, position: 0.5}, quantity: acceleration}
  - {name: contact1,  contact_force: 1}   # wheelset 1 = leading
epsd:
  every: 0.01                     # optional, default 0.01 s (or time.step if larger): the EPSD's
                                  # time grid; moments always stay on the full time grid
sweep:                            # case ids speed=40 … speed=100
  # The frequency band stays 0.6–60 Hz for every speed, so the band of
  # track wavelengths covered changes with speed (v/60 … v/0.6 m).
  speed: {from: 40, to: 100, step: 10}   # the same as [40, 50, 60, 70, 80, 90, 100]
