"""Our four FMUs under valgrind, driven from C (tests/valgrind/driver.c): 1000 instantiate /
step / state / free cycles each with wrong calls and corrupted serialized states, then every
FMU handed the states of every other instance. No invalid access, nothing definitely or
indirectly lost, every status as expected."""

import shutil
import subprocess

import pytest
from fmpy import extract, read_model_description

from conftest import MODELS, ROOT, fmu_path

CYCLES = 1000


def test_fmus_under_valgrind(tmp_path):
    valgrind = shutil.which("valgrind")
    if valgrind is None:
        pytest.fail("valgrind is missing: apt-get install valgrind (.ci/run installs it)")
    driver = tmp_path / "driver"
    subprocess.run(["cc", "-O1", "-g", "-Wall", "-Wextra", "-Werror", "-o", driver,
                    ROOT / "tests" / "valgrind" / "driver.c", "-ldl", "-lm"], check=True)
    args = []
    for model in MODELS:
        unpacked = extract(str(fmu_path(model)), unzipdir=str(tmp_path / model))
        description = read_model_description(unpacked)
        args += [f"{unpacked}/binaries/linux64/{model}.so", description.guid, str(len(description.modelVariables))]
    done = subprocess.run([valgrind, "-q", "--error-exitcode=99", "--leak-check=full",
                           "--errors-for-leak-kinds=definite,indirect", "--show-leak-kinds=definite,indirect",
                           driver, str(CYCLES), *args], capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-4000:]
    assert done.stdout.startswith("0 unexpected statuses"), done.stdout
    assert "Invalid" not in done.stderr and "lost" not in done.stderr, done.stderr[-4000:]


def test_the_export_layer_in_process_under_valgrind():
    """fmi-export's own tests (a toy model called through the generic FMI bodies: NULLs, wrong
    states, panics, foreign, freed and edited states) run clean under valgrind."""
    import json

    valgrind = shutil.which("valgrind")
    if valgrind is None:
        pytest.fail("valgrind is missing: apt-get install valgrind (.ci/run installs it)")
    built = subprocess.run(["cargo", "test", "-q", "-p", "fmi-export", "--lib", "--no-run", "--message-format=json"],
                           cwd=ROOT, capture_output=True, text=True, check=True).stdout
    executables = [m["executable"] for m in map(json.loads, built.splitlines())
                   if m.get("reason") == "compiler-artifact" and m.get("executable")
                   and m["target"]["name"] == "fmi_export"]
    assert len(executables) == 1, executables
    done = subprocess.run([valgrind, "-q", "--error-exitcode=99", "--leak-check=full",
                           "--errors-for-leak-kinds=definite,indirect", executables[0], "--test-threads=1"],
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-4000:] + done.stdout[-2000:]
    assert "test result: ok. " in done.stdout and " 0 failed" in done.stdout, done.stdout
