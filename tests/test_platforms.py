"""Our FMUs carry a Windows binary beside the Linux one, and it behaves as the Linux one does:
a C driver (tests/platforms/driver.c), built with cc for Linux and with mingw for Windows, runs
the same sequence on each FMU's .so natively and on its .dll under Wine (instantiate, set the
inputs, initialize, 1000 steps, state saved, serialized and restored, refused calls), and the
two printouts agree line by line (statuses exactly, values within 1e-12 relative). The DLLs
import system DLLs only. Wine 8.0 lacks two Windows 10 functions that current Rust imports
(ProcessPrng, WaitOnAddress): two stand-in DLLs beside the driver provide them for the test."""

import csv
import json
import os
import re
import shutil
import signal
import subprocess
import time
import zipfile

import pytest
from fmpy import read_model_description
from fmpy.util import read_csv

from conftest import MODELS, ROOT, build_fixture, cosim, fmu_path

PLATFORMS = ROOT / "tests" / "platforms"
MINGW = "x86_64-w64-mingw32-gcc"
# What a DLL of ours may import: Windows' own libraries (no libgcc_s, no libwinpthread).
SYSTEM_DLLS = {"kernel32.dll", "msvcrt.dll", "ntdll.dll", "userenv.dll", "ws2_32.dll", "advapi32.dll",
               "bcryptprimitives.dll", "api-ms-win-core-synch-l1-2-0.dll"}


# Parameters set before initialization, by model: a delay the run's second can show.
PARAMETERS = {"TransportDelay": {"delay": 0.05}}


def tool(name, *fallbacks):
    found = shutil.which(name) or next((f for f in fallbacks if shutil.which(f) or os.path.exists(f)), None)
    assert found, f"{name} is missing (.ci/run installs gcc-mingw-w64-x86-64 and wine64)"
    return found


@pytest.fixture(scope="module")
def drivers(tmp_path_factory):
    """The driver for both platforms, the two stand-in DLLs beside the Windows one, a Wine prefix."""
    root = tmp_path_factory.mktemp("platforms")
    mingw = tool(MINGW)
    subprocess.run(["cc", "-O1", "-Wall", "-Wextra", "-Werror", "-o", root / "driver", PLATFORMS / "driver.c", "-ldl"],
                   check=True)
    subprocess.run([mingw, "-O1", "-Wall", "-Wextra", "-Werror", "-o", root / "driver.exe", PLATFORMS / "driver.c"],
                   check=True)
    subprocess.run([mingw, "-shared", "-o", root / "bcryptprimitives.dll", PLATFORMS / "bcryptprimitives.c",
                    "-ladvapi32"], check=True)
    subprocess.run([mingw, "-shared", "-o", root / "api-ms-win-core-synch-l1-2-0.dll", PLATFORMS / "empty.c",
                    PLATFORMS / "synch.def"], check=True)
    wine = tool("wine64", "/usr/lib/wine/wine64", "wine")
    env = dict(os.environ, WINEPREFIX=str(root / "prefix"), WINEDEBUG="-all")
    # One wineserver for the whole module: a client that arrives while the last one's server
    # is shutting down can be dropped by it ("recvmsg: Connection reset by peer", exit 1).
    (root / "prefix").mkdir()
    server = tool("wineserver", "/usr/lib/wine/wineserver")
    subprocess.run([server, "--persistent"], env=env, check=True)
    try:
        # The prefix made, and Wine's own services started, before any test: they outlive the
        # program that starts them, and would hold its output pipes open.
        subprocess.run([wine, "wineboot", "--init"], env=env, stdin=subprocess.DEVNULL,
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, timeout=300, check=True)
        yield root, wine, env
    finally:
        subprocess.run([server, "--kill"], env=env)


def under_wine(wine, program, *args, **options):
    """`program` run under Wine. Once more if Wine itself failed to start it: exit 1 with
    nothing printed, or Wine's own client error (a program of ours prints why it fails)."""
    command = [wine, program, *map(str, args)]
    done = subprocess.run(command, capture_output=True, text=True, **options)
    if done.returncode == 1 and not done.stdout and (not done.stderr or
                                                     done.stderr.startswith("wine client error")):
        print(f"Wine failed to start {program} ({done.stderr.strip() or 'no output'}); once more")
        done = subprocess.run(command, capture_output=True, text=True, **options)
    return done


