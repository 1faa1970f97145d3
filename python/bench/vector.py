"""Throughput of flexarm.gym's vector environment against a flexarm sweep of the same runs.

    target/venv/bin/python python/bench/vector.py [--envs 64] [--duration 20]

Both simulate `num_envs` episodes of the SRV02Sine-v0 task (scenarios/tasks/srv02_sine.toml,
1 kHz control, plant step 1e-4 s) on every core:
- the vector environment, stepped with zero actions and with a numpy state feedback (the
  Python side of a policy);
- `flexarm sweep` over the same scenario with its LQR, 64 cases (a phase axis of the
  disturbance), no plots.
It prints simulated seconds per wall-clock second for each and their ratio, and the time per
vector step spent outside the native step (the Python side: argument checks, info).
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
    venv = fg.make_vec("flexarm/SRV02Sine-v0", num_envs, duration_s=duration)
    venv.reset(seed=0)
    a = np.zeros((num_envs, 1))
    t0 = time.perf_counter()
    native = 0.0
    for _ in range(venv.max_steps):
        t1 = time.perf_counter()
        venv._core.step(a, True)
        native += time.perf_counter() - t1
    core = time.perf_counter() - t0
    venv.reset(seed=0)
    t0 = time.perf_counter()
    for _ in range(venv.max_steps):
        venv.step(a)
    full = time.perf_counter() - t0
    return core, native, full, venv.max_steps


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
    a = ap.parse_args()
    sim = a.envs * a.duration
    core, native, full, steps = vector_full(a.envs, a.duration)
    sw = sweep(a.envs, a.duration)
    print(f"{a.envs} environments × {a.duration} s of SRV02Sine-v0 ({steps} vector steps), {os.cpu_count()} cores")
    print(f"vector env, native step only: {sim / core:8.1f} simulated s per s")
    print(f"vector env, full step():      {sim / full:8.1f} simulated s per s")
    print(f"flexarm sweep (LQR):          {sim / sw:8.1f} simulated s per s")
    print(f"ratio vector step() / sweep:  {sw / full:8.2f}")
    print(f"per vector step: {1e6 * full / steps:.1f} µs, of which native {1e6 * native / steps:.1f} µs, "
          f"Python side (checks, info) {1e6 * (full - native) / steps:.1f} µs")


if __name__ == "__main__":
    sys.exit(main())
