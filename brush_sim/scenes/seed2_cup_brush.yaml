# Seed 001 (DEM analysis of an industrial cup brush, flexible-rod model), Tables 1 and 2:
# 36 brass C2600 rods d = 0.89 mm, trim length 8.9 mm, 12 on a 5.34 mm circle + 24 on a 6.23 mm
# circle (one inner + two outer rods form a tuft), mount angle 10 deg, 10 particles per rod with the
# 2 root particles fixed, 300-900 rpm, against a steel part. Note: the published outer circle makes
# neighbouring rods overlap at the root (48 pairs, 0.31 mm); the model pins them (initial overlaps).
# The seed's part: a bumpy part (grooves and a middle hole) cleaned on pass 1, a flat part on pass 2.
# The plate here is flat (the realtime level models plates only); the GPU stage `cup`
# (brush_sim/bench/gpu_session.sh) adds three 4 mm holes, 1 mm deep, along pass 1 for the bumpy part:
#   --set workpiece.kind=heightfield --set workpiece.heightfield.features=[{kind: hole, center:
#   [-0.0175, -0.01034], width: 0.004, depth: 0.001}, ... at x = 0 and 0.0175]
# Measured (docs/stability.md): at first contact the tips stick (F_t/F_n = tan 10 deg < mu = 0.44) and
# the rods carry the penetration as columns and wound-up cantilevers; the stress passes the brass
# yield strength before they slip, already at 2 um of penetration. The health guard stops such a run
# ("rod stress ... crossed the yield strength"); `--keep-going` runs it on as the seed's purely elastic
# model did, recording the violations. model.safety_factor 0.45: the largest step found stable (CPU).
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
  dwell: 0.001            # [s] at full penetration before each pass; with start_gap 0.2 mm pass 1
  start_gap: 0.0002        # starts at 0.121 s, as the seed's first cleaning interval does
model:
  elements_per_filament: 10
  safety_factor: 0.45      # largest stable step measured on CPU (0.6: speeds grow 3x, 0.9: NaN in 1 ms)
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
