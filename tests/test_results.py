"""Results a researcher can trust: figures that do not distort (equal axes where both are
lengths, one tick format, units only where declared, the case in every title), nothing run
before every check passes, an interrupted demo's partial results marked as such, and an
interrupted sweep resumed to exactly what an uninterrupted one writes."""

import json
import re
import signal
import subprocess
import time

import pytest

from conftest import COSIM, cosim, one_error
from system import SSP

TEXT = re.compile(r'<text x="([-\d.]+)" y="([-\d.]+)"[^>]*>\s*([^<]*?)\s*</text>', re.S)


def texts(svg):
    """(x, y, text) of every text element of an SVG."""
    return [(float(x), float(y), t) for x, y, t in TEXT.findall(svg)]


def number(text):
    try:
        return float(text)
    except ValueError:
        return None


def scale(ticks):
    """Pixels per unit from the two farthest numeric tick labels of one axis."""
    ticks = sorted(ticks, key=lambda t: t[0])
    (v0, p0), (v1, p1) = ticks[0], ticks[-1]
    return abs(p1 - p0) / abs(v1 - v0)


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    out = tmp_path_factory.mktemp("demo")
    cosim("demo", SSP, "--stop", "6", "--param", "fwd_delay.delay=1", "--out", out)
    return out


def axis_ticks(svg):
    """The numeric labels of the x axis (one row) and of the y axis (one column)."""
    numeric = [(x, y, number(t)) for x, y, t in texts(svg) if number(t) is not None]
    rows, columns = {}, {}
    for x, y, v in numeric:
        rows.setdefault(y, []).append((v, x))
        columns.setdefault(x, []).append((v, y))
    x_ticks = max(rows.values(), key=len)
    y_ticks = max(columns.values(), key=len)
    return x_ticks, y_ticks


def test_fig3_draws_both_lengths_at_one_scale_with_start_and_end_marked(demo):
    svg = (demo / "fig3_end_effector.svg").read_text()
    x_ticks, y_ticks = axis_ticks(svg)
    assert len(x_ticks) >= 3 and len(y_ticks) >= 3
    per_metre_x, per_metre_y = scale(x_ticks), scale(y_ticks)
    assert per_metre_x == pytest.approx(per_metre_y, rel=0.01), (per_metre_x, per_metre_y)
    words = [t for _, _, t in texts(svg)]
    assert words.count("start") == 2 and words.count("end") == 2
    assert "up, -x[1] (m)" in words and "horizontal, x[2] (m)" in words


def test_every_title_states_both_delays_and_ticks_have_one_format_without_minus_zero(demo):
    for name in ["fig2_force", "fig3_end_effector", "fig4_torques", "fig5_human_torque",
                 "fig6_tracking_error", "fig7_adaptive_gains", "fig8_sliding_surfaces"]:
        svg = (demo / f"{name}.svg").read_text()
        words = [t for _, _, t in texts(svg)]
        assert any("delays T = 1 s forward, 2.5 s backward" in w for w in words), (name, words[:2])
        assert is_png(demo / f"{name}.png")
        numeric = [t for _, _, t in texts(svg) if number(t) is not None]
        assert not any(re.fullmatch(r"-0(\.0*)?", t) for t in numeric), (name, numeric)
    # s has no unit in the FMU: the axis says `s`, not a unit it does not have.
    words = [t for _, _, t in texts((demo / "fig8_sliding_surfaces.svg").read_text())]
    assert "s" in words and not any("rad/s" in w for w in words)
    summary = json.loads((demo / "metrics.json").read_text())
    assert summary["complete"] is True and summary["delay_s"] == 1.0


def is_png(path):
    data = path.read_bytes()
    return data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 20_000


def test_ticks_on_one_axis_share_one_number_of_decimals(demo):
    svg = (demo / "fig6_tracking_error.svg").read_text()
    numeric = [(x, y, t) for x, y, t in texts(svg) if number(t) is not None]
    column = max({x for x, _, _ in numeric}, key=lambda c: sum(1 for x, _, _ in numeric if x == c))
    decimals = {len(t.split(".")[1]) if "." in t else 0 for x, _, t in numeric if x == column}
    assert len(decimals) == 1, decimals


