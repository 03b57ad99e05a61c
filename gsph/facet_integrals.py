"""The Lennard-Jones wall force (113) summed over a continuum of wall
particles on a flat facet: a triangle in 3D, a segment in 2D.

A facet of wall particles at spacing ``ds`` pushes a fluid particle at
height ``z < r0`` above its plane, along the facet's normal, by

    G = (1/ds^(d-1)) int_{facet, r < r0} g(r) dA,   g(r) = (A/r) [(r0/r)^4 - (r0/r)^2],

the sum of (113) over its particles at their areal (3D) or line (2D)
density.  Both integrals are in closed form here, so the sum over the
facets of any mesh is the continuum's over the whole surface: facets that
share an edge add up to the facet they make (no double count, no gap),
and on a plane far from its edges ``G`` is the plane's of
:func:`gsph.lennard_jones.plane_forces`.

**3D.** Around the particle's foot ``P`` in the plane, ``dA = rho drho
dtheta`` and ``int_0^rho g r dr`` is ``A [Phi(r) - Phi(z)]``, ``Phi(r) =
r0^2/r - r0^4/(3 r^3)``, ``r^2 = z^2 + rho^2``.  A triangle is the signed
sum of the triangles ``(P, a, b)`` over its edges; on each, the polar
integral runs to the edge's line (distance ``h`` from ``P``) or to the
disc ``rho = R = sqrt(r0^2 - z^2)``, whichever is nearer.  Along the edge
at arc coordinate ``s`` (from the foot of ``P`` on its line), ``int
Phi(r) dpsi`` has the antiderivative (:func:`edge_antiderivative`)

    r0^2 I1 - (r0^4 / (3 z^2)) (I1 - h s / (a^2 r)),   I1 = atan2(z s, h r) / z,

``a^2 = z^2 + h^2``, ``r^2 = a^2 + s^2`` (differentiate to check), and
beyond the disc the integrand is the constant ``A [Phi(r0) - Phi(z)]``.

**2D.** Along a segment, ``int g(sqrt(z^2 + s^2)) ds`` has the
antiderivative ``A [r0^4 s (2 s^2 + 3 z^2) / (3 z^4 r^3) - r0^2 s / (z^2 r)]``.
"""
from __future__ import annotations

import math

import numba


@numba.njit(cache=True, fastmath=False)
def phi(r, r0):
    """``Phi(r) = r0^2/r - r0^4/(3 r^3)``: ``int g(r) r dr = A Phi(r)``."""
    q = r0 / r
    return r0 * q - r0 * q * q * q / 3.0


@numba.njit(cache=True, fastmath=False)
def edge_antiderivative(s, h, z, r0):
    """``int Phi(r) dpsi`` along an edge at distance ``h > 0`` from the
    foot, at arc coordinate ``s`` (``psi = atan(s/h)``), less ``Phi(z) psi``:
    the polar integral out to the edge, per unit ``A`` (module doc)."""
    a2 = z * z + h * h
    r = math.sqrt(a2 + s * s)
    i1 = math.atan2(z * s, h * r) / z
    i3 = (i1 - h * s / (a2 * r)) / (z * z)
    return r0 * r0 * i1 - r0 ** 4 * i3 / 3.0 - phi(z, r0) * math.atan2(s, h)


@numba.njit(cache=True, fastmath=False)
def edge_integral(px, py, ax, ay, bx, by, z, r0):
    """The force per unit ``A`` of the triangle (P, a, b) clipped to the
    disc ``rho < R``: ``int dpsi [Phi(r(min(rho_e, R))) - Phi(z)]`` over the
    angle the edge subtends at P, ``rho_e(psi)`` the distance to the edge's
    line; positive where (P, a, b) turns counter-clockwise."""
    dx = bx - ax
    dy = by - ay
    L = math.sqrt(dx * dx + dy * dy)
    if L <= 0.0:
        return 0.0
    tx = dx / L
    ty = dy / L
    rx = ax - px
    ry = ay - py
    sa = rx * tx + ry * ty
    mx = rx - sa * tx
    my = ry - sa * ty
    cross = mx * ty - my * tx            # the orientation of (P, a, b)
    h = math.sqrt(mx * mx + my * my)
    if h <= 1e-14 * r0:
        return 0.0                       # P on the edge's line: no area
    sb = sa + L
    R2 = r0 * r0 - z * z
    full = phi(r0, r0) - phi(z, r0)      # the integrand beyond the disc
    total = full * (math.atan2(sb, h) - math.atan2(sa, h))
    if h * h < R2:
        sc = math.sqrt(R2 - h * h)
        s1 = max(sa, -sc)
        s2 = min(sb, sc)
        if s2 > s1:
            total += (edge_antiderivative(s2, h, z, r0) - edge_antiderivative(s1, h, z, r0)
                      - full * (math.atan2(s2, h) - math.atan2(s1, h)))
    return total if cross > 0.0 else -total


@numba.njit(cache=True, fastmath=False)
def triangle_integral(px, py, q, z, r0):
    """``int_{triangle, r < r0} g(r) dA / A`` for the foot ``(px, py)`` at
    height ``0 < z < r0`` over the triangle ``q`` (3, 2) in its plane's
    coordinates, counter-clockwise."""
    out = 0.0
    for e in range(3):
        f = (e + 1) % 3
        out += edge_integral(px, py, q[e, 0], q[e, 1], q[f, 0], q[f, 1], z, r0)
    return out


@numba.njit(cache=True, fastmath=False)
def _segment_antiderivative(s, z, r0):
    r = math.sqrt(z * z + s * s)
    z2 = z * z
    return (r0 ** 4 * s * (2.0 * s * s + 3.0 * z2) / (3.0 * z2 * z2 * r * r * r)
            - r0 * r0 * s / (z2 * r))


@numba.njit(cache=True, fastmath=False)
def segment_integral(s, length, z, r0):
    """``int_{segment, r < r0} g(r) ds' / A`` for the foot at arc
    coordinate ``s`` and height ``0 < z < r0`` over the segment ``[0,
    length]``."""
    R = math.sqrt(r0 * r0 - z * z)
    lo = max(-s, -R)
    hi = min(length - s, R)
    if hi <= lo:
        return 0.0
    return _segment_antiderivative(hi, z, r0) - _segment_antiderivative(lo, z, r0)
