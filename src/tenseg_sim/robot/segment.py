"""Geometry of one dual-triangle tensegrity segment.

A segment is two rigid isosceles triangles (half base width ``a``, height ``b``) that touch apex
to apex at a passive hinge; two springs join the left base vertices and the right ones ("left" is
+y at ``q = 0``). The spring lengths in closed form::

    L_left(q)  = 2 (b cos(q/2) - a sin(q/2))
    L_right(q) = 2 (b cos(q/2) + a sin(q/2))

both ``2b`` at ``q = 0``. A positive ``q`` (counter-clockwise) shortens the left spring, which
reaches zero length, the triangles touching, at ``|q| = 2 atan(b/a)`` (the geometric limit).

More: the documentation's *Conventions* page (``docs/conventions.md``).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

#: Relative margin between the feasible limit and the working limit.
WORKING_MARGIN = 0.1
#: Thickness of the triangles along z [m].
THICKNESS = 0.01
#: Effective density of the triangles [kg/m^3] (3D-printed plastic at about 30 % infill).
DENSITY = 400.0


def spring_lengths(q: ArrayLike, a: float, b: float) -> tuple[NDArray, NDArray]:
    """Lengths of the left and right springs.

    Args:
        q: Joint angle(s) [rad].
        a: Half base width of a triangle [m].
        b: Triangle height [m].

    Returns:
        ``(L_left, L_right)`` [m], each shaped like ``q``.
    """
    h = 0.5 * np.asarray(q, dtype=float)
    c, s = np.cos(h), np.sin(h)
    return 2.0 * (b * c - a * s), 2.0 * (b * c + a * s)


def moment_arms(q: ArrayLike, a: float, b: float) -> tuple[NDArray, NDArray]:
    """Derivatives ``dL_left/dq`` and ``dL_right/dq`` (the moment arms).

    Args:
        q: Joint angle(s) [rad].
        a: Half base width [m].
        b: Triangle height [m].

    Returns:
        ``(dL_left/dq, dL_right/dq)`` [m/rad].
    """
    h = 0.5 * np.asarray(q, dtype=float)
    c, s = np.cos(h), np.sin(h)
    return -(b * s + a * c), a * c - b * s


def geometric_limit(a: float, b: float) -> float:
    """Joint angle at which one spring length reaches zero [rad]: ``2 atan(b/a)``."""
    return float(2.0 * np.arctan2(b, a))


def tension_limit(a: float, b: float) -> float:
    """Largest |q| at which both springs in tension can hold the hinge [rad].

    The right spring's moment arm ``a cos(q/2) - b sin(q/2)`` changes sign at
    ``q = 2 atan(a/b)``: beyond it both springs turn the joint the same way and
    no equilibrium with two positive tensions exists. The feasible range is
    the smaller of this and the geometric limit.
    """
    return float(min(2.0 * np.arctan2(a, b), geometric_limit(a, b)))


def working_limit(a: float, b: float, margin: float = WORKING_MARGIN) -> float:
    """Joint range the controller and the statics use [rad].

    Args:
        a: Half base width [m].
        b: Triangle height [m].
        margin: Fraction of the feasible range kept in reserve, so that both
            springs keep a tension of at least ``margin``-order of the preload.

    Returns:
        ``(1 - margin) * tension_limit(a, b)``.
    """
    return (1.0 - margin) * tension_limit(a, b)
