"""The paper's parameter set, defined once (Maeno, Hogg, Sparks & Matson 2013).

Every default that comes from the paper — the release geometry, the bulk density, the
plane and grid, gravity and the μ(I) constant — is a plain SI float here, with the place in
the paper it comes from.  All layers import it (it imports nothing), so a number such as
1400 kg m⁻³ is written in exactly one place.

References are to M. Maeno, A. J. Hogg, R. S. J. Sparks and G. P. Matson, "Unconfined
slumping of a granular mass on a slope", Phys. Fluids 25, 023302 (2013).
"""

from __future__ import annotations

#: Gravitational acceleration [m s^-2] (standard value; the paper does not state one).
G = 9.81

#: Bulk density of the released ballotini [kg m^-3]: "a measured bulk density of
#: 1.4 g/cm³" (Sec. III.A).
BULK_DENSITY = 1400.0

#: Radius of the release tube [m]: r0 = 5 cm (Sec. III.A).
R0 = 0.05

#: Mean grain diameter of the fine ballotini [m]: 100 µm (Table I).
GRAIN_DIAMETER = 100e-6

#: Down-slope length of the model plane [m] (Sec. II: 800 cells of 2.5 mm).
PLANE_LENGTH = 2.0

#: Cross-slope width of the model plane [m] (Sec. II: 480 cells of 2.5 mm).
PLANE_WIDTH = 1.2

#: The paper's cell size [m]: dx = dy = 2.5 mm (Sec. II).
DX = 2.5e-3

#: The paper's grid [cells]: 800 x 480 (Sec. II).
NX, NY = 800, 480

#: Distance of the release axis from the up-slope edge of the plane [m].  The paper does
#: not say where the release sits; 0.5 m is slumplab's choice (centred across).
RELEASE_X = 0.5

#: The μ(I) law's constant I0 [-] (Sec. II, eq. 9: I0 = 0.3, after GDR MiDi 2004).
I0 = 0.3

__all__ = ["G", "BULK_DENSITY", "R0", "GRAIN_DIAMETER", "PLANE_LENGTH", "PLANE_WIDTH",
           "DX", "NX", "NY", "RELEASE_X", "I0"]
