"""Whose clock a row is on. By the standard (FMI 2.0 section 4.1, Table 2), what an FMU reports
after fmi2DoStep(t_k, h) belongs to t_k + h; only an FMU that declares the sampled-data
convention (our VendorAnnotations entry) reports its input-dependent outputs at t_k. Checked on
small C fixtures in every row, in ordered and Jacobi mode, against FMPy's simulate_fmu, and on
our own FMUs' declarations."""

import zipfile

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.util import read_csv

from conftest import MODELS, build_fixture, cosim, fmu_path, one_error

H, STOP = 0.125, 1.0  # binary fractions: the grid and FMPy's running sum agree exactly
N = int(STOP / H)


@pytest.fixture(scope="module")
def fixtures(tmp_path_factory):
    root = tmp_path_factory.mktemp("clock")
    build = lambda name, source: build_fixture(root, "clock", source, f"{name}.xml", name)
    return {
        "ramp": build("ramp", "ramp.c"),
        "integrator": build("integrator", "integrator.c"),
        "integrator_sampled": build("integrator_sampled", "integrator.c"),
        "stair": build("stair", "stair.c"),
    }


def chain_ssp(path, fixtures, integrator="integrator", second=False, transformation="", second_transformation=""):
    """ramp.s -> integrator.u (with `transformation` inside that connection), and with
    `second`, integrator.y -> second.u (a feedthrough output driving another integrator: the
    connection that needs an order; with `second_transformation` inside it)."""
    def component(name, fmu, connectors):
        ports = "".join(f'<ssd:Connector name="{c}" kind="{k}"><ssc:Real/></ssd:Connector>' for c, k in connectors)
        return (f'<ssd:Component name="{name}" type="application/x-fmu-sharedlibrary" '
                f'source="resources/{fmu}.fmu"><ssd:Connectors>{ports}</ssd:Connectors></ssd:Component>')
    integrator_ports = [("u", "input"), ("z", "output"), ("y", "output")]
    elements = component("ramp", "ramp", [("s", "output")]) + component("integrator", integrator, integrator_ports)
    links = [("ramp", "s", "integrator", "u")]
    if second:
        elements += component("second", integrator, integrator_ports)
        links.append(("integrator", "y", "second", "u"))
    connections = "".join(f'<ssd:Connection startElement="{a}" startConnector="{b}" endElement="{c}" endConnector="{d}">'
                          f'{[transformation, second_transformation][k]}</ssd:Connection>'
                          for k, (a, b, c, d) in enumerate(links))
    ssd = f"""<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
    xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" version="1.0" name="Chain">
  <ssd:System name="Chain">
    <ssd:Elements>{elements}</ssd:Elements>
    <ssd:Connections>{connections}</ssd:Connections>
  </ssd:System>
</ssd:SystemStructureDescription>"""
    with zipfile.ZipFile(path, "w") as z:
        z.writestr("SystemStructure.ssd", ssd)
        z.write(fixtures["ramp"], "resources/ramp.fmu")
        z.write(fixtures[integrator], f"resources/{integrator}.fmu")
    return path


def run(tmp_path, ssp, *args):
    out = tmp_path / "_".join(a.strip("-") for a in args) if args else tmp_path / "plain"
    cosim("run", ssp, "--step", str(H), "--stop", str(STOP), "--out", out, *args)
    return read_csv(out / "Chain.csv")


def integrate(u):
    """x_k = sum of h u_j over the steps before k: x_0 .. x_N for inputs u_0 .. u_(N-1)."""
    return np.concatenate([[0.0], np.cumsum(H * np.asarray(u))])


def reported(u, u_at_start):
    """What the integrator reports, on the standard's clock: the row of t_k holds z = x(t_k) and
    y = x(t_k) + u with u the input held over the step that ended at t_k (at t_0: the input it
    was initialized with)."""
    x = integrate(u)
    return x, x + np.concatenate([[u_at_start], u])


T = H * np.arange(N + 1)
RAMP = 1.0 + T  # ramp.s = offset + t


@pytest.mark.parametrize("mode", ["ordered", "jacobi"])
def test_every_row_holds_what_the_standard_says_the_fmu_reported(mode, fixtures, tmp_path):
    ssp = chain_ssp(tmp_path / "chain.ssp", fixtures)
    rows = run(tmp_path, ssp, *(["--jacobi"] if mode == "jacobi" else []))
    assert len(rows) == N + 1 and np.array_equal(rows["time"], T)
    assert np.array_equal(rows["ramp.s"], RAMP)
    # The ramp has no input-dependent output: its value at t_k drives the step from t_k. Ordered
    # mode passes initial values in Initialization Mode; Jacobi (FMPy) starts the connectors at 0.
    if mode == "ordered":
        u, u0 = RAMP[:-1], RAMP[0]
    else:
        u, u0 = np.concatenate([[0.0], RAMP[1:-1]]), 0.0
    z, y = reported(u, u0)
    assert np.array_equal(rows["integrator.z"], z)
    assert np.array_equal(rows["integrator.y"], y), np.c_[rows["integrator.y"], y]


