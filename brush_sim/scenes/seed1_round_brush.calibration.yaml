# realtime-level constants (brush_sim.realtime), written by `brush-sim calibrate`; see docs/fidelity.md
constants:
  force_scale: 1.0808398064584777
  speed_exponent: -0.1003712211973927
  reference_speed: 10.0
  stiffening: 0.0
  neighbour_radius: 1.5
  splay: 0.0
  evaluation_step: 2.5e-05
source:
  command: brush-sim calibrate seed1_round_brush --reference brush_sim/realtime/data/seed1_reduced_dem.json
  date: 2026-12-15 08:40
  base_overrides:
  - model.elements_per_filament=10
  - model.contact_stiffness_factor=0.1
  - model.contact_slots=16
  sector_deg: 60.0
  dem_from: brush_sim/realtime/data/seed1_reduced_dem.json
  fitted:
  - force_scale
  - speed_exponent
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
      steps: 29441
      filament_count: 680
      element_count: 6800
      time_step: 2.6677430034961204e-07
    model:
      mean_normal_force: 187.64736938476562
      mean_tangential_force: 56.29421081542969
      contact_area: 0.00070875
    error:
      mean_normal_force: 0.0
      mean_tangential_force: 0.003394363184276994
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
      steps: 9814
      filament_count: 680
      element_count: 6800
      time_step: 2.6677430034961204e-07
    model:
      mean_normal_force: 179.1335639953613
      mean_tangential_force: 53.74006919860838
      contact_area: 0.00070875
    error:
      mean_normal_force: -1.1102230246251565e-16
      mean_tangential_force: 0.012661639379054623
      contact_area: 0.013857845328565155
