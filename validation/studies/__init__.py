"""Studies of the solver: what accuracy costs, which hard cases stay stable, where an edge
lies, and the speed against a peer code.

* :mod:`validation.studies.cost` — error against wall time over grid spacings and scheme
  options, observed orders, fitted cost laws, the Pareto front, the cheapest setting for a
  tolerance (its cases and scheme options in :mod:`validation.studies.cost_cases`), and
  the cost of each physical effect (:mod:`validation.studies.effects`);
* :mod:`validation.studies.stability` — hard cases that must end cleanly;
* :mod:`validation.studies.edges` — where a model deposit's edge lies under five
  definitions, and how x_d converges under each;
* :mod:`validation.studies.peer` — speed against PyClaw on the same radial dam break.

Each study returns plain dictionaries and lists (JSON-ready); the CLI in
:mod:`reports.commands.study` prints and writes them.
"""