def unpacked(model, folder):
    with zipfile.ZipFile(fmu_path(model)) as z:
        z.extractall(folder)
    return folder


@pytest.mark.parametrize("model", MODELS)
def test_every_fmu_carries_a_linux64_and_a_win64_binary_of_system_imports_only(model, tmp_path):
    with zipfile.ZipFile(fmu_path(model)) as z:
        names = z.namelist()
    assert f"binaries/linux64/{model}.so" in names and f"binaries/win64/{model}.dll" in names, names
    dll = unpacked(model, tmp_path) / "binaries" / "win64" / f"{model}.dll"
    dump = subprocess.run([tool("x86_64-w64-mingw32-objdump"), "-p", dll], capture_output=True, text=True,
                          check=True).stdout
    imports = {m.lower() for m in re.findall(r"DLL Name: (\S+)", dump)}
    assert imports and imports <= SYSTEM_DLLS, imports - SYSTEM_DLLS
    exports = set(re.findall(r"\] (fmi2\w+)", dump))
    assert len(exports) == 44, sorted(exports)  # FMI 2.0: 25 common, 9 Co-Simulation, 10 Model Exchange


def printout(text):
    """The lines of a driver's output, each split into tokens (Windows ends lines with CR)."""
    return [line.split() for line in text.replace("\r", "").splitlines()]


def same(a, b):
    if a == b:
        return True
    try:
        x, y = float(a), float(b)
    except ValueError:
        return False
    return abs(x - y) <= 1e-12 * max(abs(x), abs(y), 1e-300)


@pytest.mark.parametrize("model", MODELS)
def test_the_win64_binary_under_wine_does_what_the_linux64_one_does(model, drivers, tmp_path):
    root, wine, env = drivers
    folder = unpacked(model, tmp_path / model)
    description = read_model_description(str(folder))
    reals = [v for v in description.modelVariables if v.type == "Real"]
    # Every Real input a distinct ramp, so that the model computes something; the delay short
    # enough to show within the run.
    sets = [f"{v.valueReference}~{0.3 + 0.1 * k}" for k, v in enumerate(r for r in reals if r.causality == "input")]
    sets += [f"{v.valueReference}={PARAMETERS[model][v.name]}" for v in reals if v.name in PARAMETERS.get(model, {})]
    shown = [str(v.valueReference) for v in reals if v.causality == "output"]
    assert shown, model
    linux = subprocess.run([root / "driver", folder / "binaries" / "linux64" / f"{model}.so", description.guid,
                            (folder / "resources").as_uri(), *sets, *shown],
                           capture_output=True, text=True, timeout=120)
    assert linux.returncode == 0, linux.stderr[-2000:]
    # The DLL beside the driver and its stand-ins; Wine names the root folder Z:.
    shutil.copy(folder / "binaries" / "win64" / f"{model}.dll", root / f"{model}.dll")
    windows = under_wine(wine, root / "driver.exe", f"{model}.dll", description.guid,
                         "file:///Z:" + str(folder / "resources"), *sets, *shown, timeout=300, cwd=root, env=env)
    assert windows.returncode == 0, windows.stderr[-2000:]
    ours, theirs = printout(linux.stdout), printout(windows.stdout)
    assert ours[-1] == ["done"] and len(ours) == len(theirs), (linux.stdout[-500:], windows.stdout[-500:])
    for a, b in zip(ours, theirs):
        assert len(a) == len(b) and all(same(x, y) for x, y in zip(a, b)), (a, b)
    # The run did something: the outputs moved, the state round trip repeated them, wrong calls
    # were refused.
    steps = [line for line in ours if line[0].startswith("t=")]
    assert len(steps) == 10 and len({tuple(line[3:]) for line in steps}) > 1, (model, steps)
    after = {" ".join(line[:3]): line[3:] for line in ours if line[0] == "ten"}
    assert after["ten steps on"] == after["ten steps again"]
    assert ["enter", "again", "3"] in ours and ["corrupted", "state", "3"] in ours and ["wrong", "guid", "0"] in ours


