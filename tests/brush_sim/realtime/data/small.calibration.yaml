# realtime-level constants (brush_sim.realtime), written by `brush-sim calibrate`; see docs/fidelity.md
constants:
  force_scale: 1.1053588041059248
  speed_exponent: 0.0
  speed_exponent_packed: 0.0
  reference_speed: 10.0
  stiffening: 0.0
  neighbour_radius: 1.5
  splay: 0.0
  evaluation_step: 2.5e-05
source:
  command: brush-sim calibrate seed1_round_brush --set tool.filament_count=400 --set
    model.elements_per_filament=5 --set model.contact_stiffness_factor=0.1 --point
    process.brushing_velocity=30,process.infeed=0.002 --sector 60 --out tests/brush_sim/realtime/data/small.calibration.yaml
  date: 2026-12-15 09:08
  base_overrides:
  - tool.filament_count=400
  - model.elements_per_filament=5
  - model.contact_stiffness_factor=0.1
  sector_deg: 60.0
  dem_from: DEM runs on cpu
  fitted:
  - force_scale
  - speed_exponent
  - speed_exponent_packed
  - stiffening
  points:
  - point:
      process.brushing_velocity: 30
      process.infeed: 0.002
    dem:
      mean_normal_force: 19.61678397655487
      mean_tangential_force: 5.659047901630402
      contact_area: 0.00011325
      wall_time: 5.434325676999833
      steps: 6939.0
      filament_count: 66.0
      element_count: 330.0
    model:
      mean_normal_force: 19.616784035478346
      mean_tangential_force: 5.885035210643504
      contact_area: 0.000323125
    error:
      mean_normal_force: 3.0037277110039895e-09
      mean_tangential_force: 0.03993380387326173
      contact_area: 1.8532008830022075
