"""rollout's parallel speed-up and its cost against `flexarm sweep` on the same 64 cases.

    target/venv/bin/python python/bench/rollout.py

64 runs of the paper's sine (barrier ISMC, continuous coupling, 1 s at 1e-5 s) with the true
stiffness ×0.8 … ×1.2; fastest of 3 repeats each, one run of this script: rollout on one
thread, rollout on every core, and `flexarm sweep` over the same 64 values (no plots).
"""

import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

import flexarm

ROOT = Path(__file__).resolve().parents[2]
scales = [round(float(s), 6) for s in np.linspace(0.8, 1.2, 64)]


def cases():
    return [
        flexarm.Scenario.builtin("paper_sine").set("timing.duration_s", 1.0).set("plant.stiffness_scale", s)
        for s in scales
    ]


def best(f, repeats=3):
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        f()
        out.append(time.perf_counter() - t0)
    return min(out)


scs = cases()
t1 = best(lambda: flexarm.rollout(scs, threads=1))
tn = best(lambda: flexarm.rollout(scs))
with tempfile.TemporaryDirectory() as d:
    sweep = Path(d) / "rollout64.toml"
    sweep.write_text(
        f'name = "rollout64"\nbase = "{ROOT}/scenarios/paper_sine.toml"\n'
        "[set.timing]\nduration_s = 1.0\n"
        f'[[axis]]\nfield = "plant.stiffness_scale"\nvalues = {scales}\n'
    )
    flexarm_bin = ROOT / "target/release/flexarm"
    ts = best(lambda: subprocess.run([str(flexarm_bin), "sweep", str(sweep), "-q", "--no-plots", "-o", d], check=True, stdout=subprocess.DEVNULL))
print(f"64 runs of 1 s: rollout 1 thread {t1:.2f} s, every core {tn:.2f} s ({t1 / tn:.2f}x), flexarm sweep {ts:.2f} s (rollout / sweep = {tn / ts:.2f})")
