"""A tiny round brush for study tests: 200 filaments on the mantle, a 150 deg sector of it (~80
filaments x 4 elements), one pass through the contact zone in ~0.5 s on one CPU core."""

TINY = ["--set", "tool.filament_count=200", "--set", "model.elements_per_filament=4",
        "--set", "model.contact_stiffness_factor=0.1", "--set", "process.brushing_velocity=60",
        "--set", "outputs.wrench_sample_rate=20000", "--set", "model.node_pitch=0.0005",
        "--set", "effects.inter_filament_contact=off", "--sector", "150", "--no-plots"]

#: an infeed the scene accepts but the run refuses (the plate would come 0.5 mm from the hub):
#: a real failure found only inside the worker
FAILING_INFEED = "0.0245"

#: summary keys that are measurements of the machine, not results of the physics
TIMING = {"wall_time", "real_time_factor"}
