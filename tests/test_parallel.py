"""Parallel stepping: components that do not wait on each other's outputs within a step step at
once (`--threads N`, `auto` by default). Every FMU gets the same calls with the same values as
on one thread, so the CSV is the same byte for byte for any thread count, in process and
isolated; a crash on a pool thread ends the run with the same line as on one thread."""

import os
import zipfile

import pytest

from conftest import build_fixture, cosim, one_error
from system import SSP

CORES = len(os.sched_getaffinity(0))


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    root = tmp_path_factory.mktemp("parallel")
    return {
        "burner": build_fixture(root, "burner", "burner.c", "burner.xml", "burner"),
        "integrator": build_fixture(root, "clock", "integrator.c", "integrator.xml", "integrator"),
        "crasher": build_fixture(root, "crasher", "crasher.c"),
    }


def system(path, fmus, components, connections):
    """An SSP of `components` {name: (fmu, {parameter: value})} and `connections`
    [(from, output, to, input)]."""
    def connectors(name):
        ends = [(c, "output") for a, c, _, _ in connections if a == name]
        ends += [(d, "input") for _, _, b, d in connections if b == name]
        return "".join(f'<ssd:Connector name="{c}" kind="{k}"><ssc:Real/></ssd:Connector>' for c, k in ends)

    def bindings(parameters):
        values = "".join(
            f'<ssv:Parameter name="{n}"><ssv:{"Integer" if isinstance(v, int) else "Real"} value="{v}"/></ssv:Parameter>'
            for n, v in parameters.items())
        return ('<ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues><ssv:ParameterSet version="1.0" '
                f'name="p"><ssv:Parameters>{values}</ssv:Parameters></ssv:ParameterSet></ssd:ParameterValues>'
                '</ssd:ParameterBinding></ssd:ParameterBindings>') if parameters else ""

    elements = "".join(
        f'<ssd:Component name="{name}" type="application/x-fmu-sharedlibrary" source="resources/{fmu}.fmu">'
        f'<ssd:Connectors>{connectors(name)}</ssd:Connectors>{bindings(parameters)}</ssd:Component>'
        for name, (fmu, parameters) in components.items())
    links = "".join(
        f'<ssd:Connection startElement="{a}" startConnector="{b}" endElement="{c}" endConnector="{d}"/>'
        for a, b, c, d in connections)
    ssd = f"""<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
    xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"
    xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" version="1.0" name="Parallel">
  <ssd:System name="Parallel"><ssd:Elements>{elements}</ssd:Elements><ssd:Connections>{links}</ssd:Connections></ssd:System>
</ssd:SystemStructureDescription>"""
    with zipfile.ZipFile(path, "w") as z:
        z.writestr("SystemStructure.ssd", ssd)
        for fmu in {fmu for fmu, _ in components.values()}:
            z.write(fmus[fmu], f"resources/{fmu}.fmu")
    return path


def burners(path, fmus, iterations):
    """Four burners in a ring, except that b2 reads an integrator's input-dependent output fed
    by b1: the ordered step has two segments (b0 b1 integrator b3, then b2), Jacobi one."""
    components = {f"b{i}": ("burner", {"iterations": iterations, "seed": 0.2 + 0.1 * i}) for i in range(4)}
    components["integrator"] = ("integrator", {})
    connections = [("b0", "y", "b1", "u"), ("b1", "y", "integrator", "u"), ("integrator", "y", "b2", "u"),
                   ("b2", "y", "b3", "u"), ("b3", "y", "b0", "u")]
    return system(path, fmus, components, connections)


def run(ssp, out, *args, check=True):
    return cosim("run", ssp, "--stop", "0.2", "--step", "0.001", "--out", out, *args, check=check)


