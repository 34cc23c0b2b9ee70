"""Benchmarks behind `brush-sim bench NAME`: one module each, discovered.

Each module defines ``NAME`` (the sub-command word), ``HELP`` (one line),
``add_arguments(parser)`` and ``run(args) -> int``. A benchmark prints a table
and appends a dated section to ``docs/benchmarks.md`` via
:func:`brush_sim.bench._results.append_section`.
"""
