"""Every quantitative claim of README.md, docs/RESULTS.md and docs/ATLAS.md about the sweeps is
kept in docs/claims.json: the sentence as the document writes it, the committed data it comes
from, and what it says of that data. Each is checked here: the sentence is in its document, and
the data supports it, so a claim the data does not support fails the suite."""

import csv
import json
import math
import statistics

import pytest

from conftest import ROOT

CLAIMS = json.loads((ROOT / "docs" / "claims.json").read_text())


def rows_of(path):
    with open(ROOT / path, newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], rows[1:]


def curve(claim):
    """(delay, value) of the claim's metric along the delay axis (the first column), for the
    rows whose other axis has the claim's value, in delay order; a failed case is NaN."""
    header, rows = rows_of(claim["data"])
    joints = claim.get("joint")
    metric = claim["metric"]
    columns = [header.index(f"{metric}[{j}]") for j in ([joints] if joints else [1, 2])]
    where = claim.get("where")
    picked = [r for r in rows if where is None or math.isclose(float(r[1]), where, rel_tol=0, abs_tol=1e-12)]
    assert picked, f"no rows of {claim['data']} where the second axis is {where}"
    value = lambda r: max(float(r[c]) for c in columns) if r[columns[0]] != "" else math.nan
    return sorted((float(r[0]), value(r)) for r in picked)


def larger(header, row, metric):
    columns = [header.index(f"{metric}[1]"), header.index(f"{metric}[2]")]
    return max(float(row[c]) for c in columns) if row[columns[0]] != "" else math.nan


def grid(path, metric):
    """{(second axis, delay): the larger joint's value} of a two-axis sweep."""
    header, rows = rows_of(path)
    return {(float(r[1]), round(float(r[0]), 9)): larger(header, r, metric) for r in rows}


def evaluate(claim):
    """What the data says for the claim's kind: a number, or a (low, high) pair."""
    kind = claim["kind"]
    if kind == "runs":
        # Runs and failed runs over several sweeps: rows times seeds.
        runs = failed = 0
        for path, seeds in claim["sweeps"]:
            header, rows = rows_of(path)
            runs += len(rows) * seeds
            failed += sum(1 for r in rows if r[header.index("error")] != "")
        return (float(runs), float(failed))
    if kind == "span":
        values = grid(claim["data"], claim["metric"]).values()
        return (min(values), max(values))
    if kind == "change":
        # The largest change from the `where` row to any other row, at the delays both have.
        values = grid(claim["data"], claim["metric"])
        lo, hi = claim["delays"]
        base = {d: v for (s, d), v in values.items() if s == claim["where"] and lo - 1e-9 <= d <= hi + 1e-9}
        return max(abs(v - base[d]) for (s, d), v in values.items() if s != claim["where"] and d in base)
    if kind == "ratio_grid":
        # data / other at every (second axis, delay) both sweeps ran, delays in range: min, median, max.
        mine, theirs = grid(claim["data"], claim["metric"]), grid(claim["other"], claim["metric"])
        lo, hi = claim["delays"]
        ratios = sorted(mine[k] / theirs[k] for k in mine if k in theirs and lo - 1e-9 <= k[1] <= hi + 1e-9)
        return (ratios[0], statistics.median(ratios), ratios[-1])
    points = curve(claim)
    if kind == "ratio":
        # The claim's metric over the same metric of another sweep, at the claim's delay.
        other = dict(curve({**claim, "data": claim["other"]}))
        delay = claim["delays"][0]
        return dict(points)[delay] / other[delay]
    lo, hi = claim.get("delays", [-math.inf, math.inf])
    inside = [v for d, v in points if lo - 1e-9 <= d <= hi + 1e-9]
    assert inside, f"no delay of {claim['data']} in {lo}..{hi}"
    if kind == "at":
        return inside[0]
    if kind == "max":
        return max(inside)
    if kind == "min":
        return min(inside)
    if kind == "range":
        return (min(inside), max(inside))
    if kind == "argmax":
        return max((v, d) for d, v in points if lo - 1e-9 <= d <= hi + 1e-9)[1]
    if kind == "below_up_to":
        # The longest delay from the start of the range up to which every value stays below.
        longest = -math.inf
        for d, v in points:
            if not v < claim["threshold"]:
                break
            longest = d
        return longest
    raise AssertionError(f"unknown kind {kind}")


def test_every_claim_names_a_known_document_and_there_are_claims():
    assert len(CLAIMS) >= 10
    assert {c["document"] for c in CLAIMS} == {"README.md", "docs/RESULTS.md", "docs/ATLAS.md"}


@pytest.mark.parametrize("claim", CLAIMS, ids=[c["id"] for c in CLAIMS])
def test_the_claim_is_written_as_kept_and_the_data_supports_it(claim):
    text = " ".join((ROOT / claim["document"]).read_text().split())
    assert claim["text"] in text, f"{claim['document']} no longer says: {claim['text']}"
    found = evaluate(claim)
    stated, tolerance = claim["value"], claim["tolerance"]
    if isinstance(found, tuple):
        assert all(abs(f - s) <= tolerance for f, s in zip(found, stated)), (found, stated)
    else:
        assert abs(found - stated) <= tolerance, (found, stated)


def test_the_check_can_fail():
    """A claim with a wrong number is caught (so the test above is not vacuous)."""
    claim = dict(next(c for c in CLAIMS if c["kind"] == "max"))
    wrong = claim["value"] * 1.5 + 0.1
    assert abs(evaluate(claim) - wrong) > claim["tolerance"]
