# yaml-language-server: $schema=../schemas/study.schema.json
name: ice3-viaduct
description: An 8-car ICE 3 over ten simply supported 30 m spans at 80 m/s, FRA class 6
bridge:
  spans:                          # the seed paper's span, ten times (a 300 m viaduct)
    - {length: 30.0, EI: 2.459e11, mass_per_length: 3.14e4, damping_ratio: 0.01}
    - {length: 30.0, EI: 2.459e11, mass_per_length: 3.14e4, damping_ratio: 0.01}
    - {length: 30.0, EI: 2.459e11, mass_per_length: 3.14e4, damping_ratio: 0.01}
    - {length: 30.0, EI: 2.459e11, mass_per_length: 3.14e4, damping_ratio: 0.01}
    - {length: 30.0, EI: 2.459e11, mass_per_length: 3.14e4, damping_ratio: 0.01}
    - {length: 30.0, EI: 2.459e11, mass_per_length: 3.14e4, damping_ratio: 0.01}
    - {length: 30.0, EI: 2.459e11, mass_per_length: 3.14e4, damping_ratio: 0.01}
    - {length: 30.0, EI: 2.459e11, mass_per_length: 3.14e4, damping_ratio: 0.01}
    - {length: 30.0, EI: 2.459e11, mass_per_length: 3.14e4, damping_ratio: 0.01}
    - {length: 30.0, EI: 2.459e11, mass_per_length: 3.14e4, damping_ratio: 0.01}
  modes_per_span: 5
train:                            # C1 + C2..C7 + C8, 211.5 m from first to last wheelset
  - preset: ice3_end
  - preset: ice3_intermediate
    gap: 7.5                      # m, last wheelset of the car in front to this one's first
    count: 6
  - preset: ice3_end
    gap: 7.5
speed: 80.0                       # m/s (288 km/h)
track:
  spectrum: fra
  class: 6
frequency:
  min_hz: 0.6
  max_hz: 60.0
  points: 1000
  spacing: linear
time:
  end: 6.4                        # s: the last wheelset leaves the viaduct at (300 + 211.5)/80 = 6.39 s
  step: 0.001
solver:
  method: exact
outputs:
  - {name: body1_acc, dof: vehicle1.body.bounce, quantity: acceleration}   # leading car
  - {name: body8_acc, dof: vehicle8.body.bounce, quantity: acceleration}   # trailing car
  - {name: mid1_disp, bridge_point: {span: 1, position: 0.5}, quantity: displacement}
  - {name: mid5_disp, bridge_point: {span: 5, position: 0.5}, quantity: displacement}
  - {name: mid10_disp, bridge_point: {span: 10, position: 0.5}, quantity: displacement}
  - {name: mid5_acc, bridge_point: {span: 5, position: 0.5}, quantity: acceleration}
  - {name: contact1, contact_force: 1}     # leading wheelset
  - {name: contact32, contact_force: 32}   # trailing wheelset