def interrupt_after(args, seconds):
    """Runs cosim with `args`, sends SIGINT after `seconds`; returns the finished process."""
    process = subprocess.Popen([str(COSIM), *map(str, args)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(seconds)
    process.send_signal(signal.SIGINT)
    out, err = process.communicate(timeout=120)
    return process.returncode, out, err


def test_an_interrupted_demo_writes_its_partial_metrics_and_figures_marked_so(tmp_path):
    code, out, err = interrupt_after(["demo", SSP, "--stop", "100000", "--output-interval", "0.5", "--quiet",
                                      "--out", tmp_path], 1.5)
    assert code == 130, err
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert metrics["complete"] is False and 2.5 < metrics["stopped_at_s"] < 100000
    assert "partial: interrupted" in out
    words = [t for _, _, t in texts((tmp_path / "fig6_tracking_error.svg").read_text())]
    assert any("interrupted at t = " in w for w in words)


SWEEP = ["--stop", "100", "--vary", "fwd_delay.delay=0:1:0.1", "--vary", "bwd_delay.delay=0,0.5,2", "--quiet"]


def test_an_interrupted_sweep_marks_cases_not_run_and_resumes_to_the_uninterrupted_bytes(tmp_path):
    whole = tmp_path / "whole"
    cosim("sweep", SSP, *SWEEP, "--out", whole)
    assert not (whole / "sweep.journal").exists()  # a finished sweep leaves no journal
    part = tmp_path / "part"
    code, _, err = interrupt_after(["sweep", SSP, *SWEEP, "--out", part], 0.8)
    assert code == 130, err
    csv = (part / "sweep.csv").read_text()
    assert csv.count("not run (interrupted") > 0 and "--resume runs them" in err
    assert (part / "sweep.journal").exists()
    cosim("sweep", SSP, *SWEEP, "--out", part, "--resume")
    assert (part / "sweep.csv").read_bytes() == (whole / "sweep.csv").read_bytes()
    for png in whole.glob("*.png"):
        assert (part / png.name).read_bytes() == png.read_bytes(), png.name
    error = one_error(cosim("sweep", SSP, *SWEEP, "--out", part, "--resume", check=False))
    assert "nothing to resume" in error
    code, _, _ = interrupt_after(["sweep", SSP, *SWEEP, "--out", part], 0.8)
    other = [a.replace("0,0.5,2", "0,0.5,3") for a in SWEEP]
    error = one_error(cosim("sweep", SSP, *other, "--out", part, "--resume", check=False))
    assert "the journal of another sweep" in error


@pytest.mark.parametrize("args,words", [
    (["sweep", "--vary", "fwd_delay.delay=1,2", "--vary", "fwd_delay.delay=3"], "sets fwd_delay.delay on both axes"),
    (["sweep", "--vary", "fwd_delay.delay=1,2", "--output-interval", "0.01"], "--output-interval does nothing in a sweep"),
])
def test_sweep_options_that_do_nothing_are_refused(tmp_path, args, words):
    assert words in one_error(cosim(args[0], SSP, *args[1:], "--out", tmp_path, check=False))
    assert not list(tmp_path.iterdir())


def test_nothing_runs_or_is_lost_when_a_late_check_would_fail(tmp_path):
    cosim("run", SSP, "--stop", "0.1", "--out", tmp_path)
    before = (tmp_path / "Teleoperation.csv").read_bytes()
    error = one_error(cosim("run", SSP, "--stop", "0.1", "--outputs", "nothing.*", "--out", tmp_path, check=False))
    assert error.startswith("error: --outputs nothing.*: matches no output") and "rows" not in error
    assert (tmp_path / "Teleoperation.csv").read_bytes() == before
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    started = time.monotonic()
    error = one_error(cosim("sweep", SSP, "--vary", "fwd_delay.delay=0:2:0.01", "--out", blocker / "sub", check=False))
    assert "cannot write results in" in error and "nothing was run" in error
    assert time.monotonic() - started < 5  # refused before 201 cases ran


def test_demo_and_sweep_refuse_a_system_they_cannot_run_before_running(tmp_path):
    from conftest import ROOT
    multilateral = ROOT / "target" / "fmu" / "Multilateral.ssp"
    error = one_error(cosim("sweep", multilateral, "--vary", "bwd_delay_1.delay=1,2", "--out", tmp_path, check=False))
    assert "no component `fwd_delay`" in error and "choose the outputs to measure with --outputs" in error
    assert not list(tmp_path.iterdir())
    assert "teleoperation system of docs/INTERFACE.md" in cosim("demo", "--help").stdout
    assert "RMS, largest magnitude and final value" in " ".join(cosim("sweep", "--help").stdout.split())


def chromium(*args):
    """Headless Chromium (Debian's, installed by .ci/run) with every host unresolvable: a page
    that needed the network would fail."""
    import shutil
    browser = shutil.which("chromium") or shutil.which("chromium-browser")
    assert browser, "chromium is not installed (.ci/run installs Debian's)"
    return subprocess.run([browser, "--headless", "--no-sandbox", "--disable-gpu", "--enable-logging=stderr", "--v=0",
                           "--host-resolver-rules=MAP * ~NOTFOUND", "--virtual-time-budget=8000", *args],
                          capture_output=True, text=True, timeout=180)


def test_the_report_loads_offline_in_chromium_and_plots_every_row_of_a_chosen_column(tmp_path):
    from urllib.parse import quote
    from PIL import Image
    import numpy as np
    out = cosim("demo", SSP, "--stop", "3", "--out", tmp_path).stdout
    assert "report.html" in out
    rows = (tmp_path / "Teleoperation.csv").read_text().count("\n") - 1
    url = (tmp_path / "report.html").as_uri() + "#columns=" + quote("slave_arm.q[2]")
    done = chromium("--dump-dom", url)
    plot = re.search(r'<div id="plot" data-points="(\d+)" data-columns="([^"]*)"', done.stdout)
    assert plot, done.stdout[:500]
    assert int(plot.group(1)) == rows == 3001 and plot.group(2) == "slave_arm.q[2]"
    assert "data-errors" not in done.stdout
    console = [line for line in done.stderr.splitlines() if "CONSOLE" in line or "Uncaught" in line]
    assert not console, console
    for figure in ("fig3_end_effector.png", "fig6_tracking_error.png"):
        assert f'alt="{figure}"' in done.stdout
    shot = tmp_path / "shot.png"
    chromium("--window-size=1200,1400", f"--screenshot={shot}", url)
    pixels = np.asarray(Image.open(shot).convert("RGB"))
    assert (pixels < 250).any(axis=2).mean() > 0.05  # not a blank page
    assert len(np.unique(pixels.reshape(-1, 3), axis=0)) > 50


def test_a_sweep_folder_gets_a_report_too(tmp_path):
    cosim("sweep", SSP, "--stop", "3", "--vary", "fwd_delay.delay=0.5,1", "--vary", "bwd_delay.delay=0.5,1",
          "--out", tmp_path)
    page = (tmp_path / "report.html").read_text()
    assert page.count("<figure>") == 12 and "sweep.csv" in page
    assert len(list(tmp_path.glob("heatmap_*.svg"))) == 12  # each heatmap as SVG too
    (tmp_path / "report.html").unlink()
    assert "wrote" in cosim("report", tmp_path).stdout and (tmp_path / "report.html").exists()


def test_a_sweep_of_three_axes_writes_every_case_and_a_report(tmp_path):
    cosim("sweep", SSP, "--stop", "3", "--vary", "fwd_delay.delay=0.5,1", "--vary", "bwd_delay.delay=0.5,1",
          "--vary", "slave_arm.m2=1,1.1", "--out", tmp_path)
    lines = (tmp_path / "sweep.csv").read_text().splitlines()
    header = [h.strip('"') for h in lines[0].split(",")]
    assert header[:3] == ["fwd_delay.delay", "bwd_delay.delay", "slave_arm.m2"] and len(lines) == 9
    # The first axis varies fastest.
    assert [line.split(",")[:3] for line in lines[1:3]] == [["0.5", "0.5", "1.0"], ["1.0", "0.5", "1.0"]]
    assert not list(tmp_path.glob("*.png")) and (tmp_path / "report.html").exists()
    error = one_error(cosim("sweep", SSP, *sum((["--vary", f"slave_arm.m{k % 2 + 1}=1"] for k in range(7)), []),
                            "--out", tmp_path / "many", check=False))
    assert "at most 6 axes" in error


def test_any_system_sweeps_on_the_outputs_it_chooses_measured_as_a_run_of_each_case(tmp_path):
    import numpy as np
    from conftest import ROOT
    from fmpy.util import read_csv
    multilateral = ROOT / "target" / "fmu" / "Multilateral.ssp"
    cosim("sweep", multilateral, "--stop", "6", "--vary", "operator_1.amplitude=2,4", "--outputs", "slave_arm.q[?]",
          "--out", tmp_path / "sweep")
    lines = (tmp_path / "sweep" / "sweep.csv").read_text().splitlines()
    header = [h.strip('"') for h in lines[0].split(",")]
    assert header[1:4] == ["slave_arm.q[1] rms", "slave_arm.q[1] max_abs", "slave_arm.q[1] final"]
    for line in lines[1:]:
        cells = line.split(",")
        cosim("run", multilateral, "--stop", "6", "--param", f"operator_1.amplitude={cells[0]}", "--out", tmp_path / "one")
        q = read_csv(tmp_path / "one" / "Multilateral.csv")["slave_arm.q[1]"]
        assert float(cells[1]) == pytest.approx(np.sqrt(np.mean(q ** 2)), rel=1e-12)
        assert float(cells[2]) == pytest.approx(np.abs(q).max(), rel=1e-15)
        assert float(cells[3]) == q[-1]
    first, second = (float(l.split(",")[1]) for l in lines[1:])
    assert first != second  # the swept force changes what is measured


def test_cosim_plot_titles_labels_and_takes_units_from_the_system(tmp_path):
    cosim("run", SSP, "--stop", "1", "--out", tmp_path)
    csv = tmp_path / "Teleoperation.csv"
    cosim("plot", csv, "--columns", "slave_arm.q[?]", "--system", SSP, "--out", tmp_path / "q.png")
    words = [t for _, _, t in texts((tmp_path / "q.svg").read_text())]
    assert "slave_arm.q[?] (rad)" in words and "slave_arm.q[?] in Teleoperation.csv" in words, words[:4]
    # Columns of different units get no unit, rather than a wrong one.
    cosim("plot", csv, "--columns", "slave_arm.q[1]", "operator.F[1]", "--system", SSP, "--out", tmp_path / "m.png")
    words = [t for _, _, t in texts((tmp_path / "m.svg").read_text())]
    assert "slave_arm.q[1], operator.F[1]" in words and not any("(rad)" in w or "(N)" in w for w in words)
