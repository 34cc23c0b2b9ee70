# The twin driven by the robot emulator (seed-1 approach-dwell-retract), in one process.
#   brush-cell launch brush_nodes/launch/twin_robot.yaml
#   brush-cell launch brush_nodes/launch/twin_robot.yaml --mode multi
# The twin is the clock (/clock); the robot emulator follows it and streams its commands ahead,
# and the twin waits for them (sync_commands), so the program is followed exactly however slow
# the DEM runs. A reduced CPU tool: 200 filaments x 4 elements; for the full tool drop the
# overrides and set device: cuda.
mode: single
namespace: /brush_cell
use_sim_time: true
threads: 4
nodes:
  twin:
    kind: twin
    parameters:
      scene: seed1_round_brush
      overrides: ["tool.filament_count=200", "model.elements_per_filament=4",
                  "effects.inter_filament_contact=off", "process.brushing_velocity=30"]
      fidelity: scene   # the DEM (the node's default is the realtime level)
      device: cpu
      chunk: 0.0002
      sync_commands: true
      sync_timeout: 30.0
      max_acceleration: 10000.0
  robot:
    kind: robot_emulator
    parameters:
      scene: seed1_round_brush
      overrides: ["tool.filament_count=200", "model.elements_per_filament=4",
                  "effects.inter_filament_contact=off", "process.brushing_velocity=30"]
      rate: 10000.0
      lookahead: 0.0004