@pytest.mark.parametrize("mode", ["ordered", "jacobi"])
def test_a_feedthrough_connection_is_gauss_seidel_ordered_and_jacobi_otherwise(mode, fixtures, tmp_path):
    ssp = chain_ssp(tmp_path / "chain.ssp", fixtures, second=True)
    rows = run(tmp_path, ssp, *(["--jacobi"] if mode == "jacobi" else []))
    first_y = rows["integrator.y"]
    if mode == "ordered":
        # second steps after integrator and takes its newest y (the value at t_(k+1)).
        u = first_y[1:]
        u0 = first_y[0]
    else:
        # every connection carries the previous step's value; the first step's input is 0.
        u = np.concatenate([[0.0], first_y[1:-1]])
        u0 = 0.0
    z, y = reported(u, u0)
    assert np.array_equal(rows["second.z"], z)
    assert np.array_equal(rows["second.y"], y)
    # The two couplings differ: the test can tell them apart.
    assert not np.array_equal(integrate(first_y[1:]), integrate(np.concatenate([[0.0], first_y[1:-1]])))


@pytest.mark.parametrize("transformation", ["", '<ssc:LinearTransformation factor="-2.5" offset="0.75"/>'],
                         ids=["plain", "transformed"])
def test_a_group_passes_a_feedthrough_output_inside_its_worker_as_the_master_would(transformation, fixtures,
                                                                                    tmp_path):
    """In one worker, second's input is integrator's output of the same step: the worker reads
    it after integrator's step, through the connection's transformation, within the one round
    trip of the step; the rows are the in-process run's byte for byte. (One thread: the
    default times the first 50 steps one member at a time before it settles.)"""
    ssp = chain_ssp(tmp_path / "chain.ssp", fixtures, second=True, second_transformation=transformation)
    for name, flags in [("alone", []), ("grouped", ["--isolate-group", "all", "--threads", "1"])]:
        cosim("run", ssp, "--step", str(H), "--stop", str(STOP), *flags, "--out", tmp_path / name)
    alone = (tmp_path / "alone" / "Chain.csv").read_bytes()
    assert alone == (tmp_path / "grouped" / "Chain.csv").read_bytes()
    rows = read_csv(tmp_path / "alone" / "Chain.csv")
    factor, offset = (-2.5, 0.75) if transformation else (1.0, 0.0)
    u = factor * rows["integrator.y"][1:] + offset
    assert np.array_equal(rows["second.z"], integrate(u))


def test_a_crash_in_a_read_the_worker_makes_for_a_linked_input_names_the_fmu_read_and_keeps_the_rows(
        fixtures, tmp_path):
    """integrator segfaults once past t = 0.5 when y alone is read, which only the group's
    worker does (for second's linked input; the master reads z and y together): in process the
    run completes, in the group the one line names integrator and fmi2GetReal, not second's
    setter, and the rows up to then are the in-process run's."""
    import os
    ssp = chain_ssp(tmp_path / "chain.ssp", fixtures, second=True)
    env = {**os.environ, "INTEGRATOR_CRASH_AFTER": "0.5"}
    args = ("run", ssp, "--step", str(H), "--stop", str(STOP))
    cosim(*args, "--out", tmp_path / "alone", env=env)
    done = cosim(*args, "--isolate-group", "all", "--threads", "1", "--out", tmp_path / "grouped", env=env,
                 check=False)
    message = one_error(done)
    assert "at t = 0.5: integrator crashed (SIGSEGV) in fmi2GetReal; the 4 rows up to then are in" in message, message
    alone = (tmp_path / "alone" / "Chain.csv").read_text().splitlines()
    assert (tmp_path / "grouped" / "Chain.csv").read_text().splitlines() == alone[:5]


