"""
Tension distribution within bounds
==================================

A robot with more cables than coordinates has many tension sets that hold it; the tension
distribution picks one inside ``[T_min, T_max]`` (a QP, or Pott's improved closed form) and
reports an infeasible pose with the cable and bound it breaks, never clamping it (docs:
:doc:`../tension-distribution`). The 8-cable CoGiRo at home with increasing payloads: beyond
about 1.2 t no distribution within 100..5000 N exists, and the message says which cable and
bound.
"""

import cablerobot as cr
import matplotlib.pyplot as plt
import numpy as np
from cablerobot.tensions import static_distribution, tension_bounds

robot = cr.load_robot("cogiro")
lower, upper = tension_bounds(robot)
payloads = np.linspace(0.0, 1600.0, 17)
rows = []
for payload in payloads:
    qp = static_distribution(robot, robot.home, payload=payload)
    rows.append(qp.tensions if qp.feasible else np.full(robot.num_cables, np.nan))
    print(f"{payload:6.0f} kg: {qp.message}")

fig, ax = plt.subplots(figsize=(7, 4))
ax.plot(payloads, np.array(rows), marker="o")
ax.axhline(lower.min(), color="k", ls="--", lw=0.8)
ax.axhline(upper.max(), color="k", ls="--", lw=0.8)
ax.set_xlabel("payload [kg]")
ax.set_ylabel("cable tensions (QP) [N]")
fig.tight_layout()
