"""``problem.synergies()`` is ``slipc synergies --json`` (issue 13): the same document, key for
key and bit for bit, and the paper's claims about E1, E2 and G read off it."""

from __future__ import annotations

import slipc
from conftest import SPECS


def _held(doc, slots):
    want = [f"{s} = {s.split('[')[0]}*" for s in slots]
    return next(c for c in doc["candidates"] if c["synergies"] == want)


def test_synergies_is_the_cli_document(cli, tmp_path):
    # Ten candidates (choose 3 of five held slots), each passing the conditions and so each
    # mapping a domain: the whole document is compared, at a fifth of the full family's cost.
    text = (SPECS / "synergy_search.slip").read_text()
    hold = "        hold  # every slot theta[j], phi[j], kc[j], kd[j] = its reference value; choose 3\n"
    assert hold in text
    five = "".join(f"        {s} = {s.split('[')[0]}*\n" for s in ["theta[1]", "kc[0]", "kd[0]", "kc[1]", "kd[1]"])
    spec = tmp_path / "five.slip"
    spec.write_text(text.replace(hold, five))
    args = ("--slice", "x=-4:4,y=-4:4", "--grid", "3x3")
    status, doc = cli("synergies", str(spec), *args)
    p = slipc.load(spec).problem()
    mine = p.synergies(slice={"x": (-4.0, 4.0), "y": (-4.0, 4.0)}, grid=(3, 3), threads=1)
    assert status == 0 and doc["count"] == 10
    assert mine.to_dict() == doc
    assert mine.count == doc["count"] and "candidates" in dir(mine)


def test_g_is_the_one_greedy_law_e2_is_not_expressible():
    doc = slipc.load(SPECS / "synergy_search.slip").problem().synergies().to_dict()
    assert doc["count"] == 56 and doc["conditions_hold"] == 20
    greedy = [c for c in doc["candidates"] if c["greedy"] and c["conditions_hold"]]
    assert [c["synergies"] for c in greedy] == [["theta[1] = theta*", "kc[1] = kc*", "kd[1] = kd*"]]
    assert _held(doc, ["kc[0]", "kc[1]", "kd[1]"])["one_step_expressible"] is True
    assert _held(doc, ["kc[0]", "kd[0]", "kc[1]"])["one_step_expressible"] is False


def test_a_problem_without_a_family_is_a_usage_error():
    p = slipc.load(SPECS / "e1.slip").problem()
    try:
        p.synergies()
    except slipc.UsageError as e:
        assert "family" in str(e)
    else:
        raise AssertionError("no error")


def test_a_declared_problems_search_is_the_cli_document(cli, tmp_path):
    # The walker's speed problem with its two synergies replaced by a family over its
    # controls: every held slot and every pair of one kind, two at a time.
    text = (SPECS / "models" / "walker.slip").read_text()
    written = "    synergies {\n        k[0] = k*\n        theta[1] = theta*\n    }\n"
    assert written in text
    spec = tmp_path / "walker_search.slip"
    spec.write_text(text.replace(written, "    family {\n        hold\n        pairs\n    }\n", 1))
    status, doc = cli("synergies", str(spec), "--problem", "speed")
    mine = slipc.load(spec).declared_problem("speed").synergies(threads=1)
    assert status == 0 and doc["count"] == 15
    assert mine.to_dict() == doc
    # Energy is the SLIP's property: not stated for a declared model.
    assert all(c["energy_first_step"] is None for c in doc["candidates"])
    # The greedy pair (the second step held) fails condition 3: one step cannot change the
    # walker's speed (docs/models.md).
    g = next(c for c in doc["candidates"] if c["synergies"] == ["theta[1] = theta*", "k[1] = k*"])
    assert g["greedy"] is True and g["conditions_hold"] is False
