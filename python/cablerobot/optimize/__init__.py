"""The optimiser application (``cablerobot optimize``; docs/optimize.md).

- :mod:`cablerobot.optimize.search`: middle-platform path and design searches (CMA-ES),
  their specs, settings and results;
- :mod:`cablerobot.optimize.reports`: the reports and figures of the searches;
- :mod:`cablerobot.optimize.tuning`: the reports of the controller tuning
  (``cablerobot optimize controller``).
"""
