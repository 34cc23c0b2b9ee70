# The twin driven by the robot emulator (seed-1 approach-dwell-retract). ROS 2 YAML launch format:
#   brush-cell launch brush_nodes/launch/twin_robot.launch.yaml
#   brush-cell launch brush_nodes/launch/twin_robot.launch.yaml mode:=multi device:=cuda tool:=full
#   ros2 launch brush_cell twin_robot.launch.yaml          (in a ROS 2 install of the package)
# The twin is the clock (/clock); the robot emulator follows it and streams its commands ahead,
# and the twin waits for them (sync_commands), so the program is followed exactly however slow
# the DEM runs. A reduced CPU tool by default: 200 filaments x 4 elements.
launch:
- arg: {name: mode, default: single, description: "single: one process; multi: one per node"}
- arg: {name: threads, default: "4", description: "executor threads (single mode)"}
- arg: {name: scene, default: seed1_round_brush, description: "scene file or packaged scene name"}
- arg: {name: device, default: cpu, description: "Warp device of the twin: cpu, cuda, cuda:N"}
- arg: {name: overrides, default: '["tool.filament_count=200", "model.elements_per_filament=4", "effects.inter_filament_contact=off", "process.brushing_velocity=30"]',
        description: "scene overrides of twin and robot (YAML list; [] for the full tool)"}
- set_parameter: {name: use_sim_time, value: true}
- node:
    pkg: brush_cell
    exec: twin
    name: twin
    namespace: /brush_cell
    output: screen
    param:
    - {name: scene, value: $(var scene)}
    - {name: overrides, value: $(var overrides)}
    - {name: device, value: $(var device)}
    - {name: chunk, value: 0.0002}
    - {name: sync_commands, value: true}
    - {name: sync_timeout, value: 30.0}
    - {name: max_acceleration, value: 10000.0}
- node:
    pkg: brush_cell
    exec: robot_emulator
    name: robot
    namespace: /brush_cell
    output: screen
    param:
    - {name: scene, value: $(var scene)}
    - {name: overrides, value: $(var overrides)}
    - {name: rate, value: 10000.0}
    - {name: lookahead, value: 0.0004}