def feedthrough_order(components, descriptions, links):
    """The components in cosim's ordered stepping order (each producer of an input-dependent
    output before its consumers), and which connections carry such an output."""
    direct = set()
    for name, model in components.items():
        d = descriptions[model]
        inputs = {v.name for v in d.modelVariables if v.causality == "input"}
        for u in d.outputs:
            if u.dependencies is None or any(v.name in inputs for v in u.dependencies):
                direct.add((name, u.variable.name))
    now = [(a, b, c, e) for a, b, c, e in links if (a, b) in direct]
    order, placed = [], set()
    while len(order) < len(components):
        ready = [n for n in components if n not in placed and all(a in placed for a, _, c, _ in now if c == n)]
        assert ready, "an algebraic loop"
        order.append(ready[0])
        placed.add(ready[0])
    return order, {(a, b, c, e) for a, b, c, e in now}


@pytest.mark.parametrize("ordered", [False, True], ids=["jacobi", "ordered"])
def test_the_papers_system_stepped_through_the_win64_dlls_under_wine_ends_where_the_linux_run_does(drivers, tmp_path,
                                                                                                   ordered):
    """Teleoperation.ssp, its seven components wired as its SSD says and parameterized by
    resources/paper.ssv, stepped 20 s at 1 ms by the same driver through the .so files and,
    under Wine, through the .dll files: the arms' angles agree within 1e-9 rad at every second.
    Jacobi: every connection carries the previous step's outputs. Ordered: as cosim steps it
    (an input-dependent output passed on within the step); the Linux run then gives cosim's
    rows, bit for bit, and the Windows one within 1e-9 rad of them."""
    import xml.etree.ElementTree as ET
    root, wine, env = drivers
    from system import SSP
    with zipfile.ZipFile(SSP) as z:
        ssd = ET.fromstring(z.read("SystemStructure.ssd"))
        ssv = ET.fromstring(z.read("resources/paper.ssv"))
    local = lambda e: e.tag.rsplit("}", 1)[-1]
    components = {c.get("name"): c.get("source").split("/")[-1][:-4]
                  for c in ssd.iter() if local(c) == "Component"}
    variables, descriptions = {}, {}
    for model in set(components.values()):
        folder = unpacked(model, tmp_path / model)
        description = descriptions[model] = read_model_description(str(folder))
        variables[model] = (folder, description.guid, {v.name: v.valueReference for v in description.modelVariables})
        shutil.copy(folder / "binaries" / "win64" / f"{model}.dll", root / f"{model}.dll")
    vr = lambda component, name: variables[components[component]][2][name]
    links = [(c.get("startElement"), c.get("startConnector"), c.get("endElement"), c.get("endConnector"))
             for c in ssd.iter() if local(c) == "Connection"]
    order, now = feedthrough_order(components, descriptions, links) if ordered else (list(components), set())

    def wiring(windows):
        lines = []
        for name in order:
            model = components[name]
            folder, guid, _ = variables[model]
            library = f"{model}.dll" if windows else str(folder / "binaries" / "linux64" / f"{model}.so")
            uri = "file:///Z:" + str(folder / "resources") if windows else (folder / "resources").as_uri()
            lines.append(f"fmu {name} {library} {guid} {uri}")
        for p in (e for e in ssv.iter() if local(e) == "Parameter"):
            component, variable = p.get("name").split(".", 1)
            typed = next(iter(p))
            kind = {"Real": "real", "Integer": "integer"}[local(typed)]
            lines.append(f"{kind} {component} {vr(component, variable)} {typed.get('value')}")
        for link in links:
            a, b, c, e = link
            kind = "connect-now" if link in now else "connect"
            lines.append(f"{kind} {a} {vr(a, b)} {c} {vr(c, e)}")
        for arm in ("master_arm", "slave_arm"):
            lines += [f"print {arm} {vr(arm, 'q[1]')}", f"print {arm} {vr(arm, 'q[2]')}"]
        path = tmp_path / ("windows.txt" if windows else "linux.txt")
        path.write_text("\n".join(lines) + "\n")
        return path

    linux = subprocess.run([root / "driver", "--system", wiring(False), "20000"], capture_output=True, text=True,
                           timeout=300)
    assert linux.returncode == 0, linux.stdout[-500:] + linux.stderr[-2000:]
    windows = under_wine(wine, root / "driver.exe", "--system", "Z:" + str(wiring(True)), "20000", timeout=600,
                         cwd=root, env=env)
    assert windows.returncode == 0, windows.stdout[-500:] + windows.stderr[-2000:]
    ours, theirs = printout(linux.stdout), printout(windows.stdout)
    assert len(ours) == 22 and ours[-1] == ["done"] and len(theirs) == len(ours), (ours[-2:], theirs[-2:])
    for a, b in zip(ours[:-1], theirs[:-1]):
        assert a[0] == b[0] and all(abs(float(x) - float(y)) <= 1e-9 for x, y in zip(a[1:], b[1:])), (a, b)
    # The arms moved: the comparison is of a motion, not of a rest.
    assert abs(float(ours[-2][3]) - float(ours[0][3])) > 0.1, ours[-2]
    if ordered:
        out = tmp_path / "cosim"
        cosim("run", SSP, "--parameter-set", "resources/paper.ssv", "--stop", "20", "--step", "0.001",
              "--output-interval", "1", "--outputs", "*_arm.q[?]", "--out", out, "-q")
        rows = read_csv(out / "Teleoperation.csv")
        names = [f"{arm}.q[{k}]" for arm in ("master_arm", "slave_arm") for k in (1, 2)]
        for a, row in zip(ours[:-1], rows):
            assert [float(x) for x in a[1:]] == [float(row[n]) for n in names], (a, row)


