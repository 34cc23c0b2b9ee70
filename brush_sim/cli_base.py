"""The one command-line skeleton of `brush-sim` and `brush-cell`: sub-command discovery and exits.

Each sub-command lives in its own module of a ``commands`` package and exposes
``register(subparsers)``; modules are discovered, so adding a command never edits a CLI file.
``register`` adds one or more parsers and sets ``func`` (parsed namespace -> exit code).

Exit codes: 0 done; 1 the command ran but failed (:class:`brush_sim.errors.Failure`: a damaged
bag, nothing to play); 2 bad input (:class:`brush_sim.errors.UserError`); 130 interrupted.
Each is reported in one line. A :class:`brush_sim.errors.ParameterError` (or a scene error in
the ``overrides``) names a core parameter (``max_time``); here it is shown as the flag that sets
it (``--max-time``, ``--set``).
"""

from __future__ import annotations

import argparse
import importlib
import os
import pkgutil
import sys
from collections.abc import Callable, Mapping
from types import ModuleType

from brush_sim.errors import Failure, UserError

__all__ = ["build_parser", "run_main", "flag_for"]

#: core parameter -> flag where the rule ``--`` + name with '-' for '_' does not hold
FLAG_NAMES: dict[str, str] = {"overrides": "--set", "sector_deg": "--sector"}


def flag_for(parameter: str) -> str:
    """The command-line flag that sets a core parameter (``max_time`` -> ``--max-time``)."""
    if parameter in FLAG_NAMES:
        return FLAG_NAMES[parameter]
    return "--" + parameter.replace("_", "-")


def build_parser(*, prog: str, description: str, package: ModuleType) -> argparse.ArgumentParser:
    """A parser with one sub-command per public module of ``package`` (sorted by name)."""
    parser = argparse.ArgumentParser(prog=prog, description=description)
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for info in sorted(pkgutil.iter_modules(package.__path__), key=lambda m: m.name):
        if info.name.startswith("_"):
            continue
        importlib.import_module(f"{package.__name__}.{info.name}").register(sub)
    return parser


def run_main(prog: str, make_parser: Callable[[], argparse.ArgumentParser], argv: list[str] | None,
             *, flags: Mapping[str, str] | None = None) -> int:
    """Parse ``argv``, run the chosen sub-command, and turn its errors into one line and an exit code."""
    parser = make_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    where = f"{prog} {args.command}"
    try:
        return int(args.func(args) or 0)
    except UserError as exc:  # ParameterError, SceneError of the overrides: shown with the flag
        param = getattr(exc, "parameter", None)
        text = exc.renamed((flags or {}).get(param) or flag_for(param)) if param else str(exc)
        print(f"{where}: error: {text}", file=sys.stderr)
        return 2
    except Failure as exc:
        print(f"{where}: failed: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # output piped into `head` or similar: stop quietly, as Unix tools do
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 0
