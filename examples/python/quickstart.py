"""flexarm from Python in 20 lines: load, run, your own controller, compare, linearize.

    python examples/python/quickstart.py [OUT]        # writes OUT/tip_pd (default: results)
"""

import sys

import numpy as np

import flexarm

out = sys.argv[1] if len(sys.argv) > 1 else "results"

# The paper's sine, sampled at its 1e-5 s period (a Python law is stepped once per sample).
sc = flexarm.Scenario.builtin("paper_sine").set("timing.coupling", "sampled")
sc.set("timing.duration_s", 5.0)
paper = flexarm.run(sc)  # the scenario's own law: the barrier ISMC


class TipPd:
    """Tip-angle PD, motor damping, velocity feedforward (V):
    Vm = kp (yd − y) + kd (ẏd − ẏ) − kθ (θ̇ − ẏd) + kv ẏd, kv = F1/F2 = 0.656 V s/rad."""

    def step(self, t, x, refs):
        yd, yd_dot = refs[0, 0], refs[0, 1]
        return 12.0 * (yd - x[0]) + 0.5 * (yd_dot - x[1]) - 0.6 * (x[3] - yd_dot) + 0.656 * yd_dot


mine = flexarm.run(sc, controller=TipPd(), out=f"{out}/tip_pd")
for name, res in [("barrier_ismc", paper), ("tip_pd", mine)]:
    m = res.metrics
    print(f"{name:14s} rms e1 = {m['rms_e1_deg']:.4f} deg, max |Vm| = {m['max_abs_vm']:.2f} V")

A, B, C, D = flexarm.linearize(flexarm.Arm.preset("srv02"))  # control.ss(A, B, C, D) works
print("open-loop poles:", np.round(np.linalg.eigvals(A), 2))
