"""Shared fixtures: the packaged FMUs and an FMPy slave whose log lines the test can read."""

import ctypes
import pathlib

import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE
from fmpy.fmi2 import fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE
from fmpy.logging import addLoggerProxy

ROOT = pathlib.Path(__file__).resolve().parent.parent
FMU_DIR = ROOT / "target" / "fmu"

_libc = ctypes.CDLL(None)
_libc.calloc.restype = ctypes.c_void_p
_libc.calloc.argtypes = [ctypes.c_size_t, ctypes.c_size_t]
_libc.free.argtypes = [ctypes.c_void_p]


def fmu_path(model):
    path = FMU_DIR / f"{model}.fmu"
    if not path.exists():
        pytest.fail(f"{path} is missing: run `cargo xtask package` first")
    return path


class Slave:
    """An FMPy FMU2Slave of one FMU, with every log line collected in `logs`."""

    def __init__(self, unpacked, name="instance", logging_on=False, guid=None):
        self.description = read_model_description(unpacked)
        self.vr = {v.name: v.valueReference for v in self.description.modelVariables}
        self.types = {v.name: v.type for v in self.description.modelVariables}
        self.logs = []

        def log(env, instance, status, category, message):
            self.logs.append((status, category.decode(), message.decode()))

        # Kept on self: ctypes callbacks must outlive the instance.
        self._callbacks = fmi2CallbackFunctions()
        self._callbacks.logger = fmi2CallbackLoggerTYPE(log)
        self._callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(_libc.calloc)
        self._callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(_libc.free)
        addLoggerProxy(ctypes.byref(self._callbacks))
        self.fmu = FMU2Slave(
            guid=guid or self.description.guid,
            unzipDirectory=unpacked,
            modelIdentifier=self.description.coSimulation.modelIdentifier,
            instanceName=name,
        )
        self.fmu.instantiate(callbacks=self._callbacks, loggingOn=logging_on)

    def set(self, **values):
        """Sets variables by name, each with the setter of its type; `q0_1=...` stands for `q0[1]`."""
        for key, value in values.items():
            name = self.name(key)
            setter = {"Real": self.fmu.setReal, "Integer": self.fmu.setInteger,
                      "Boolean": self.fmu.setBoolean}[self.types[name]]
            setter([self.vr[name]], [value])

    @staticmethod
    def name(key):
        if "_" in key and key.rsplit("_", 1)[1].isdigit():
            base, index = key.rsplit("_", 1)
            return f"{base}[{index}]"
        return key

    def get(self, *names):
        return self.fmu.getReal([self.vr[n] for n in names])

    def start(self, start_time=0.0, **values):
        self.fmu.setupExperiment(startTime=start_time)
        self.set(**values)
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()

    def errors(self):
        return [m for (status, _, m) in self.logs if status >= 3]

    def close(self):
        self.fmu.freeInstance()


# Every FMU of the project: one per modelDescription/<Model>.xml (a new model needs no edit here).
MODELS = sorted(p.stem for p in (ROOT / "modelDescription").glob("*.xml"))


@pytest.fixture(scope="session")
def unpacked(tmp_path_factory):
    """The unpacked directory of a model's FMU, extracted once per session."""
    cache = {}

    def get(model):
        if model not in cache:
            cache[model] = extract(fmu_path(model), unzipdir=tmp_path_factory.mktemp(model))
        return cache[model]

    return get


@pytest.fixture
def slave_of(unpacked):
    """Makes Slaves of any model; all are freed after the test."""
    made = []

    def make(model, **kwargs):
        made.append(Slave(unpacked(model), **kwargs))
        return made[-1]

    yield make
    for slave in made:
        slave.close()


@pytest.fixture(scope="session")
def arm_fmu():
    return fmu_path("TwoLinkArm")


@pytest.fixture(scope="session")
def arm_unpacked(unpacked):
    return unpacked("TwoLinkArm")


@pytest.fixture
def arm(slave_of):
    return lambda **kwargs: slave_of("TwoLinkArm", **kwargs)


def expect_failure(slave, call, *words):
    """`call` raises FMPy's call exception and the FMU logged an error containing every word."""
    with pytest.raises(FMICallException):
        call()
    text = " ".join(slave.errors())
    for word in words:
        assert word in text, f"{word!r} not in the log: {slave.logs}"
    slave.logs.clear()


COSIM = ROOT / "target" / "release" / "cosim"


def cosim(*args, cwd=None, env=None, check=True):
    """Runs our `cosim` CLI; returns the completed process (text output)."""
    import subprocess

    if not COSIM.exists():
        pytest.fail(f"{COSIM} is missing: run `cargo build --release -p cosim-cli` (cargo xtask test does)")
    done = subprocess.run([str(COSIM), *map(str, args)], capture_output=True, text=True, cwd=cwd, env=env, timeout=600)
    if check and done.returncode != 0:
        raise AssertionError(f"cosim {' '.join(map(str, args))} failed ({done.returncode}):\n{done.stderr}")
    return done


@pytest.fixture(scope="session")
def python_arm(tmp_path_factory):
    """PyTwoLinkArm.fmu, built once by pythonfmu from tests/third_party/py_two_link_arm.py."""
    import subprocess
    import sys

    out = tmp_path_factory.mktemp("pythonfmu")
    subprocess.run([sys.executable, "-m", "pythonfmu", "build", "-f", ROOT / "tests/third_party/py_two_link_arm.py",
                    "-d", out], check=True, capture_output=True)
    return out / "PyTwoLinkArm.fmu"


def python_env():
    """Our master finds libpython through the interpreter that runs the tests."""
    import os
    import sys

    return dict(os.environ, PYTHON=sys.executable)


FIXTURES = ROOT / "tests" / "fixtures"


def build_fixture(root, folder, source, xml="modelDescription.xml", identifier=None, windows=False):
    """Compiles tests/fixtures/<folder>/<source> with cc into an FMU whose modelDescription is
    <xml> (and, if `windows`, with mingw into its win64 DLL beside); returns the .fmu path
    (named after the model identifier)."""
    import os
    import shutil
    import subprocess

    identifier = identifier or source.rsplit(".", 1)[0]
    build = root / f"build-{identifier}"
    (build / "binaries" / "linux64").mkdir(parents=True)
    shutil.copy(FIXTURES / folder / xml, build / "modelDescription.xml")
    subprocess.run(["cc", "-shared", "-fPIC", "-O1", "-fvisibility=hidden", "-o",
                    build / "binaries" / "linux64" / f"{identifier}.so", FIXTURES / folder / source, "-lm"],
                   check=True)
    if windows:
        (build / "binaries" / "win64").mkdir()
        subprocess.run(["x86_64-w64-mingw32-gcc", "-shared", "-O1", "-o", build / "binaries" / "win64" / f"{identifier}.dll",
                        FIXTURES / folder / source, "-lm"], check=True)
    fmu = shutil.make_archive(str(root / identifier), "zip", build)
    os.replace(fmu, root / f"{identifier}.fmu")
    shutil.rmtree(build)
    return root / f"{identifier}.fmu"


def one_error(done):
    """The single `error:` line of a failed run (exit 1, no panic)."""
    assert done.returncode == 1, (done.returncode, done.stderr)
    assert "panicked" not in done.stderr and "internal error" not in done.stderr, done.stderr
    errors = [line for line in done.stderr.splitlines() if line.startswith("error:")]
    assert len(errors) == 1, done.stderr
    return errors[0]


def pytest_addoption(parser):
    parser.addoption("--fuzz-cases", type=int, default=300,
                     help="mutated archives for tests/test_fuzz.py (each through cosim info and run)")
