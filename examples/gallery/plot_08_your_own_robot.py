"""
Your own robot file
===================

A robot file (TOML; docs: :doc:`../robot-file`) lists the moving bodies, named points on the
ground and on the bodies, the cables as routes through those points, the motors and the limits.
Here a small point-mass camera carrier held by four cables from the top corners of a 4 m x 3 m
frame (the layout of the built-in ``camera4``, scaled down): its static tensions at home and a
picture from :mod:`cablerobot.viz`.
"""

import io

import cablerobot as cr
import matplotlib.pyplot as plt
from cablerobot import viz

MY_ROBOT = """
name = "my_camera"
description = "A 1.5 kg carrier under a 4 m x 3 m frame, 2.5 m high"
gravity = [0.0, 0.0, -9.81]

[[bodies]]
name = "cam"
mass = 1.5                  # kg
inertia = [0.01, 0.01, 0.02]
dofs = ["x", "y", "z"]      # a point mass for the cables
home = [0.3, 0.2, 1.2, 0.0, 0.0, 0.0]

[[points]]
name = "M1"
body = "ground"
position = [-2.0, -1.5, 2.5]
[[points]]
name = "M2"
body = "ground"
position = [2.0, -1.5, 2.5]
[[points]]
name = "M3"
body = "ground"
position = [2.0, 1.5, 2.5]
[[points]]
name = "M4"
body = "ground"
position = [-2.0, 1.5, 2.5]
[[points]]
name = "O"
body = "cam"
position = [0.0, 0.0, 0.0]

[motor]
drum_radius = 0.02          # m
rotor_inertia = 1e-4        # kg m^2
damping = 0.01              # N m s/rad
stall_torque = 2.0          # N m
free_speed = 300.0          # rad/s

[[cables]]
name = "c1"
route = ["M1", "O"]
[[cables]]
name = "c2"
route = ["M2", "O"]
[[cables]]
name = "c3"
route = ["M3", "O"]
[[cables]]
name = "c4"
route = ["M4", "O"]

[limits]
min_tension = 2.0           # N
max_tension = 100.0         # N
min_cable_distance = 0.0    # the cables meet at the carrier
max_tracking_error = 0.01   # m

[payload]
body = "cam"
"""

robot = cr.Robot.from_toml(MY_ROBOT, "my_camera.toml")
print(robot)
tensions = robot.static_tensions(robot.home, payload=0.5)
for name, tension in zip(robot.cable_names, tensions, strict=True):
    print(f"{name:>4s} {tension:8.2f} N")

# %%
# The robot at home with 0.5 kg: cables coloured by their static tensions.
# (``robot_figure`` returns a matplotlib Figure outside pyplot; here it is shown as an image.)
fig = viz.robot_figure(robot, payload=0.5, views=("iso", "top"), width=10.0, height=5.0)
buffer = io.BytesIO()
fig.savefig(buffer, format="png", dpi=80)
buffer.seek(0)
plt.figure(figsize=(10.0, 5.0))
plt.imshow(plt.imread(buffer))
plt.axis("off")
plt.show()