@pytest.mark.parametrize("stepping", [[], ["--jacobi"]], ids=["ordered", "jacobi"])
def test_any_thread_count_and_isolation_writes_the_same_csv(stepping, fmus, tmp_path):
    ssp = burners(tmp_path / "burners.ssp", fmus, 2000)
    run(ssp, tmp_path / "one", *stepping, "--threads", "1")
    one = (tmp_path / "one" / "Parallel.csv").read_bytes()
    assert one.count(b"\n") == 1 + 201
    # The chaotic map makes any difference in a value or in the order of calls show.
    assert len({line.split(b",")[1] for line in one.splitlines()[2:]}) > 150
    runs = {"two": ["--threads", "2"], "three": ["--threads", "3"], "auto": [],
            "isolated": ["--threads", "2", "--isolate", "all"], "one-isolated": ["--threads", "2", "--isolate", "b0"],
            "grouped": ["--threads", "2", "--isolate-group", "all"],
            "mixed": ["--threads", "3", "--isolate-group", "b0,b1,integrator", "--isolate", "b3"]}
    for name, args in runs.items():
        done = run(ssp, tmp_path / name, *stepping, *args)
        assert (tmp_path / name / "Parallel.csv").read_bytes() == one, name
        if "2" in args or "3" in args:
            assert "stepped on 2 threads" in done.stdout or "stepped on 3 threads" in done.stdout, done.stdout


def test_the_paper_case_is_the_same_on_any_thread_count(tmp_path):
    run(SSP, tmp_path / "one", "--threads", "1")
    one = (tmp_path / "one" / "Teleoperation.csv").read_bytes()
    for threads in ["2", "auto"]:
        run(SSP, tmp_path / threads, "--threads", threads)
        assert (tmp_path / threads / "Teleoperation.csv").read_bytes() == one


@pytest.mark.skipif(CORES < 2, reason="auto takes one thread on one core")
def test_auto_takes_threads_for_costly_components_only(fmus, tmp_path):
    # About 400 us a step each against the 40 us threshold: two threads after the 50-step trial.
    costly = run(burners(tmp_path / "costly.ssp", fmus, 200_000), tmp_path / "costly")
    assert f"stepped on {min(CORES, 3)} threads" in costly.stdout, costly.stdout
    # Isolated, each keeps two cores busy (its worker's and the thread waiting for it): a thread
    # per two cores, so one on two cores.
    isolated = run(tmp_path / "costly.ssp", tmp_path / "isolated", "--isolate", "all")
    threads = min(3, CORES // 2)
    if threads >= 2:
        assert f"stepped on {threads} threads" in isolated.stdout, isolated.stdout
    else:
        assert "stepped on" not in isolated.stdout, isolated.stdout
    # A microsecond a step: not worth a thread.
    cheap = run(burners(tmp_path / "cheap.ssp", fmus, 10), tmp_path / "cheap")
    assert "stepped on" not in cheap.stdout, cheap.stdout
    paper = run(SSP, tmp_path / "paper")
    assert "stepped on" not in paper.stdout, paper.stdout


def test_a_crash_on_a_pool_thread_is_the_same_one_line(fmus, tmp_path):
    components = {"b0": ("burner", {"iterations": 100}), "crasher": ("crasher", {"mode": 1}),
                  "b1": ("burner", {"iterations": 100})}
    ssp = system(tmp_path / "crash.ssp", fmus, components, [])
    lines = []
    for threads in ["1", "2"]:
        out = tmp_path / threads
        done = cosim("run", ssp, "--stop", "1", "--step", "0.1", "--isolate", "crasher", "--threads", threads,
                     "--out", out, check=False)
        lines.append(one_error(done).replace(str(out), "OUT"))
        assert [line.split(",")[0] for line in (out / "Parallel.csv").read_text().splitlines()[1:]] == \
            ["0", "0.1", "0.2", "0.3", "0.4"]
    assert lines[0] == lines[1]
    assert "at t = 0.5: crasher crashed (SIGSEGV) in fmi2DoStep" in lines[0], lines[0]


def test_threads_takes_a_count_or_auto(tmp_path):
    for bad in ["0", "many", "2.5", "100000"]:
        done = cosim("run", SSP, "--threads", bad, "--out", tmp_path, check=False)
        assert "expected `auto` or a number of threads from 1 to 1024" in one_error(done)
