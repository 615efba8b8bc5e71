"""
The dynamic load-carrying capacity and why it binds
===================================================

The DLCC is the largest payload with which every constraint holds along the path: every motor
inside its torque-speed envelope, the end-effector within the accuracy bound, every cable taut
and no two cables touching. :func:`cablerobot.find_dlcc` searches it with closed-loop runs and
says which constraint binds, where and when (docs: :doc:`../dlcc`). A 4 s path keeps the
search short here; ``bash scripts/main.sh`` runs the paper's 20 s path.
"""

import cablerobot as cr
import matplotlib.pyplot as plt

robot = cr.load_robot("dual_stage")
path = cr.paper_path(duration=4.0)
capacity = cr.find_dlcc(robot, path)
print(f"DLCC = {capacity.payload_kg:.3f} kg")
print("binding:", capacity.binding)

# %%
# The torque margin of each motor (its envelope minus its torque) in a run carrying the DLCC:
# the binding motor touches zero.
run = cr.simulate(robot, path, payload=capacity.payload_kg, output_dt=0.01)
fig, ax = plt.subplots(figsize=(7, 4))
ax.plot(run.t, run.torque_margin)
ax.axhline(0.0, color="k", lw=0.8)
ax.set_xlabel("t [s]")
ax.set_ylabel("torque margin per motor [N m]")
ax.set_title(f"carrying the DLCC, {capacity.payload_kg:.2f} kg")
fig.tight_layout()
