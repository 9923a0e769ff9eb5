"""The project's single pint unit registry.

Every module that needs units imports :data:`ureg` (or :data:`Q_`) from here; nothing
else in slumplab creates a :class:`pint.UnitRegistry`.  The registry is installed as
pint's application registry and as pint-pandas' registry, so quantities built by pandas
columns, by the CLI and by the lab-data readers are all compatible.
"""

from __future__ import annotations

import pint
import pint_pandas

ureg = pint.UnitRegistry()
pint.set_application_registry(ureg)
pint_pandas.PintType.ureg = ureg
Q_ = ureg.Quantity

__all__ = ["ureg", "Q_"]
