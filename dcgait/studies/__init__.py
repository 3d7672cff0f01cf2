"""The studies built on the pipeline: each chooses gaits with registered proposers on a protocol
of rollouts, reports them on fresh ones with paired tests, and renders its report.

- :mod:`dcgait.studies.paper`: the paper's Figs. 5-6, its open questions (sample efficiency,
  held-out contexts and robots) and the baselines that say what the model adds;
- :mod:`dcgait.studies.beyond`: robots no library holds, and robots with a failed joint.
"""