AARCH64_GCC = "aarch64-linux-gnu-gcc"
AARCH64_ROOT = "/usr/aarch64-linux-gnu"  # the cross glibc qemu loads the binaries against


@pytest.fixture(scope="module")
def arm64_driver(tmp_path_factory):
    """The same C driver built for aarch64 Linux, to run under qemu-user."""
    root = tmp_path_factory.mktemp("aarch64")
    subprocess.run([tool(AARCH64_GCC), "-O1", "-Wall", "-Wextra", "-Werror", "-o", root / "driver",
                    PLATFORMS / "driver.c", "-ldl"], check=True)
    subprocess.run(["cc", "-O1", "-Wall", "-Wextra", "-Werror", "-o", root / "native", PLATFORMS / "driver.c", "-ldl"],
                   check=True)
    return root, tool("qemu-aarch64")


@pytest.mark.parametrize("model", MODELS)
def test_the_fmi3_fmus_aarch64_binary_under_qemu_does_what_the_x86_64_one_does(model, arm64_driver, tmp_path):
    """Each FMI 3.0 FMU carries x86_64-linux, x86_64-windows and aarch64-linux binaries; the
    aarch64 one (an AArch64 ELF exporting the 44 fmi2 and 75 fmi3 functions, the same model
    code) run by the driver under qemu prints what the x86_64 one prints natively."""
    root, qemu = arm64_driver
    fmu3 = fmu_path(model).parent / "fmi3" / f"{model}.fmu"
    with zipfile.ZipFile(fmu3) as z:
        z.extractall(tmp_path)
        names = set(z.namelist())
    assert {f"binaries/{p}/{model}.{x}" for p, x in
            [("x86_64-linux", "so"), ("x86_64-windows", "dll"), ("aarch64-linux", "so")]} <= names, names
    arm = tmp_path / "binaries" / "aarch64-linux" / f"{model}.so"
    header = subprocess.run([tool("aarch64-linux-gnu-readelf"), "-hW", "--dyn-syms", arm], capture_output=True,
                            text=True, check=True).stdout
    assert "AArch64" in header
    exported = set(re.findall(r"\b(fmi[23]\w+)$", header, flags=re.M))
    assert len({e for e in exported if e.startswith("fmi2")}) == 44, sorted(exported)
    assert len({e for e in exported if e.startswith("fmi3")}) == 75, sorted(exported)
    description = read_model_description(str(fmu_path(model)))
    reals = [v for v in description.modelVariables if v.type == "Real"]
    sets = [f"{v.valueReference}~{0.3 + 0.1 * k}" for k, v in enumerate(r for r in reals if r.causality == "input")]
    sets += [f"{v.valueReference}={PARAMETERS[model][v.name]}" for v in reals if v.name in PARAMETERS.get(model, {})]
    shown = [str(v.valueReference) for v in reals if v.causality == "output"]
    args = [description.guid, (tmp_path / "resources").as_uri(), *sets, *shown]
    native = subprocess.run([root / "native", tmp_path / "binaries" / "x86_64-linux" / f"{model}.so", *args],
                            capture_output=True, text=True, timeout=120)
    emulated = subprocess.run([qemu, "-L", AARCH64_ROOT, root / "driver", arm, *args],
                              capture_output=True, text=True, timeout=300)
    assert native.returncode == 0 and emulated.returncode == 0, (native.stderr[-1000:], emulated.stderr[-1000:])
    ours, theirs = printout(native.stdout), printout(emulated.stdout)
    assert ours[-1] == ["done"] and len(ours) == len(theirs), (native.stdout[-500:], emulated.stdout[-500:])
    for a, b in zip(ours, theirs):
        assert len(a) == len(b) and all(same(x, y) for x, y in zip(a, b)), (a, b)
    steps = [line for line in ours if line[0].startswith("t=")]
    assert len({tuple(line[3:]) for line in steps}) > 1, (model, steps)


