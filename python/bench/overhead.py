"""What a Python controller and a Python-stepped plant cost, per tick (docs/PERFORMANCE.md).

    target/venv/bin/python python/bench/overhead.py

Each figure is the fastest of 5 repeats (the machine's noise only adds time), all from one
run of this script:
- the LQR sine scenario sampled at 1e-4 s for 20 s (2e5 ticks) with the built-in LQR, the
  same LQR written in Python (numpy), and a tip PD in plain Python floats;
- 1e5 calls of Plant.advance (SRV02, analytic, dt = 1e-5 s) against one Rust RK4 step of the
  same plant (criterion: plant_step/analytic_rk4/1e-5, in the same table).
"""

import sys
import time
from pathlib import Path

import numpy as np

import flexarm

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from test_flexarm import PythonLqr  # noqa: E402


def best(f, repeats=5):
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        f()
        out.append(time.perf_counter() - t0)
    return min(out)


class TipPd:
    def step(self, t, x, refs):
        return 12.0 * (refs[0, 0] - x[0]) + 0.5 * (refs[0, 1] - x[1]) - 0.6 * (x[3] - refs[0, 1]) + 0.656 * refs[0, 1]


sc = flexarm.Scenario.builtin("lqr_sine").set("timing.coupling", "sampled").set("timing.period_s", 1e-4)
ticks = round(20.0 / 1e-4)
lqr = PythonLqr(flexarm.Arm.preset("srv02"))
t_builtin = best(lambda: flexarm.run(sc))
t_py_lqr = best(lambda: flexarm.run(sc, controller=lqr))
t_py_pd = best(lambda: flexarm.run(sc, controller=TipPd()))
print(f"closed loop, {ticks} ticks at 1e-4 s (fastest of 5):")
for name, t in [("built-in LQR", t_builtin), ("Python LQR (numpy)", t_py_lqr), ("Python tip PD (floats)", t_py_pd)]:
    print(f"  {name:24s} {t:7.3f} s  {1e9 * t / ticks:8.0f} ns/tick  {t / t_builtin:6.1f}x built-in")

plant = flexarm.Plant(flexarm.Arm.preset("srv02"))
plant.reset(np.zeros(4))
n = 100_000


def steps():
    for k in range(n):
        plant.advance(k * 1e-5, 1e-5, 1.0)


t_adv = best(steps)
print(f"Plant.advance from Python: {1e9 * t_adv / n:.0f} ns per call ({n} calls, fastest of 5)")
