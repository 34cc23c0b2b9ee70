# Clamp detection from emulated LLTS profiles (a synthetic patch of the seed-1 body).
#   brush-cell launch brush_nodes/launch/vision_llts.yaml
# The emulator writes the truth to /tmp/brush_truth.csv; the vision node reports P/R against it
# on /diagnostics. Sensors run in wall time.
mode: single
use_sim_time: false
nodes:
  llts:
    kind: llts_emulator
    parameters: {synthetic_arc_length: 0.006, synthetic_line_length: 0.008, line_rate: 2000.0,
                 rows_per_tick: 20, truth_out: /tmp/brush_truth.csv}
  vision:
    kind: vision
    parameters: {truth_csv: /tmp/brush_truth.csv, idle_timeout: 0.5, axial_offset: 0.006,
                 rotation_speed: 0.41887902047863906}   # 2000 Hz x dy (10.47 um) / 50 mm
