"""The paper's application: its studies (Figs. 7-14, the results table), the controller
comparison and the figures (``cablerobot paper``; docs/studies.md).

- :mod:`cablerobot.paper.studies`: the studies' registry and ``run_paper``;
- :mod:`cablerobot.paper.controller_comparison`: the controller comparison (issue 13);
- :mod:`cablerobot.paper.figures`: the figures (matplotlib).
"""
