# realtime-level constants (brush_sim.realtime), written by `brush-sim calibrate`; see docs/fidelity.md
constants:
  force_scale: 1.0788193825006784
  speed_exponent: 0.1152109215140193
  speed_exponent_packed: -0.28231374364427786
  reference_speed: 10.0
  stiffening: 0.002447944953083853
  neighbour_radius: 1.5
  splay: 0.0
  evaluation_step: 2.5e-05
source:
  command: brush-sim calibrate seed1_round_brush --reference brush_sim/realtime/data/seed1_reduced_dem.json
  date: 2026-12-15 08:54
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
      mean_normal_force: 187.6473693846461
      mean_tangential_force: 56.294210815393825
      contact_area: 0.00070875
    error:
      mean_normal_force: -6.369349492274523e-13
      mean_tangential_force: 0.0033943631836377275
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
      mean_normal_force: 179.3788880459901
      mean_tangential_force: 53.81366641379702
      contact_area: 0.00070875
    error:
      mean_normal_force: 0.001369503543373396
      mean_tangential_force: 0.014048483082422791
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
      mean_normal_force: 49.24605989457191
      mean_tangential_force: 14.773817968371569
      contact_area: 0.0005431874999999999
    error:
      mean_normal_force: 2.0583534876550402e-13
      mean_tangential_force: 0.024537122031139447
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
      mean_normal_force: 57.04192873909895
      mean_tangential_force: 17.112578621729682
      contact_area: 0.000547125
    error:
      mean_normal_force: 0.0007209667367262806
      mean_tangential_force: 0.04987509347349173
      contact_area: 0.9986301369863011
