# Clamp detection from emulated LLTS profiles (a synthetic patch of the seed-1 body).
#   brush-cell launch brush_nodes/launch/vision_llts.launch.yaml
#   ros2 launch brush_cell vision_llts.launch.yaml          (in a ROS 2 install of the package)
# The emulator writes the truth to the file given by truth (default out/brush_truth.csv, relative to the working folder); the
# vision node reports P/R against it on /diagnostics. Sensors run in wall time.
launch:
- arg: {name: truth, default: out/brush_truth.csv, description: "clamp CSV the emulator writes and the vision node scores against"}
- set_parameter: {name: use_sim_time, value: false}
- node:
    pkg: brush_cell
    exec: llts_emulator
    name: llts
    namespace: /brush_cell
    param:
    - {name: synthetic_arc_length, value: 0.006}
    - {name: synthetic_line_length, value: 0.008}
    - {name: line_rate, value: 2000.0}
    - {name: rows_per_tick, value: 20}
    - {name: truth_out, value: $(var truth)}
- node:
    pkg: brush_cell
    exec: vision
    name: vision
    namespace: /brush_cell
    param:
    - {name: truth_csv, value: $(var truth)}
    - {name: idle_timeout, value: 0.5}
    - {name: axial_offset, value: 0.006}
    - {name: rotation_speed, value: 0.41887902047863906}   # 2000 Hz x dy (10.47 um) / 50 mm
