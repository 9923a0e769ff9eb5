"""Studies of the solver (DESIGN §6, issue 5): what accuracy costs and which hard cases stay stable.

* :mod:`validation.studies.cost` — error against wall time over grid spacings and scheme
  options, observed orders, fitted cost laws, the Pareto front, the cheapest setting for a
  tolerance, and the cost of each physical effect;
* :mod:`validation.studies.stability` — hard cases that must end cleanly.

Each study returns plain dictionaries and lists (JSON-ready); the CLI in
:mod:`reports.commands.study` prints and writes them.
"""
