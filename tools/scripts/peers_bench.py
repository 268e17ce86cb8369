"""Times libcosim and FMPy on Teleoperation.ssp (paper.ssv, 20 s at 1 ms); prints JSON seconds.

Only the stepping is timed where the master allows it (libcosim: simulate_until after loading;
FMPy: simulate_ssp as a whole, whose loading is a small part of it); and FMPy's whole job
with its CSV written (fmpy_csv), beside which `cargo xtask bench` times a whole `cosim run`."""

import json
import tempfile
import time
from pathlib import Path

from fmpy.ssp.simulation import simulate_ssp
from fmpy.ssp.ssd import read_ssv
from fmpy.util import write_csv
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level


# Pairs of 100-case Python sweeps, on the local cores and on one.
SWEEP_PAIRS = 3


def time_libcosim(ssp):
    """libcosim's stepping of the paper case (loading not timed)."""
    log_output_level(CosimLogLevel.ERROR)
    execution = CosimExecution.from_ssp_file(ssp, step_size=1_000_000)
    start = time.perf_counter()
    assert execution.simulate_until(20_000_000_000)
    return time.perf_counter() - start


def time_fmpy(ssp):
    """FMPy's simulate_ssp of the paper case, and its time with the CSV written too."""
    parameters = read_ssv(ssp, resource="resources/paper.ssv")
    start = time.perf_counter()
    result = simulate_ssp(ssp, stop_time=20.0, step_size=1e-3, parameter_set=parameters)
    fmpy = time.perf_counter() - start
    with tempfile.TemporaryDirectory() as folder:
        write_csv(Path(folder) / "Teleoperation.csv", result)
    return fmpy, time.perf_counter() - start


def main(ssp):
    libcosim = time_libcosim(ssp)
    fmpy, fmpy_csv = time_fmpy(ssp)
    import teleop_fmi
    start = time.perf_counter()
    teleop_fmi.simulate_ssp(ssp, stop_time=20.0, step_size=1e-3, parameter_set="resources/paper.ssv")
    python = time.perf_counter() - start
    cases = [{"fwd_delay.delay": 0.05 * k, "bwd_delay.delay": 0.05 * k} for k in range(100)]
    teleop_fmi.sweep(ssp, cases[:4])  # warm, as the Dask workers are below
    from concurrent.futures import ThreadPoolExecutor

    def timed_sweep(executor):
        start = time.perf_counter()
        teleop_fmi.sweep(ssp, cases, executor=executor)
        return time.perf_counter() - start

    # Alternated pairs, as `cargo xtask bench` times its own: the best of each, and the median
    # over the pairs of one core's time over the local cores'.
    local, single, ratios = [], [], []
    with ThreadPoolExecutor(max_workers=1) as one:
        for round in range(SWEEP_PAIRS):
            if round % 2 == 0:
                local.append(timed_sweep(None))
                single.append(timed_sweep(one))
            else:
                single.append(timed_sweep(one))
                local.append(timed_sweep(None))
            ratios.append(single[-1] / local[-1])
    sweep_local, sweep_one_core, sweep_ratio = min(local), min(single), sorted(ratios)[len(ratios) // 2]
    from distributed import Client, LocalCluster
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, \
            Client(cluster) as client:
        teleop_fmi.sweep(ssp, cases[:4], executor=client)  # workers warm: imported, FMUs cached
        start = time.perf_counter()
        teleop_fmi.sweep(ssp, cases, executor=client)
        sweep_dask = time.perf_counter() - start
    print(json.dumps({"libcosim": libcosim, "fmpy": fmpy, "fmpy_csv": fmpy_csv, "python": python,
                      "sweep_local": sweep_local, "sweep_one_core": sweep_one_core, "sweep_ratio": sweep_ratio,
                      "sweep_dask": sweep_dask}))


if __name__ == "__main__":
    import argparse

    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("ssp", help="the Teleoperation.ssp to time (cargo xtask bench passes target/fmu's)")
    parser.add_argument("--only", choices=["libcosim", "fmpy"],
                        help="time one peer's stepping alone and print {\"seconds\": ...} (the paired rounds)")
    args = parser.parse_args()
    if args.only == "libcosim":
        print(json.dumps({"seconds": time_libcosim(args.ssp)}))
    elif args.only == "fmpy":
        print(json.dumps({"seconds": time_fmpy(args.ssp)[0]}))
    else:
        main(args.ssp)
