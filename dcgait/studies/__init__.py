"""The studies built on the pipeline: each chooses gaits with registered proposers on a protocol
of rollouts, reports them on fresh ones with paired tests, and renders its report.

- :mod:`dcgait.studies.paper`: the paper's Figs. 5-6, its open questions (sample efficiency,
  held-out contexts and robots) and the baselines that say what the model adds;
- :mod:`dcgait.studies.beyond`: robots no library holds, and robots with a failed joint.

Shared by them, one concern each: :mod:`~dcgait.studies.stats` (the one effect statistic,
paired tests, summaries, ANOVA), :mod:`~dcgait.studies.efficiency` (rollouts to a target),
:mod:`~dcgait.studies.held_out` (leave one context out), :mod:`~dcgait.studies.ceiling`
(what the library's own gaits can reach, which of them transfers),
:mod:`~dcgait.studies.plots`, the report text (:mod:`~dcgait.studies.reports`,
:mod:`~dcgait.studies.beyond_report`) and :mod:`~dcgait.studies.claims` (every claim of the
README and the docs, generated from the committed runs).
"""
