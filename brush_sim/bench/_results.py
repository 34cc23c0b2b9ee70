"""Shared helpers for benchmark output: machine description and results file."""

from __future__ import annotations

import datetime as _dt
import os
import platform
from pathlib import Path

from brush_sim.outputs import output_file

__all__ = ["machine_description", "markdown_table", "append_section", "DEFAULT_RESULTS"]

DEFAULT_RESULTS = Path("docs/benchmarks.md")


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


def markdown_table(header: list[str], rows: list[list[object]]) -> str:
    """A GitHub markdown table; floats are written with 4 significant digits."""

    def fmt(v: object) -> str:
        if isinstance(v, float):
            return f"{v:.4g}"
        return str(v)

    lines = ["| " + " | ".join(header) + " |", "| " + " | ".join("---" for _ in header) + " |"]
    lines += ["| " + " | ".join(fmt(v) for v in row) + " |" for row in rows]
    return "\n".join(lines)


def append_section(title: str, body: str, *, command: str, device: str = "cpu",
                   path: Path | str | None = None) -> Path:
    """Append a dated section (title, machine, command, body) to the results file."""
    path = Path(path) if path else DEFAULT_RESULTS
    output_file(path, what="results file")
    stamp = _dt.datetime.now().strftime("%Y-%m-%d %H:%M")
    text = (f"\n## {title} ({stamp})\n\nMachine: {machine_description(device)}  \n"
            f"Command: `{command}`\n\n{body}\n")
    if not path.exists():
        path.write_text("# Benchmarks\n\nEvery figure names its machine and command. "
                        "Compare only figures of one section.\n")
    with path.open("a") as fh:
        fh.write(text)
    return path
