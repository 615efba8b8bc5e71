"""
A workspace and capacity map
============================

Over a grid of end-effector positions (the other coordinates at home):
:func:`cablerobot.workspace.slice_map` tells which poses are wrench-feasible (every cable
within its tension bounds against gravity and the payload) and interference-free, and the
static payload capacity at each (docs: :doc:`../workspace`). The 8-cable CoGiRo, on a coarse
grid.
"""

import cablerobot as cr
import matplotlib.pyplot as plt
import numpy as np
from cablerobot.workspace import slice_map

robot = cr.load_robot("cogiro")
wmap = slice_map(
    robot,
    {"z": 2.0},
    {"x": (-7.5, 7.5), "y": (-5.5, 5.5)},
    resolution=31,
    payload_range=(0.0, 800.0),
    capacity_max=3000.0,
)
feasible = wmap.grid("valid")
capacity = np.where(feasible > 0, wmap.grid("capacity"), np.nan)
print(f"{int(feasible.sum())} of {feasible.size} poses valid with 0-800 kg")

fig, ax = plt.subplots(figsize=(7, 5))
image = ax.pcolormesh(wmap.values[0], wmap.values[1], capacity, shading="auto")
fig.colorbar(image, label="static payload capacity [kg]")
ax.set_xlabel("x [m]")
ax.set_ylabel("y [m]")
ax.set_title("CoGiRo at z = 2 m (blank: not wrench-feasible or interfering)")
ax.set_aspect("equal")
fig.tight_layout()
