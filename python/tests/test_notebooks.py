"""The notebooks in `examples/` run: each is executed top to bottom with nbclient against the
installed package (a fresh kernel, cwd `examples/`), and each asserts the numbers it shows
(Fig. 7's sheets and caption distance, Fig. 8's two-step correction, the synergy ranking, a
fit's estimate within its error bar, the walker's corrected speed), so a notebook that no
longer shows what its text says fails here."""

from __future__ import annotations

import pytest

from conftest import ROOT, importorskip_unless_ci

nbformat = importorskip_unless_ci("nbformat")
nbclient = importorskip_unless_ci("nbclient")
importorskip_unless_ci("ipykernel")
importorskip_unless_ci("matplotlib")

NOTEBOOKS = sorted(p.name for p in (ROOT / "examples").glob("*.ipynb"))


def test_the_examples_have_their_notebooks():
    assert {"fig7.ipynb", "fig8.ipynb", "synergy_search.ipynb", "fit.ipynb", "walker.ipynb"} <= set(NOTEBOOKS)


@pytest.mark.parametrize("name", NOTEBOOKS)
def test_a_notebook_runs_and_its_assertions_hold(name):
    nb = nbformat.read(ROOT / "examples" / name, as_version=4)
    client = nbclient.NotebookClient(
        nb, timeout=600, kernel_name="python3", resources={"metadata": {"path": str(ROOT / "examples")}}
    )
    client.execute()
    errors = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", []) if o.get("output_type") == "error"]
    assert not errors, errors
    # Every figure cell drew one: an image in its outputs.
    images = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", []) if "image/png" in o.get("data", {})]
    assert images, f"{name} shows no figure"
