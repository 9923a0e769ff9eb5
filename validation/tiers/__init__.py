"""The harness's three tiers, and the paper's stated comparisons beside them.

* :mod:`~slumplab.validation.tiers.verification` — the solver against exact solutions
  (:mod:`~slumplab.validation.tiers.analytic`);
* :mod:`~slumplab.validation.tiers.reproduction` — the paper's model-only findings
  (checks in :mod:`~slumplab.validation.tiers.reproduction_checks`);
* :mod:`~slumplab.validation.tiers.validation` — each case against its lab measurements;
* :mod:`~slumplab.validation.tiers.claims` — the bundled ``claims.csv`` beside our results.
"""
