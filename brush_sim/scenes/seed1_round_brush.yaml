# Seed 000 (Hoyer & Uhlmann 2024, Machines 12, 171): round brush with bonded SiC abrasive filaments
# against a 16MnCr5 plate. Grid of the paper: process.brushing_velocity = 10, 20, 30 m/s x
# process.infeed = 0.001, 0.002, 0.003 m. All values SI.
name: seed1_round_brush
description: "Round brush d_b 150 mm, b_b 20 mm, l_f 25 mm, d_f 1.1 mm, 4094 PA6.12+SiC filaments vs a steel plate"
tool:
  kind: round
  outer_diameter: 0.150      # d_b
  width: 0.020               # b_b
  filament_length: 0.025     # l_f
  filament_diameter: 0.0011  # d_f
  filament_count: 4094       # N_f, counted from the LLTS scan
  material: pa612_sic
  pattern:
    model: random            # the measured pattern is interlocked; RSA/Poisson emulate it (seed section 3.5)
    seed: 0
workpiece:
  kind: plate
  material: steel_16mncr5
  size: [0.160, 0.100]
  thickness: 0.020
process:
  program: approach_dwell_retract
  brushing_velocity: 10.0    # v_b [m/s]
  infeed: 0.001              # a_e [m]
  feed_rate: 0.5             # v_fr [m/s]
  dwell: 0.114               # t_b simulated in the paper [s]
model:
  elements_per_filament: 20  # n_f
  safety_factor: 0.2
  node_pitch: 0.00025        # s_t
  contact_law: hysteretic    # Walton-Braun normal + linear spring Coulomb limit tangential
effects:
  inter_filament_contact: "on"
  friction: "on"
outputs:
  wrench_sample_rate: 10000.0
  force_map: true
  contact_frequency: true
