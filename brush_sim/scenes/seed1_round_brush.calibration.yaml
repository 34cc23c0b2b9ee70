# realtime-level constants (brush_sim.realtime), written by `brush-sim calibrate`; see docs/fidelity.md
constants:
  force_scale: 1.08016668964728
  speed_exponent: 0.11311914675444822
  speed_exponent_packed: -0.2733275738395657
  reference_speed: 10.0
  stiffening: 0.0030265416337618596
  neighbour_radius: 1.5
  splay: 0.0
  evaluation_step: 2.5e-05
  tip_mass: 0.2427
  strike_restitution: 1.0
  strike_damping: 0.5
  strike_scatter: 0.1
  strike_damping_onset: 1.0
source:
  command: brush-sim calibrate seed1_round_brush --reference brush_sim/realtime/data/seed1_reduced_dem.json
  date: 2026-12-15 11:59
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
  - strike_restitution
  - strike_damping
  points:
  - point:
      process.brushing_velocity: 10.0
      process.infeed: 0.002
    dem:
      mean_normal_force: 187.96356773376465
      mean_tangential_force: 56.15792942047119
      contact_area: 0.00065175
      pressure_max: 1728375.392908349
      pressure_mean: 288210.3108450203
      wall_time: 121.42517635399781
      steps: 29441.0
      filament_count: 680.0
      element_count: 6800.0
      time_step: 2.6677430034961204e-07
    model:
      mean_normal_force: 188.03201157018418
      mean_tangential_force: 56.409603471055256
      contact_area: 0.00070875
    error:
      mean_normal_force: 0.0003641335246225008
      mean_tangential_force: 0.004481540775830739
      contact_area: 0.0874568469505177
  - point:
      process.brushing_velocity: 30.0
      process.infeed: 0.002
    dem:
      mean_normal_force: 180.37811355590821
      mean_tangential_force: 53.38860816955567
      contact_area: 0.0006909374999999999
      pressure_max: 8478851.590927888
      pressure_mean: 260454.82401148137
      wall_time: 76.2423103630008
      steps: 9814.0
      filament_count: 680.0
      element_count: 6800.0
      time_step: 2.6677430034961204e-07
    model:
      mean_normal_force: 180.6290586499092
      mean_tangential_force: 54.18871759497276
      contact_area: 0.0006299375
    error:
      mean_normal_force: 0.0013912169777916539
      mean_tangential_force: 0.014986519649960561
      contact_area: -0.08828584350972402
  - point:
      tool.filament_count: 1000
      process.brushing_velocity: 10.0
      process.infeed: 0.002
    dem:
      mean_normal_force: 49.311548391977944
      mean_tangential_force: 14.409168680508932
      contact_area: 0.000476125
      pressure_max: 1447315.6001847358
      pressure_mean: 103700.86722248557
      wall_time: 19.197269272000995
      steps: 29441.0
      filament_count: 173.0
      element_count: 1730.0
      time_step: 2.6677430034961204e-07
    model:
      mean_normal_force: 49.03560041712137
      mean_tangential_force: 14.710680125136411
      contact_area: 0.0005430624999999999
    error:
      mean_normal_force: -0.00559601115469055
      mean_tangential_force: 0.020924971545050353
      contact_area: 0.14058808086111818
  - point:
      tool.filament_count: 1000
      process.brushing_velocity: 30.0
      process.infeed: 0.002
    dem:
      mean_normal_force: 57.028171348571775
      mean_tangential_force: 16.16611475944519
      contact_area: 0.0002679375
      pressure_max: 4539721.5100893155
      pressure_mean: 215705.51149869317
      wall_time: 11.38587899599952
      steps: 9814.0
      filament_count: 173.0
      element_count: 1730.0
      time_step: 2.6677430034961204e-07
    model:
      mean_normal_force: 57.18835349552837
      mean_tangential_force: 17.15650604865851
      contact_area: 0.00028112499999999996
    error:
      mean_normal_force: 0.0028088248872213395
      mean_tangential_force: 0.06126340830499655
      contact_area: 0.04921856776300437
  striking:
    set:
    - tip_mass (first mode of a clamped beam)
    - strike_damping_onset
    - strike_scatter
    grid:
      strike_restitution:
      - 0.6
      - 0.7
      - 0.8
      - 0.9
      - 1.0
      strike_damping:
      - 0.0
      - 0.25
      - 0.5
      - 1.0
      - 2.0
    fitted_to: contact_area of the points (least squares on the log ratio)
