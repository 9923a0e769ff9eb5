"""The friction kinds a kernel variant is built for (compile-time constants; pure Python).

The floats the kernels read are :class:`model.kernels.records.Params`.
"""

from __future__ import annotations

# Friction kinds of the kernel variants (compile-time constants); a frictionless scene runs
# the Coulomb kernel with mu = 0.  POULIQUEN: Pouliquen & Forterre's (2002) law.
COULOMB, MU_I, POULIQUEN = 1, 2, 3
#: Every friction kind a variant may be built for.
FRICTION_KINDS = (COULOMB, MU_I, POULIQUEN)
