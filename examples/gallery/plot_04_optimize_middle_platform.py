"""
Optimising the middle platform's path
=====================================

The middle platform B has six coordinates that C's path does not fix; how it moves decides
how much the path can carry. :func:`cablerobot.optimize.search.optimize_middle_path` maximises the
closed-form capacity along the path (:func:`cablerobot.capacity.path_capacity`) over B's path
parameters with CMA-ES (docs: :doc:`../optimize`, :doc:`../capacity`). A tiny budget here
(240 candidates, in this process, from B following C 5 cm above it); ``cablerobot optimize middle-path`` runs 1500 and verifies
the optimum in closed loop (10.01 kg, :doc:`../results`).
"""

import cablerobot as cr
import matplotlib.pyplot as plt
from cablerobot.optimize.search import MiddlePathSpec, OptimizerSettings, optimize_middle_path

robot = cr.load_robot("dual_stage")
spec = MiddlePathSpec()  # the paper's 20 s circle, one harmonic per coordinate of B
# a small first step (5 % of each range) suits the tiny budget
settings = OptimizerSettings(max_evaluations=240, workers=1, seed=1, sigma0=0.05)
result = optimize_middle_path(robot, spec, settings)
print(f"start (B follows C): {result.start_evaluation.capacity_kg:.3f} kg")
print(
    f"best found:          {result.evaluation.capacity_kg:.3f} kg ({result.evaluations} candidates)"
)
for name, value in zip(result.names, result.parameters, strict=True):
    print(f"  {name:>12s} = {value:+.4f}")

# %%
# The best capacity so far per generation.
evaluations, best = zip(*result.history, strict=True)
fig, ax = plt.subplots(figsize=(6, 4))
ax.step(evaluations, best, where="post")
ax.set_xlabel("candidates rated")
ax.set_ylabel("best closed-form capacity [kg]")
fig.tight_layout()
