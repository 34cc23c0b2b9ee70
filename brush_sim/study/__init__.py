"""Parameter studies: designs, engines and the results of `brush-sim sweep` (docs/studies.md).

- :mod:`~brush_sim.study.design`: which points (grid, Latin hypercube, Sobol, CSV points);
- :mod:`~brush_sim.study.task`: one point as it runs in a worker (outputs returned as bytes);
- :mod:`~brush_sim.study.engines`: where points run (local process pool, Ray tasks with CPU/GPU resources);
- :mod:`~brush_sim.study.store`: per-point result files and the resume key;
- :mod:`~brush_sim.study.runner`: resume, write each point as it finishes, progress;
- :mod:`~brush_sim.study.table`: the results table (md, CSV, JSON with provenance) and plots.

Nothing here imports Ray or scipy at import time: a bare GPU machine runs the pool engine on a grid.
"""
