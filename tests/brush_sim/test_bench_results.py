"""brush_sim.bench._results: sections go to their area; a superseded run moves to the history file."""

from brush_sim.bench._results import append_section, area_for


def test_new_run_replaces_its_section_and_old_run_goes_to_history(tmp_path):
    page = tmp_path / "benchmarks.md"
    append_section("Filament mechanics (cpu)", "first run", command="brush-sim bench mechanics", path=page)
    append_section("Vision: clamp detection", "vision run", command="brush-sim bench vision", path=page)
    append_section("Filament mechanics (cpu)", "second run", command="brush-sim bench mechanics", path=page)
    text = page.read_text()
    assert "second run" in text and "first run" not in text and "vision run" in text
    assert text.index("## Filament mechanics") < text.index("## Vision")
    assert text.count("### Filament mechanics (cpu)") == 1
    assert "Provenance: brush-cell" in text and "numpy" in text
    history = (tmp_path / "benchmarks_history.md").read_text()
    assert "first run" in history and "second run" not in history and "## Filament mechanics" in history


def test_unknown_titles_land_in_other():
    assert area_for("Something else entirely") == "Other"
    assert area_for("Seed-1 grid v_b x a_e") == "Contacts and process (DEM)"


def test_text_under_an_area_title_survives_a_rewrite(tmp_path):
    """A page written by hand or in an older layout (body text under `## Area` before any `###`
    section) keeps that text when a run is filed into it."""
    page = tmp_path / "fidelity.md"
    page.write_text("# Fidelity\n\nPreamble.\n\n## Filament mechanics\n\nHand-written reading of the ladder.\n\n"
                    "### Filament mechanics (cpu) (2026-01-01 00:00)\n\nold run\n")
    append_section("Filament mechanics (cpu)", "new run", command="brush-sim bench mechanics", path=page)
    text = page.read_text()
    assert "Preamble." in text and "Hand-written reading of the ladder." in text and "new run" in text
    assert "old run" not in text
    assert text.index("Hand-written reading") < text.index("### Filament mechanics (cpu)")


def test_results_pages_show_no_machine_paths(tmp_path):
    """A command run with scratch folders is filed with them as RUNS/<name>, paths in the
    repository as relative ones, so a results page names no folder outside the repository."""
    from brush_sim.bench._results import _REPO_ROOT, append_section

    page = tmp_path / "bench.md"
    cmd = f"brush-sim bench vision --workdir {tmp_path}/scratch/b11 --plot {_REPO_ROOT}/docs/img/v.png"
    append_section("Vision: detector bench", "| a |\n| --- |\n| 1 |\n", command=cmd, path=page)
    text = page.read_text()
    assert "--workdir RUNS/b11 --plot docs/img/v.png" in text
    assert str(tmp_path) not in text