# Our master built for Windows (x86_64-pc-windows-gnu), run under Wine beside the Linux one.
COSIM_EXE = ROOT / "target" / "x86_64-pc-windows-gnu" / "release" / "cosim.exe"


@pytest.fixture(scope="module")
def windows_cosim(drivers):
    """`cosim.exe` beside the stand-in DLLs, and a function that runs it under Wine."""
    root, wine, env = drivers
    assert COSIM_EXE.exists(), (f"{COSIM_EXE} is missing: cargo build --release -p cosim-cli "
                                "--target x86_64-pc-windows-gnu (cargo xtask test does)")
    shutil.copy(COSIM_EXE, root / "cosim.exe")

    def run(*args, timeout=600, extra_env=None):
        return under_wine(wine, root / "cosim.exe", *args, cwd=root, env=dict(env, **(extra_env or {})),
                          timeout=timeout)
    return run, root, wine, env


def windows_path(path):
    """A Linux path as a program under Wine names it (Wine maps / to drive Z:)."""
    return "Z:" + str(path)


def left_in_wine_temp(root):
    """The run folders of ours left in the Wine prefix's temp folders."""
    return sorted(p.name for p in (root / "prefix" / "drive_c" / "users").glob("*/Temp/teleop-fmi/*"))


def rows(path):
    with open(path, newline="") as f:
        return list(csv.reader(f))


def test_cosim_exe_under_wine_runs_the_papers_system_as_the_linux_cosim_does(windows_cosim, tmp_path):
    """The paper's case, 20 s at 1 ms, by cosim.exe through the FMUs' win64 DLLs under Wine:
    every column of every row within 1e-9 (relative, and absolute near 0) of the Linux run
    through the .so files, which is more than the 1e-9 rad asked of the arms; the run folder it
    unpacked the FMUs into is gone when it ends. cosim.exe imports Windows' own DLLs only."""
    run, root, _, _ = windows_cosim
    dump = subprocess.run([tool("x86_64-w64-mingw32-objdump"), "-p", COSIM_EXE], capture_output=True, text=True,
                          check=True).stdout
    imports = {m.lower() for m in re.findall(r"DLL Name: (\S+)", dump)}
    assert "kernel32.dll" in imports and imports <= SYSTEM_DLLS, imports - SYSTEM_DLLS
    from system import SSP
    args = ["--parameter-set", "resources/paper.ssv", "--stop", "20", "--step", "0.001", "--output-interval", "0.01"]
    cosim("run", SSP, *args, "--out", tmp_path / "linux", "-q")
    windows = run("run", windows_path(SSP), *args, "--out", windows_path(tmp_path / "windows"), "-q")
    assert windows.returncode == 0, windows.stderr[-2000:]
    ours, theirs = rows(tmp_path / "linux" / "Teleoperation.csv"), rows(tmp_path / "windows" / "Teleoperation.csv")
    assert theirs[0] == ours[0] and len(ours[0]) > 40 and len(theirs) == len(ours) == 2002
    for a, b in zip(ours[1:], theirs[1:]):
        assert all(abs(float(x) - float(y)) <= 1e-9 * max(1.0, abs(float(x))) for x, y in zip(a, b)), (a, b)
    slave = ours[0].index("slave_arm.q[1]")
    assert abs(float(ours[-1][slave]) - float(ours[1][slave])) > 0.1, "the arms moved"
    assert left_in_wine_temp(root) == []


