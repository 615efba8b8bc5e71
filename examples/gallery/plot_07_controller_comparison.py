"""
Comparing controllers with an unknown payload
=============================================

A small subset of the controller comparison (docs: :doc:`../controller-comparison`): the
controller's model assumes no payload while the plant carries 1 kg. Open loop sinks, LQR and
the plain SDRE sag by a constant error, and the SDRE with integral action removes the sag.
A 3 s path; ``cablerobot paper --only controllers`` runs the whole comparison.
"""

import cablerobot as cr
import matplotlib.pyplot as plt

robot = cr.load_robot("dual_stage")
path = cr.paper_path(duration=3.0)
controllers = {
    "LQR": cr.LQR(),
    "SDRE": cr.SDRE(),
    "SDRE + integral action": cr.SDRE(integral=cr.IntegralAction()),
}
fig, ax = plt.subplots(figsize=(7, 4))
for name, controller in controllers.items():
    run = cr.simulate(
        robot, path, controller=controller, payload=1.0, model_payload=0.0, output_dt=0.01
    )
    worst = 1e3 * run.summary["max_position_error"]["value"]
    print(f"{name:>24s}: worst error {worst:.3f} mm")
    ax.plot(run.t, 1e3 * run.position_error, label=name)
ax.set_xlabel("t [s]")
ax.set_ylabel("position error of C [mm]")
ax.legend()
fig.tight_layout()
