"""Throughput of flexarm.gym's vector environment against a flexarm sweep of the same runs.

    target/venv/bin/python python/bench/vector.py [--envs 64] [--duration 20]

Both simulate `num_envs` episodes of the SRV02Sine-v0 task (scenarios/tasks/srv02_sine.toml,
1 kHz control, plant step 1e-4 s) on every core:
- the vector environment, stepped with zero actions (a policy's own cost is the user's);
- `flexarm sweep` over the same scenario with its LQR, 64 cases (a phase axis of the
  disturbance), no plots.
It prints simulated seconds per wall-clock second for each (the best of --repeat runs, the
machine being noisy) and their ratio, and the time per vector step spent outside the native
call (the Python side: the argument check and the call).
"""

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import flexarm.gym as fg

ROOT = Path(__file__).resolve().parents[2]


def vector_full(num_envs, duration):
    """(native-only time, native time inside step(), full step() time, steps) of one episode
    of every environment, zero actions."""
    venv = fg.make_vec("flexarm/SRV02Sine-v0", num_envs, duration_s=duration)
    a = np.zeros((num_envs, 1))
    venv.reset(seed=0)
    t0 = time.perf_counter()
    for _ in range(venv.max_steps):
        venv._core.step(a, False)
    core = time.perf_counter() - t0
    venv.reset(seed=0)
    t0 = time.perf_counter()
    for _ in range(venv.max_steps):
        venv.step(a)
    full = time.perf_counter() - t0
    return core, full, venv.max_steps


def sweep(num_envs, duration):
    exe = ROOT / "target" / "release" / "flexarm"
    with tempfile.TemporaryDirectory() as d:
        f = Path(d) / "bench.toml"
        f.write_text(
            f'base = "{ROOT / "scenarios" / "tasks" / "srv02_sine.toml"}"\n'
            f"[set.timing]\nduration_s = {duration}\n"
            f'[[axis]]\nfield = "plant.disturbance.phase"\nrange = {{ from = 0.0, to = 1.0, steps = {num_envs} }}\n'
        )
        t0 = time.perf_counter()
        subprocess.run([str(exe), "sweep", str(f), "-o", d, "--no-plots", "-q"], check=True,
                       stdout=subprocess.DEVNULL)
        return time.perf_counter() - t0


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--envs", type=int, default=64)
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--repeat", type=int, default=3, help="repetitions; the best of each is kept (default 3)")
    a = ap.parse_args()
    sim = a.envs * a.duration
    core = full = sw = float("inf")
    for _ in range(a.repeat):
        c, f, steps = vector_full(a.envs, a.duration)
        core, full, sw = min(core, c), min(full, f), min(sw, sweep(a.envs, a.duration))
    print(f"{a.envs} environments × {a.duration} s of SRV02Sine-v0 ({steps} vector steps), {os.cpu_count()} cores, best of {a.repeat}")
    print(f"vector env, native step only: {sim / core:8.1f} simulated s per s")
    print(f"vector env, full step():      {sim / full:8.1f} simulated s per s")
    print(f"flexarm sweep (LQR):          {sim / sw:8.1f} simulated s per s")
    print(f"ratio vector step() / sweep:  {sw / full:8.2f}")
    print(f"per vector step: {1e6 * full / steps:.1f} µs, of which the native call {1e6 * core / steps:.1f} µs "
          f"(simulation, threads, result arrays and the info dict) and the Python side {1e6 * (full - core) / steps:.1f} µs")


if __name__ == "__main__":
    sys.exit(main())
