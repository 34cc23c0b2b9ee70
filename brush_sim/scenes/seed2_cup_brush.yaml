# Seed 2 (DEM analysis of an industrial cup brush, flexible-rod model), Tables 1 and 2:
# 36 brass C2600 rods d = 0.89 mm, trim length 8.9 mm, 12 on a 5.34 mm circle + 24 on a 6.23 mm
# circle (diameters, as the seed states; one inner + two outer rods form a tuft), mount angle 10 deg,
# 10 particles per rod with the 2 root particles fixed, 300-900 rpm, feed 0.01 m/s, 0.15 m/s across,
# against a steel part. The seed's part: a bumpy part (grooves and a middle hole) cleaned on pass 1,
# a flat part on pass 2. The plate here is flat; the GPU stage `cup` (brush_sim/bench/gpu_session.sh)
# adds three 4 mm holes, 1 mm deep, along pass 1 for the bumpy part.
#
# Two departures from the seed, both measured (docs/stability.md, "The cup brush (seed 2), measured"):
# the seed's process is beyond the rods' elastic range by its own numbers, and with mu 0.44 > tan 10 deg
# the tips stick and the rods act as columns (E A / l_free = 9.6 MN/m): a rod dragged towards its root
# by the pass jams (it straightens and digs in) at any penetration, 3 GPa at 2 um, snap-through at
# 1 mm (0.9-1.8 km/s, 49-83 GPa). The scene keeps everything else and runs inside the health bounds:
# - process.infeed 2 um instead of ~1 mm: the stuck-column stiffness gives the seed's tip normal force
#   (~15 N) at ~2 um; 1 mm bends each rod 5.8 mm sideways, 37x its yield deflection;
# - model.friction_workpiece 0.15 instead of 0.44 (brass-steel, Table 1): below tan 10 deg = 0.176 the
#   tips slide at mu from first contact instead of jamming.
# The seed's own process: --set process.infeed=0.001 --set model.friction_workpiece=0.44 --keep-going.
# model.initial_overlaps exclude: the published circles overlap each inner rod with its two outer
# neighbours along the free length (24 rod pairs, up to 0.29 mm); a tuft is one bundle, so they never
# contact each other (nor do a rod's elements two joints apart, which touch end to end at rest).
# model.safety_factor 0.45: the largest step found stable (CPU).
name: seed2_cup_brush
description: "Cup brush, 36 brass rods, 300 rpm, 2 um penetration (seed: 1 mm), path across 42.45 mm at 0.15 m/s"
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
  infeed: 0.000002         # penetration [m]; seed 2: about 1 mm, beyond the rods' elastic range (header)
  feed_rate: 0.01          # vertical feed [m/s]
  lateral_speed: 0.15      # [m/s]
  path_length: 0.04245     # [m]: the seed's passes last 0.283 s at 0.15 m/s (0.121-0.404 s, 0.671-0.954 s) on its
                           # 51.5 mm surface; 51.5 mm put the axis on the plate's edge, half the tips off it
  dwell: 0.001            # [s] at full penetration before each pass
  start_gap: 0.0002        # [m] from the lowest tip point; pass 1 starts at 0.0212 s (seed: 0.121 s after 1.2 mm at 0.01 m/s)
model:
  elements_per_filament: 10
  safety_factor: 0.45      # largest stable step measured on CPU (0.6: speeds grow 3x, 0.9: NaN in 1 ms)
  contact_law: spring_dashpot
  friction_workpiece: 0.15   # brass-steel is 0.44 (Table 1): the tips jam; below tan 10 deg they slide (header)
  friction_filament: 0.07    # brass-brass, Table 1
  initial_overlaps: exclude  # rods that overlap at t = 0 (the tufts) never contact each other (header)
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