def test_an_fmu_that_declares_the_sampled_convention_reports_at_the_sample_instant(fixtures, tmp_path):
    ssp = chain_ssp(tmp_path / "sampled.ssp", fixtures, integrator="integrator_sampled")
    rows = run(tmp_path, ssp)
    z, y = reported(RAMP[:-1], RAMP[0])
    assert np.array_equal(rows["integrator.z"], z)  # not input-dependent: still at t_k
    # y read after doStep(t_k, h) is written in the row of t_k; the stop row repeats the last.
    assert np.array_equal(rows["integrator.y"][:-1], y[1:])
    assert rows["integrator.y"][-1] == y[-1]
    assert not np.array_equal(rows["integrator.y"], y)


def test_the_convention_can_be_overridden_either_way(fixtures, tmp_path):
    standard = chain_ssp(tmp_path / "standard.ssp", fixtures)
    sampled = chain_ssp(tmp_path / "sampled.ssp", fixtures, integrator="integrator_sampled")
    declared_sampled = run(tmp_path / "a", sampled)
    declared_standard = run(tmp_path / "b", standard)
    assert np.array_equal(run(tmp_path / "c", standard, "--sampled-outputs", "integrator"), declared_sampled)
    assert np.array_equal(run(tmp_path / "d", sampled, "--standard-outputs", "integrator"), declared_standard)
    message = one_error(cosim("run", standard, "--sampled-outputs", "nobody", "--out", tmp_path / "e", check=False))
    assert "--sampled-outputs nobody: there is no such component" in message and "integrator" in message
    message = one_error(cosim("run", standard, "--sampled-outputs", "ramp", "--standard-outputs", "ramp",
                              "--out", tmp_path / "f", check=False))
    assert "both --sampled-outputs and --standard-outputs" in message


def test_info_says_which_convention_applies_to_each_component(fixtures, tmp_path):
    out = cosim("info", chain_ssp(tmp_path / "s.ssp", fixtures, integrator="integrator_sampled")).stdout
    lines = {line.split()[0]: line for line in out.splitlines() if line.startswith("  ")}
    assert lines["ramp"].endswith("outputs: standard") and lines["integrator"].endswith("outputs: sampled")
    assert "section 4.1" in out and "sample instant t" in out
    assert "outputs after fmi2DoStep(t, h): standard" in cosim("info", fixtures["integrator"]).stdout


def test_an_fmu_without_inputs_and_dependencies_runs_as_fmpy_runs_it(fixtures, tmp_path):
    """The counter has no `dependencies` attribute and the FMU no inputs: it depends on nothing,
    and each row holds what the step ending there left (FMPy's simulate_fmu, row by row)."""
    stair = fixtures["stair"]
    assert cosim("info", stair).stdout.splitlines()[-1].endswith("no input")
    cosim("run", stair, "--step", "0.2", "--stop", "3", "--out", tmp_path)
    ours = read_csv(tmp_path / "stair.csv")
    theirs = simulate_fmu(str(stair), stop_time=3.0, output_interval=0.2, fmi_type="CoSimulation")
    assert len(ours) == len(theirs) == 16
    assert np.allclose(ours["time"], theirs["time"], rtol=0, atol=1e-12)
    assert list(ours["stair.counter"]) == list(theirs["counter"])
    assert list(ours["stair.counter"][3:7]) == [0, 0, 1, 1]  # t = 0.6, 0.8, 1.0, 1.2


@pytest.mark.parametrize("model", MODELS)
def test_our_fmus_declare_the_sampled_convention(model):
    md = read_model_description(str(fmu_path(model)))
    with zipfile.ZipFile(fmu_path(model)) as z:
        xml = z.read("modelDescription.xml").decode()
    assert '<Tool name="teleop-fmi">' in xml and '<OutputTiming inputDependent="sampleInstant"/>' in xml
    assert md.fmiVersion == "2.0"
    assert "outputs after fmi2DoStep(t, h): sampled" in cosim("info", fmu_path(model)).stdout


def test_a_linear_transformation_on_a_connection_scales_what_the_input_receives(fixtures, tmp_path):
    """ssc:LinearTransformation: the input receives factor * output + offset, in Initialization
    Mode and at every step."""
    ssp = chain_ssp(tmp_path / "scaled.ssp", fixtures,
                    transformation='<ssc:LinearTransformation factor="2" offset="3"/>')
    rows = run(tmp_path, ssp)
    u = 2.0 * RAMP + 3.0
    z, y = reported(u[:-1], u[0])
    assert np.array_equal(rows["integrator.z"], z)
    assert np.array_equal(rows["integrator.y"], y)
    assert "LinearTransformation factor `two`" in one_error(cosim(
        "run", chain_ssp(tmp_path / "bad.ssp", fixtures, transformation='<ssc:LinearTransformation factor="two"/>'),
        "--out", tmp_path / "bad", check=False))
