"""Benchmark output: machine description, markdown tables and the results file.

``docs/benchmarks.md`` holds the current figures per area (``## Area``), one ``### Title (date)``
section per benchmark. :func:`append_section` puts a new run into its area and moves the section it
supersedes (same area, same title) to ``benchmarks_history.md`` beside the results file, so the
page stays current and no old run is lost.
"""

from __future__ import annotations

import datetime as _dt
import os
import platform
import re
from pathlib import Path

from brush_sim.outputs import output_file

__all__ = ["machine_description", "markdown_table", "append_section", "area_for", "provenance_line",
           "DEFAULT_RESULTS", "AREAS"]

DEFAULT_RESULTS = Path("docs/benchmarks.md")

#: Areas of the results page, in page order, with the title prefixes that belong to each.
AREAS: dict[str, tuple[str, ...]] = {
    "Filament mechanics": ("Filament mechanics",),
    "Fidelity": ("Fidelity",),
    "Contacts and process (DEM)": ("Seed-1", "Sweep", "Influence", "Process", "f_cp", "Pressure"),
    "GPU": ("GPU",),
    "Filament patterns": ("Filament pattern",),
    "Vision": ("Vision",),
    "ROS: recording and replay": ("brush-cell bench", "ROS", "Recorder", "Replay"),
}
_OTHER = "Other"
_HEADER = ("# Benchmarks\n\nCurrent figures per area. Every section names its date, machine and command; "
           "compare only figures of one section. Superseded runs are kept in "
           "[benchmarks_history.md](benchmarks_history.md). Bench commands (`brush-sim bench ...`, "
           "`brush-cell bench record`, `brush-sim sweep --results`) write here.\n")
_STAMP = re.compile(r"\s*\((\d{4}-\d{2}-\d{2}[^)]*)\)\s*$")


def machine_description(device: str = "cpu") -> str:
    """One line naming the machine and, for CUDA, the card."""
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    text = f"{platform.node()} ({os.cpu_count()} cores, {cpu})"
    if device.startswith("cuda"):
        try:
            import warp as wp

            wp.init()
            text += f", GPU {wp.get_device(device).name}"
        except Exception as exc:  # pragma: no cover - depends on the machine
            text += f", GPU unknown ({exc})"
    return text


def provenance_line(device: str = "cpu") -> str:
    """The provenance of a bench run in one line (version, commit, numpy, warp, device)."""
    from brush_sim.provenance import provenance

    p = provenance(device=device)
    return (f"brush-cell {p['version']}, commit {p['git_commit'] or 'none'}, numpy {p['numpy']}, "
            f"warp {p['warp']}, python {p['python']}, device {device}")


def markdown_table(header: list[str], rows: list[list[object]]) -> str:
    """A GitHub markdown table; floats are written with 4 significant digits."""

    def fmt(v: object) -> str:
        if isinstance(v, float):
            return f"{v:.4g}"
        return str(v)

    lines = ["| " + " | ".join(header) + " |", "| " + " | ".join("---" for _ in header) + " |"]
    lines += ["| " + " | ".join(fmt(v) for v in row) + " |" for row in rows]
    return "\n".join(lines)


def area_for(title: str) -> str:
    """The area of :data:`AREAS` a section title belongs to (``Other`` when none matches)."""
    for area, prefixes in AREAS.items():
        if any(title.startswith(p) for p in prefixes):
            return area
    return _OTHER


def _bare_title(heading: str) -> str:
    return _STAMP.sub("", heading).strip()


def _parse(text: str) -> tuple[str, list[tuple[str, list[str]]]]:
    """(preamble, [(area, [section text, ...]), ...]) of a results page."""
    parts = re.split(r"(?m)^## ", text)
    preamble, areas = parts[0], []
    for part in parts[1:]:
        head, _, rest = part.partition("\n")
        secs = re.split(r"(?m)^### ", rest)
        intro = secs[0].strip()  # text under the area's title before its first section: kept as is
        areas.append((head.strip(), ([intro + "\n"] if intro else []) + ["### " + s.rstrip() + "\n" for s in secs[1:]]))
    return preamble, areas


def _render(preamble: str, areas: list[tuple[str, list[str]]]) -> str:
    out = preamble.rstrip() + "\n"
    for area, secs in areas:
        out += f"\n## {area}\n" + "".join("\n" + s for s in secs)
    return out


_REPO_ROOT = Path(__file__).resolve().parents[2]


def portable_command(command: str) -> str:
    """``command`` as a results page may show it: absolute paths inside the repository become
    relative, others (scratch folders on one machine) become ``RUNS/<last part>``."""
    def one(m):
        p = Path(m.group(0))
        try:
            return str(p.resolve().relative_to(_REPO_ROOT))
        except ValueError:
            return f"RUNS/{p.name}" if p.name else "RUNS"
    return re.sub(r"(?<![\w.~-])/[^\s`'\"]+", one, command)


def append_section(title: str, body: str, *, command: str, device: str = "cpu",
                   path: Path | str | None = None, area: str | None = None) -> Path:
    """Put a dated section (title, machine, command, provenance, body) into its area of the results
    file; the section it supersedes (same area and title) moves to ``benchmarks_history.md``."""
    path = Path(path) if path else DEFAULT_RESULTS
    output_file(path, what="results file")
    area = area or area_for(title)
    stamp = _dt.datetime.now().strftime("%Y-%m-%d %H:%M")
    section = (f"### {title} ({stamp})\n\nMachine: {machine_description(device)}  \n"
               f"Command: `{portable_command(command)}`  \nProvenance: {provenance_line(device)}\n\n{body.rstrip()}\n")
    preamble, areas = _parse(path.read_text() if path.exists() else _HEADER)
    if not preamble.strip():
        preamble = _HEADER
    names = [a for a, _ in areas]
    if area not in names:
        order = list(AREAS) + [_OTHER]
        rank = order.index(area) if area in order else len(order)
        at = next((i for i, a in enumerate(names) if (order.index(a) if a in order else len(order)) > rank),
                  len(areas))
        areas.insert(at, (area, []))
        names.insert(at, area)
    secs = areas[names.index(area)][1]
    old = [s for s in secs if s.startswith("### ") and _bare_title(s.splitlines()[0][4:]) == title]
    kept = [s for s in secs if s not in old]
    areas[names.index(area)] = (area, kept + [section])
    if old:
        _to_history(path.with_name("benchmarks_history.md"), area, old)
    path.write_text(_render(preamble, areas))
    return path


def _to_history(history: Path, area: str, sections: list[str]) -> None:
    """Append superseded sections (under their area) to the history file."""
    if not history.exists():
        history.write_text("# Benchmark history\n\nSuperseded runs from [benchmarks.md](benchmarks.md), "
                           "oldest first within each area. Figures here may predate fixes; the current "
                           "ones are on benchmarks.md.\n")
    preamble, areas = _parse(history.read_text())
    names = [a for a, _ in areas]
    if area not in names:
        areas.append((area, []))
        names.append(area)
    areas[names.index(area)][1].extend(sections)
    history.write_text(_render(preamble, areas))
