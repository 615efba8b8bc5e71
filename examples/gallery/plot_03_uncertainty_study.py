"""
A (tiny) uncertainty study
==========================

A study file names the uncertain parameters with their distributions and a design; the runs
go to Dask workers and into an SQLite database, and the report gives the probability that the
constraints hold with its exact interval (docs: :doc:`../uncertainty-studies`,
:doc:`../study-file`). Here: Fig. 7's unknown payload, U(0, 0.5) kg with the controller
assuming 0.25 kg, on an 8 s path with 6 samples (``examples/study_fig7_payload.toml`` is the
full-size study: 20 s, 32 samples).
"""

import os
import tempfile

import cablerobot.study as study
import matplotlib.pyplot as plt
from dask.distributed import Client

STUDY = """
name = "gallery-unknown-payload"
robot = "dual_stage"
[controller]
type = "sdre"
[payload]
model = 0.25
[trajectory]
duration = 8.0
[timing]
output_dt = 0.01
[constraints]
apply = ["torque", "accuracy", "tension", "interference"]
[[parameters]]
name = "payload"
distribution = "uniform"
low = 0.0
high = 0.5
[design]
type = "monte_carlo"
n = 6
seed = 7
"""

# %%
# Run it on an in-process Dask cluster (a script started from the command line can leave the
# client out: ``study.run`` then starts one worker process per core).
spec = study.parse_study(STUDY, "gallery.toml")
with (
    tempfile.TemporaryDirectory() as tmp,
    Client(processes=False, n_workers=1, threads_per_worker=1) as client,
):
    frame = study.run(spec, db=os.path.join(tmp, "study.db"), client=client)
print(frame[["payload", "status", "feasible", "max_tracking_error", "min_torque_margin"]])
print(f"P(every constraint holds) = {frame['feasible'].mean():.2f} over {len(frame)} runs")

# %%
# The worst tracking error grows with the part of the payload the controller does not know.
fig, ax = plt.subplots(figsize=(6, 4))
ax.plot(frame["payload"], 1e3 * frame["max_tracking_error"], "o")
ax.set_xlabel("payload carried [kg] (the controller assumes 0.25 kg)")
ax.set_ylabel("max position error [mm]")
fig.tight_layout()
