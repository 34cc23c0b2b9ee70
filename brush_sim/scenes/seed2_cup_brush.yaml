# Seed 001 (DEM analysis of an industrial cup brush, flexible-rod model), Tables 1 and 2:
# 36 brass C2600 rods d = 0.89 mm, trim length 8.9 mm, 12 on a 5.34 mm circle + 24 on a 6.23 mm
# circle (one inner + two outer rods form a tuft), mount angle 10 deg, 10 particles per rod with the
# 2 root particles fixed, 300-900 rpm, against a steel part. Note: the published outer circle makes
# neighbouring rods overlap slightly at the root; the model reports it (initial overlaps).
name: seed2_cup_brush
description: "Cup brush, 36 brass rods, 300 rpm, 1 mm penetration, path across 51.5 mm at 0.15 m/s"
tool:
  kind: cup
  circles:
    - {diameter: 0.00534, count: 12, phase: 0.0}
    - {diameter: 0.00623, count: 24, phase: 0.1308996938995747}   # pi/24: two outer rods flank each inner one
  mount_angle: 0.17453292519943295   # 10 deg [rad]
  filament_length: 0.0089
  filament_diameter: 0.00089
  fixed_root_elements: 2
  material: brass_c2600
workpiece:
  kind: plate
  material: steel_seed2
  size: [0.0515, 0.030]
  thickness: 0.005
process:
  program: cup_path
  spindle_speed: 31.41592653589793   # 300 rpm [rad/s]; grid 300, 450, 600, 750, 900 rpm
  brushing_velocity: null
  infeed: 0.001            # penetration [m]
  feed_rate: 0.01          # vertical feed [m/s]
  lateral_speed: 0.15      # [m/s]
  path_length: 0.0515      # [m]
  dwell: 0.05
model:
  elements_per_filament: 10
  safety_factor: 0.2
  contact_law: spring_dashpot
  friction_workpiece: 0.44   # brass-steel, Table 1
  friction_filament: 0.07    # brass-brass, Table 1
effects:
  inter_filament_contact: "on"
  friction: "on"
  gravity: "on"
  air_drag: "on"
outputs:
  wrench_sample_rate: 10000.0
  force_map: false
  contact_frequency: false
  slipped_length: true
  total_contact_area: true
  tip_forces: true
