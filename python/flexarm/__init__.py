"""flexarm: a benchmark suite for flexible-joint robot control, from Python.

The Quanser SRV02 rotary flexible joint and N-stage flexible-joint arms, on the paper's
analytic model or in the rapier physics engine; the barrier-function integral sliding mode
controller of the paper and baseline laws; and your own controller, run through the same
loop, sensor models, saturation, metrics and reports as the built-in ones.

Units are SI (s, rad, rad/s, V) except scenario fields whose names end in ``_deg``.

A short tour::

    import flexarm
    sc = flexarm.Scenario.builtin("lqr_sine").set("timing.coupling", "sampled")
    res = flexarm.run(sc)                        # the scenario's own law (LQR)
    print(res.metrics["rms_e1_deg"], res.completed)

    class TipPd:                                 # your law: step(t, x, refs) -> u (V)
        def step(self, t, x, refs):
            return 12.0 * (refs[0, 0] - x[0]) + 0.5 * (refs[0, 1] - x[1]) - 0.6 * (x[3] - refs[0, 1]) + 0.656 * refs[0, 1]

    mine = flexarm.run(sc, controller=TipPd(), out="results/tip_pd")
    A, B, C, D = flexarm.linearize(flexarm.Arm.preset("srv02"))

``x`` is the measured state [y1, ẏ1, θ1, θ̇1, y2, …] (rad, rad/s; tip angle y = θ + α),
``refs`` an (N, 5) array [xd, ẋd, ẍd, x⃛d, x⁗d] per stage. ``python/README.md`` has the
whole contract.

Benchmark tasks as Gymnasium environments: ``import flexarm.gym`` (docs/TASKS.md); a
controller ranked on a published suite beside the baselines: ``flexarm.evaluate(TipPd(),
suite="paper-v1")``.
"""

from ._native import (
    Arm,
    BuiltinLaw,
    FlexarmError,
    Plant,
    RunResult,
    Scenario,
    analyze,
    compare,
    evaluate,
    linearize,
    rollout,
    run,
    stiffness_bands,
    sweep,
)

__all__ = [
    "Arm",
    "BuiltinLaw",
    "FlexarmError",
    "Plant",
    "RunResult",
    "Scenario",
    "analyze",
    "compare",
    "evaluate",
    "linearize",
    "rollout",
    "run",
    "stiffness_bands",
    "sweep",
]