def test_cosim_exe_under_wine_runs_an_fmi3_fmu_and_names_its_windows_binary(windows_cosim, tmp_path):
    """An FMI 3.0 FMU through its x86_64-windows binary gives the Linux run's rows; `info`
    names the binary a Windows host loads."""
    run, *_ = windows_cosim
    fmu3 = fmu_path("TwoLinkArm").parent / "fmi3" / "TwoLinkArm.fmu"
    args = ["--stop", "2", "--param", "TwoLinkArm.q0=0.3 0.1", "--output-interval", "0.1"]
    cosim("run", fmu3, *args, "--out", tmp_path / "linux", "-q")
    windows = run("run", windows_path(fmu3), *args, "--out", windows_path(tmp_path / "windows"), "-q")
    assert windows.returncode == 0, windows.stderr[-2000:]
    ours, theirs = rows(tmp_path / "linux" / "TwoLinkArm.csv"), rows(tmp_path / "windows" / "TwoLinkArm.csv")
    assert len(ours) == 22 and ours[0] == theirs[0] and ours[1][1] == "0.3"
    for a, b in zip(ours[1:], theirs[1:]):
        assert all(same(x, y) for x, y in zip(a, b)), (a, b)
    info = run("info", windows_path(fmu_path("TwoLinkArm")))
    assert info.returncode == 0 and "binary: binaries/win64/TwoLinkArm.dll" in info.stdout, info.stdout


def test_cosim_exe_under_wine_stops_at_ctrl_c_with_the_rows_so_far(windows_cosim, tmp_path):
    """Ctrl-C (Wine turns SIGINT into the console's CTRL_C_EVENT) stops the run at the next
    communication point: exit code 130, the rows up to then in the CSV, nothing left behind."""
    _, root, wine, env = windows_cosim
    from system import SSP
    out = tmp_path / "long"
    process = subprocess.Popen([wine, root / "cosim.exe", "run", windows_path(SSP), "--stop", "1e6",
                                "--output-interval", "1", "--out", windows_path(out)],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=root, env=env)
    try:
        # The CSV grows under a temporary name until the run ends.
        for _ in range(600):
            if any(p.stat().st_size > 10_000 for p in out.glob("Teleoperation.csv.*.partial")):
                break
            time.sleep(0.1)
        else:
            pytest.fail(process.stderr.read()[-2000:] if process.poll() is not None else "no rows within 60 s")
        # The Windows process, not Wine's launcher: found by its command line (the unique out folder).
        windows_pid = subprocess.run(["pgrep", "-f", f"cosim.exe run .*{tmp_path.name}"], capture_output=True,
                                     text=True).stdout.split()
        assert windows_pid, "the Windows process is not to be found"
        for pid in windows_pid:
            os.kill(int(pid), signal.SIGINT)
        stdout, stderr = process.communicate(timeout=60)
    finally:
        if process.poll() is None:
            process.kill()
    assert process.returncode == 130, stderr[-2000:]
    assert "interrupted at t = " in stderr, stderr[-2000:]
    written = rows(out / "Teleoperation.csv")
    assert 10 < len(written) < 1_000_000 and len(written[-1]) == len(written[0]), written[-1]
    assert left_in_wine_temp(root) == []


def test_cosim_exe_under_wine_refuses_what_needs_unix_in_words(windows_cosim, tmp_path):
    """Isolation needs child processes linked by a Unix socket and shared memory, and Model
    Exchange needs CVODE's DLL: each ends the run with one `error:` line that says so."""
    run, *_ = windows_cosim
    from system import SSP
    for flag in (["--isolate", "slave_arm"], ["--isolate-group", "all"]):
        refused = run("run", windows_path(SSP), "--stop", "0.1", *flag, "--out", windows_path(tmp_path / "x"))
        assert refused.returncode == 1, refused.stderr[-2000:]
        lines = [line for line in refused.stderr.splitlines() if line.startswith("error:")]
        assert len(lines) == 1 and "Unix sockets and shared memory" in lines[0] and "Windows" in lines[0], lines
        assert "isolation (--isolate, --isolate-group)" in lines[0], lines  # the flags, as the user typed them
    me = run("run", windows_path(fmu_path("TwoLinkArm")), "--interface", "me", "--stop", "0.1",
             "--out", windows_path(tmp_path / "me"))
    assert me.returncode == 1 and "sundials_cvode.dll" in me.stderr, me.stderr[-2000:]


