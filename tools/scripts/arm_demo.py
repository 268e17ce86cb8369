"""A short free swing of TwoLinkArm in FMPy: writes out/arm_swing.csv."""

import pathlib
import sys

import numpy as np
from fmpy import simulate_fmu
from fmpy.util import write_csv


def main(fmu, out_dir):
    out = pathlib.Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    result = simulate_fmu(fmu, stop_time=10.0, output_interval=1e-3,
                          start_values={"q0[1]": 0.5, "q0[2]": -0.3})
    csv = out / "arm_swing.csv"
    write_csv(csv, result)
    q = np.column_stack([result["q[1]"], result["q[2]"]])
    print("TwoLinkArm free swing from q0 = (0.5, -0.3) rad, 10 s at 1 ms in FMPy")
    print(f"  q[1] in [{q[:, 0].min():+.4f}, {q[:, 0].max():+.4f}] rad, "
          f"q[2] in [{q[:, 1].min():+.4f}, {q[:, 1].max():+.4f}] rad")
    print(f"  wrote {csv}")


if __name__ == "__main__":
    main(*sys.argv[1:3])
