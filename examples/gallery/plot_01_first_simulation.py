"""
A first closed-loop simulation
==============================

Load the built-in dual-stage robot, let the SDRE controller track a shortened version of the
paper's circle (5 s instead of 20 s) with a payload the controller only half knows, and plot
the end-effector's tracking error and the motor torques.
"""

import cablerobot as cr
import matplotlib.pyplot as plt
import numpy as np

robot = cr.load_robot("dual_stage")
print(robot)
path = cr.paper_path(duration=5.0)  # the paper's circle (radius 5 cm), B fixed 0.20 m below A
result = cr.simulate(
    robot, path, controller="sdre", payload=0.5, model_payload=0.25, output_dt=0.01
)
print(result.summary["max_position_error"])

# %%
# The samples are numpy arrays: time [s], state, desired state and torques [N m].
t = result.t
error_mm = 1e3 * np.linalg.norm(result.X[:, 6:9] - result.X_desired[:, 6:9], axis=1)
fig, (ax1, ax2) = plt.subplots(2, 1, sharex=True, figsize=(7, 5))
ax1.plot(t, error_mm)
ax1.set_ylabel("position error of C [mm]")
ax2.plot(t, result.torques)
ax2.set_ylabel("motor torques [N m]")
ax2.set_xlabel("t [s]")
fig.tight_layout()
