# realtime-level constants (brush_sim.realtime), written by `brush-sim calibrate`; see docs/fidelity.md
constants:
  force_scale: 1.0788225995344514
  speed_exponent: 0.11520285023295963
  speed_exponent_packed: -0.28230222543816275
  reference_speed: 10.0
  stiffening: 0.002450977559780524
  neighbour_radius: 1.5
  splay: 0.0
  evaluation_step: 2.5e-05
source:
  command: brush-sim calibrate seed1_round_brush --reference brush_sim/realtime/data/seed1_reduced_dem.json
  date: 2026-12-15 09:07
  base_overrides:
  - model.elements_per_filament=10
  - model.contact_stiffness_factor=0.1
  - model.contact_slots=16
  sector_deg: 60.0
  dem_from: brush_sim/realtime/data/seed1_reduced_dem.json
  fitted:
  - force_scale
  - speed_exponent
  - speed_exponent_packed
  - stiffening
  points:
  - point:
      process.brushing_velocity: 10.0
      process.infeed: 0.002
    dem:
      mean_normal_force: 187.64736938476562
      mean_tangential_force: 56.10377422968546
      contact_area: 0.0006586249999999999
      pressure_max: 1711664.1865763208
      pressure_mean: 284717.9209822235
      wall_time: 190.62241908799996
      steps: 29441.0
      filament_count: 680.0
      element_count: 6800.0
      time_step: 2.6677430034961204e-07
    model:
      mean_normal_force: 187.64736951696136
      mean_tangential_force: 56.29421085508841
      contact_area: 0.00070875
    error:
      mean_normal_force: 7.044902439190537e-10
      mean_tangential_force: 0.003394363891158436
      contact_area: 0.0761055228696148
  - point:
      process.brushing_velocity: 30.0
      process.infeed: 0.002
    dem:
      mean_normal_force: 179.13356399536133
      mean_tangential_force: 53.06813955307007
      contact_area: 0.0006990624999999999
      pressure_max: 8723600.83112802
      pressure_mean: 256187.92032838645
      wall_time: 251.38993671800017
      steps: 9814.0
      filament_count: 680.0
      element_count: 6800.0
      time_step: 2.6677430034961204e-07
    model:
      mean_normal_force: 179.378863217439
      mean_tangential_force: 53.813658965231696
      contact_area: 0.00070875
    error:
      mean_normal_force: 0.0013693649398056618
      mean_tangential_force: 0.014048342723906426
      contact_area: 0.013857845328565155
  - point:
      tool.filament_count: 1000
      process.brushing_velocity: 10.0
      process.infeed: 0.002
    dem:
      mean_normal_force: 49.24605989456177
      mean_tangential_force: 14.419992844263712
      contact_area: 0.00047268749999999996
      pressure_max: 1423773.733904544
      pressure_mean: 104337.20355513802
      wall_time: 55.01105306699992
      steps: 29441.0
      filament_count: 173.0
      element_count: 1730.0
      time_step: 2.6677430034961204e-07
    model:
      mean_normal_force: 49.24605995486286
      mean_tangential_force: 14.773817986458857
      contact_area: 0.0005431874999999999
    error:
      mean_normal_force: 1.2244856240073432e-09
      mean_tangential_force: 0.02453712328545965
      contact_area: 0.14914716382387927
  - point:
      tool.filament_count: 1000
      process.brushing_velocity: 30.0
      process.infeed: 0.002
    dem:
      mean_normal_force: 57.00083303451538
      mean_tangential_force: 16.299632906913757
      contact_area: 0.00027375
      pressure_max: 4549576.941366192
      pressure_mean: 210174.71269121673
      wall_time: 40.67534430500018
      steps: 9814.0
      filament_count: 173.0
      element_count: 1730.0
      time_step: 2.6677430034961204e-07
    model:
      mean_normal_force: 57.04192483147865
      mean_tangential_force: 17.112577449443595
      contact_area: 0.000547125
    error:
      mean_normal_force: 0.0007208981829860406
      mean_tangential_force: 0.04987502155248014
      contact_area: 0.9986301369863011
