"""docs/nodes.md's parameter reference is what `brush-cell nodes --markdown` prints: a parameter
whose default or text changes in code cannot go stale in the docs."""

import contextlib
import io
import pathlib

DOC = pathlib.Path(__file__).resolve().parents[2] / "docs" / "nodes.md"


def test_parameter_reference_matches_the_node_specs():
    import argparse

    from brush_nodes.commands.nodes import _list

    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        assert _list(argparse.Namespace(kind=None, markdown=True)) == 0
    generated = out.getvalue().strip()
    text = DOC.read_text()
    ref = text[text.index("## Parameter reference"):]
    ref = ref[ref.index("#### "):].strip()
    assert "not available" not in generated
    assert ref == generated, "docs/nodes.md is stale: regenerate its tables with `brush-cell nodes --markdown`"
