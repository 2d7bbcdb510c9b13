"""Motion planning for aerial pick-and-place (Cao et al.), as a library.

Conventions, stated once for the whole package:

- World frame z-up; gravity is ``-g e_3``. Paper coordinates (z along gravity) are read with z negated.
- SI units: metres, seconds, radians in code (degrees only in files people edit, e.g. ``yaw_deg``).
- A half-space row ``(a, b)`` means ``a . x <= b``; a polyhedron is ``A x <= b``.
- Quaternions, where any appear, are ``wxyz``.

This package never imports viser or the studio.
"""

__version__ = "0.1.0"
