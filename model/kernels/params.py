"""Friction kinds and the indices of the float parameter vector the kernels read (pure
Python; SI units).

The solver fills the vector (``model.solver.kernel_parameters``); the stepper and the face
functions read it.  New entries are appended, never renumbered.
"""

from __future__ import annotations

# Friction kinds of the kernel variants (compile-time constants); a frictionless scene runs
# the Coulomb kernel with mu = 0.  POULIQUEN: Pouliquen & Forterre's (2002) law.
COULOMB, MU_I, POULIQUEN = 1, 2, 3
#: Every friction kind a variant may be built for.
FRICTION_KINDS = (COULOMB, MU_I, POULIQUEN)

#: Index of the parameter vector (floats passed to the kernels).
(P_DX, P_GP, P_GSIN, P_TAN, P_MU, P_MU2, P_I0, P_D, P_HDRY, P_G1, P_G2, P_G3, P_CFL,
 P_HTHIN, P_OUT_TOL) = range(15)
#: ... and those of the Pouliquen-Forterre law (P_MU: tan delta_1, P_MU2: tan delta_2):
#: tan delta_3, tan delta_2 - tan delta_1, L [m], beta, the intermediate exponent gamma.
P_MU3, P_DMU, P_L, P_BETA, P_GEXP = range(15, 20)
#: Length of the parameter vector.
N_PARAMS = 20
