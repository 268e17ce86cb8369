"""The main job and the sweep: files that exist and parse, metrics that agree with the CSV and
with single runs, a third party's plant in the loop, and bad sweep specifications refused."""

import json
import re
import zipfile

import numpy as np
import pytest
from fmpy.ssp.simulation import simulate_ssp
from fmpy.util import read_csv

from conftest import cosim, one_error, python_env
from system import SSP, parameter_set, run_fmpy

FIGURES = ["fig2_force.png", "fig3_end_effector.png", "fig4_torques.png", "fig5_human_torque.png",
           "fig6_tracking_error.png", "fig7_adaptive_gains.png", "fig8_sliding_surfaces.png"]


def test_the_demo_writes_csv_metrics_and_seven_figures(tmp_path):
    out = cosim("demo", SSP, "--stop", "4", "--out", tmp_path).stdout
    assert "tracking_rms_rad" in out and "metrics.json" in out
    rows = read_csv(tmp_path / "Teleoperation.csv")
    assert len(rows) == 4001 and rows["time"][-1] == 4.0
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert metrics["delay_s"] == 2.5
    # Recomputed here from the CSV: RMS of q_m(t - 2.5) - q_s(t) over t > 2.5 s.
    for j in (1, 2):
        error = rows[f"master_arm.q[{j}]"][:-2500] - rows[f"slave_arm.q[{j}]"][2500:]
        assert metrics["tracking_rms_rad"][j - 1] == pytest.approx(np.sqrt(np.mean(error[1:] ** 2)), rel=1e-12)
        assert metrics["k_hat_master_peak"][j - 1] == pytest.approx(rows[f"master_ctrl.k_hat[{j}]"].max())
    for name in FIGURES:
        data = (tmp_path / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 20_000, name


def read_sweep(path):
    lines = path.read_text().splitlines()
    header = [h.strip('"') for h in lines[0].split(",")]
    return header, [line.split(",") for line in lines[1:]]


def test_a_sweep_of_three_equals_three_single_runs(tmp_path):
    cosim("sweep", SSP, "--stop", "3", "--vary", "fwd_delay.delay,bwd_delay.delay=0.5,1,1.5", "--out", tmp_path / "sweep")
    header, rows = read_sweep(tmp_path / "sweep" / "sweep.csv")
    assert len(rows) == 3 and (tmp_path / "sweep" / "sweep.png").exists()
    for row in rows:
        delay = row[0]
        single = tmp_path / f"single{delay}"
        cosim("demo", SSP, "--stop", "3", "--param", f"fwd_delay.delay={delay}", "--param", f"bwd_delay.delay={delay}",
              "--out", single)
        metrics = json.loads((single / "metrics.json").read_text())
        for name, cell in zip(header[1:-1], row[1:-1]):
            base, joint = re.match(r"(.*)\[(\d)\]", name).groups()
            assert float(cell) == metrics[base][int(joint) - 1], (delay, name)


@pytest.mark.parametrize("vary,words", [
    ("fwd_delay.nothing=1,2", "has no variable `nothing`"),
    ("nobody.delay=1,2", "no component `nobody`"),
    ("fwd_delay.delay=2:1:0.5", "is empty"),
    ("fwd_delay.delay=0:1:0", "is empty"),
    ("fwd_delay.delay=1,soon", "`soon` is not a number"),
    ("fwd_delay.delay", "expected component.variable"),
])
def test_bad_sweep_specifications_are_refused(tmp_path, vary, words):
    done = cosim("sweep", SSP, "--stop", "1", "--vary", vary, "--out", tmp_path, check=False)
    assert words in one_error(done), done.stderr


@pytest.fixture(scope="module")
def python_slave_ssp(python_arm, tmp_path_factory):
    """Teleoperation.ssp with the slave arm swapped for the pythonfmu arm, as a user would do."""
    path = tmp_path_factory.mktemp("variant") / "PythonSlave.ssp"
    with zipfile.ZipFile(SSP) as src, zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as dst:
        for name in src.namelist():
            data = src.read(name)
            if name == "SystemStructure.ssd":
                data = data.replace(b'name="slave_arm" type="application/x-fmu-sharedlibrary" source="resources/TwoLinkArm.fmu"',
                                    b'name="slave_arm" type="application/x-fmu-sharedlibrary" source="resources/PyTwoLinkArm.fmu"')
                assert b"PyTwoLinkArm" in data
            dst.writestr(name, data)
        dst.write(python_arm, "resources/PyTwoLinkArm.fmu")
    return path


def test_the_python_plant_as_slave_matches_the_rust_plant_in_our_master(python_slave_ssp, tmp_path):
    """pythonfmu declares no output dependencies; its outputs do not depend on its inputs at the
    same instant (it follows TwoLinkArm's stepping), which --no-feedthrough tells our master."""
    args = ["--stop", "20", "--parameter-set", "resources/paper_noiseless.ssv"]
    cosim("run", python_slave_ssp, *args, "--no-feedthrough", "slave_arm", "--out", tmp_path / "py", env=python_env())
    cosim("run", SSP, *args, "--out", tmp_path / "rust")
    theirs = read_csv(tmp_path / "py" / "Teleoperation.csv")
    ours = read_csv(tmp_path / "rust" / "Teleoperation.csv")
    for k in (1, 2):
        # Both are RK4 of the same equations (8 and 1 sub-steps): 1e-6 rad bounds their difference.
        assert np.max(np.abs(theirs[f"slave_arm.q[{k}]"] - ours[f"slave_arm.q[{k}]"])) < 1e-6
    assert np.max(np.abs(ours["slave_arm.q[2]"])) > 0.1


def test_the_python_plant_as_slave_runs_in_fmpy(python_slave_ssp):
    """FMPy hosts Python itself, so the pythonfmu arm needs nothing special there."""
    variant = simulate_ssp(str(python_slave_ssp), stop_time=8.0, step_size=1e-3,
                           parameter_set=parameter_set("paper_noiseless"))
    original, _ = run_fmpy(parameter_set("paper_noiseless"), stop_time=8.0)
    for k in (1, 2):
        assert np.max(np.abs(variant[f"slave_arm.q[{k}]"] - original[f"slave_arm.q[{k}]"])) < 1e-6


def test_a_two_axis_sweep_over_seeds_draws_heatmaps_and_marks_failed_cases(tmp_path):
    """The delay-tolerance atlas's engine: the grid of two axes, each point over seeds (mean and
    worst equal to single runs with those seeds), a heatmap per metric, and a failing point
    (a negative mass) recorded and drawn black while the others complete."""
    from PIL import Image

    out = tmp_path / "atlas"
    done = cosim("sweep", SSP, "--stop", "2", "--vary", "fwd_delay.delay,bwd_delay.delay=0.5,1",
                 "--vary", "slave_arm.m2=1,-1,2", "--seeds", "2", "--out", out, check=False)
    assert "1 of 6 cases failed" not in done.stderr  # two points fail: m2 = -1 at both delays
    assert "2 of 6 cases failed" in one_error(done)
    header, rows = read_sweep(out / "sweep.csv")
    assert header[:2] == ["fwd_delay.delay=bwd_delay.delay", "slave_arm.m2"] and header[-1] == "error"
    assert [(r[0], r[1]) for r in rows] == [("0.5", "1.0"), ("1.0", "1.0"), ("0.5", "-1.0"), ("1.0", "-1.0"),
                                            ("0.5", "2.0"), ("1.0", "2.0")]
    failed = [r for r in rows if r[1] == "-1.0"]
    assert all(r[2] == "" and "m2 = -1" in r[-1] for r in failed)
    col = {name: i for i, name in enumerate(header)}
    runs = []
    for seed in (1, 2):
        single = tmp_path / f"seed{seed}"
        cosim("demo", SSP, "--stop", "2", "--param", "fwd_delay.delay=1", "--param", "bwd_delay.delay=1",
              "--param", "slave_arm.m2=2", *sum((["--param", f"{c}.seed={seed}"] for c in
                                                 ["master_arm", "slave_arm", "fwd_delay", "bwd_delay"]), []),
              "--out", single)
        runs.append(json.loads((single / "metrics.json").read_text()))
    row = rows[5]
    for j in (1, 2):
        values = [m["tracking_rms_rad"][j - 1] for m in runs]
        assert float(row[col[f"tracking_rms_rad[{j}]"]]) == (values[0] + values[1]) / 2
        assert float(row[col[f"tracking_rms_rad[{j}] worst"]]) == max(values)
    heatmaps = sorted(out.glob("heatmap_*.png"))
    assert len(heatmaps) == 12
    image = Image.open(out / "heatmap_tracking_rms_rad.png").convert("RGB")
    # Cell centres (plot area about x 96-912, y 45-627): the failed row (m2 = -1, the middle
    # one) is black, the others are coloured.
    centre = {(i, j): image.getpixel((300 + 408 * i, 530 - 194 * j)) for i in (0, 1) for j in (0, 1, 2)}
    assert centre[0, 1] == centre[1, 1] == (0, 0, 0), centre
    assert all(centre[i, j] != (0, 0, 0) for i in (0, 1) for j in (0, 2)), centre