def test_cosim_exe_under_wine_runs_other_peoples_fmus_as_the_linux_cosim_does(windows_cosim, tmp_path):
    """C fixture FMUs built for both platforms: every FMI 2.0 type through the typed FMU's
    inputs and outputs, and the stopper's terminate request, give cosim.exe the Linux rows
    byte for byte (no Real here goes through a libm function)."""
    run, *_ = windows_cosim
    typed = build_fixture(tmp_path, "typed", "typed.c", windows=True)
    stopper = build_fixture(tmp_path, "stopper", "stopper.c", "stopper.xml", "stopper", windows=True)
    cases = {
        "typed": (typed, ["--stop", "0.5", "--param", "typed.int_in=-4", "--param", "typed.bool_in=true",
                          "--param", "typed.enum_in=3", "--param", "typed.str_in=a,b", "--param", "typed.gain=-2"]),
        "stopper": (stopper, ["--stop", "1", "--step", "0.1", "--param", "stopper.stop_at=0.55"]),
    }
    for name, (fmu, args) in cases.items():
        linux = cosim("run", fmu, *args, "--out", tmp_path / "linux")
        windows = run("run", windows_path(fmu), *args, "--out", windows_path(tmp_path / "windows"))
        assert windows.returncode == 0, windows.stderr[-2000:]
        ours = (tmp_path / "linux" / f"{name}.csv").read_bytes()
        assert (tmp_path / "windows" / f"{name}.csv").read_bytes() == ours, name
        assert ours.count(b"\n") > 5, ours
    assert "stopper asked to end the simulation at t = 0.55" in windows.stdout, windows.stdout
    assert "stopper asked to end the simulation at t = 0.55" in linux.stdout
    row = rows(tmp_path / "linux" / "typed.csv")
    assert dict(zip(row[0], row[-1]))["typed.echo"] == "got:a,b", row


def close(a, b, tolerance=1e-9):
    """Two JSON values alike, their numbers within `tolerance` relative (absolute near 0)."""
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(close(a[k], b[k], tolerance) for k in a)
    if isinstance(a, list):
        return len(a) == len(b) and all(close(x, y, tolerance) for x, y in zip(a, b))
    if isinstance(a, float) or isinstance(b, float):
        return abs(a - b) <= tolerance * max(1.0, abs(a))
    return a == b


def test_cosim_exe_under_wine_writes_the_demo_and_a_sweep_as_the_linux_cosim_does(windows_cosim, tmp_path):
    """`demo` (metrics, the seven figures, the report) and a two-case `sweep` (rayon's threads)
    under Wine: their metrics within 1e-9 of the Linux run's. Without a font in the Windows
    fonts folder (Wine's prefix has none) the plots say how to give one."""
    run, *_ = windows_cosim
    from system import SSP
    font = {"COSIM_FONT": windows_path("/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf")}
    cosim("demo", SSP, "--stop", "5", "--out", tmp_path / "linux")
    demo = run("demo", windows_path(SSP), "--stop", "5", "--out", windows_path(tmp_path / "windows"), extra_env=font)
    assert demo.returncode == 0, demo.stderr[-2000:]
    figures = sorted(p.name for p in (tmp_path / "windows").glob("fig*.png"))
    assert len(figures) == 7 and (tmp_path / "windows" / "report.html").stat().st_size > 100_000, figures
    metrics = [json.loads((tmp_path / side / "metrics.json").read_text()) for side in ("linux", "windows")]
    assert min(metrics[0]["tracking_rms_rad"]) > 0 and close(*metrics), metrics
    vary = ["--vary", "fwd_delay.delay,bwd_delay.delay=0.5,1", "--stop", "3"]
    cosim("sweep", SSP, *vary, "--out", tmp_path / "sweep-linux")
    sweep = run("sweep", windows_path(SSP), *vary, "--out", windows_path(tmp_path / "sweep-windows"), extra_env=font)
    assert sweep.returncode == 0, sweep.stderr[-2000:]
    ours, theirs = rows(tmp_path / "sweep-linux" / "sweep.csv"), rows(tmp_path / "sweep-windows" / "sweep.csv")
    assert len(ours) == 3 and ours[0] == theirs[0], (ours, theirs)
    for a, b in zip(ours[1:], theirs[1:]):
        assert all(x == y or close(float(x), float(y)) for x, y in zip(a, b)), (a, b)
    fontless = run("demo", windows_path(SSP), "--stop", "3", "--out", windows_path(tmp_path / "fontless"))
    assert fontless.returncode == 1 and "set COSIM_FONT to a .ttf file" in fontless.stderr, fontless.stderr[-2000:]
