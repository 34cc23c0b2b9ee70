"""`brush-sim bench NAME`: benchmarks that print a table and write docs/benchmarks.md."""

from __future__ import annotations

import importlib
import pkgutil

from brush_sim import bench


def register(sub) -> None:
    parser = sub.add_parser("bench", help="run a benchmark (prints a table, appends to docs/benchmarks.md)")
    bsub = parser.add_subparsers(dest="bench", metavar="NAME")
    for info in sorted(pkgutil.iter_modules(bench.__path__), key=lambda m: m.name):
        if info.name.startswith("_"):
            continue
        module = importlib.import_module(f"{bench.__name__}.{info.name}")
        p = bsub.add_parser(module.NAME, help=module.HELP)
        p.add_argument("--results", default=None, help="results file (default docs/benchmarks.md)")
        module.add_arguments(p)
        p.set_defaults(func=_results_checked(module.run))
    parser.set_defaults(func=lambda args: parser.print_help() or 2)


def _results_checked(run):
    """``run`` after checking that an explicit ``--results`` file can be written (found before
    the benchmark, not after it)."""

    def checked(args):
        if args.results:
            from brush_sim.outputs import output_file

            output_file(args.results, what="--results")
        return run(args)

    return checked
