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
disc ``rho = R = sqrt(r0^2 - z^2)``, whichever is nearer.  The ``Phi(z)``
part is ``Phi(z)`` times the angle the triangle winds round ``P`` (2 pi
inside, 0 outside), taken apart: summed over the edges it would cancel to
round-off of size ``r0^4/z^3`` where the foot is outside.  Along the edge,
at arc coordinate ``s`` from the foot of ``P`` on its line, ``int Phi(r)
dpsi`` has the antiderivative (:func:`edge_antiderivative`)

    r0^2 I1 - (r0^4 / 3) I3,   I1 = atan(u) / z,   I3 = (atan(u) - u) / z^3 + u / (z a^2),

``u = z s / (h r)``, ``a^2 = z^2 + h^2``, ``r^2 = a^2 + s^2`` (differentiate
to check), evaluated without the ``1/z`` (``(atan(u) - u)/u^3`` by its
series at small ``u``); beyond the disc the integrand is ``Phi(r0)``.

**2D.** Along a segment, ``int g(sqrt(z^2 + s^2)) ds`` from ``s1`` to
``s2`` is ``A (t2 - t1) [r0^4/(3 z^4) (3 - t1^2 - t1 t2 - t2^2) - r0^2/z^2]``,
``t = s/r``; where the foot lies beyond the segment's end (``s1 s2 > 0``)
both factors are taken in forms free of the cancellation ``t2 - t1 =
O(z^2)`` (:func:`segment_integral`).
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
def _atan_ratio(u):
    """``atan(u)/u`` and ``(atan(u) - u)/u^3``, by their series at small ``u``."""
    u2 = u * u
    if u2 < 1e-4:
        return (1.0 - u2 / 3.0 + u2 * u2 / 5.0 - u2 * u2 * u2 / 7.0,
                -1.0 / 3.0 + u2 / 5.0 - u2 * u2 / 7.0 + u2 * u2 * u2 / 9.0)
    at = math.atan(u)
    return at / u, (at - u) / (u2 * u)


@numba.njit(cache=True, fastmath=False)
def edge_antiderivative(s, h, z, r0):
    """``int Phi(r) dpsi`` along an edge at distance ``h > 0`` from the
    foot, at arc coordinate ``s`` (``psi = atan(s/h)``; module doc)."""
    a2 = z * z + h * h
    r = math.sqrt(a2 + s * s)
    w = s / (h * r)
    q1, q3 = _atan_ratio(z * w)
    i1 = w * q1
    i3 = q3 * w * w * w + w / a2
    return r0 * r0 * i1 - r0 ** 4 * i3 / 3.0


@numba.njit(cache=True, fastmath=False)
def edge_integral(px, py, ax, ay, bx, by, z, r0):
    """The edge (a, b)'s share of a triangle's force per unit ``A`` about
    the foot P, without its ``Phi(z)`` part: ``int dpsi Phi(r(min(rho_e,
    R)))`` over the angle the edge subtends at P (``rho_e(psi)`` the
    distance to the edge's line), and that signed angle; both positive
    where (P, a, b) turns counter-clockwise."""
    dx = bx - ax
    dy = by - ay
    L = math.sqrt(dx * dx + dy * dy)
    if L <= 0.0:
        return 0.0, 0.0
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
        return 0.0, 0.0                  # P on the edge's line: no area
    sb = sa + L
    R2 = r0 * r0 - z * z
    angle = math.atan2(sb, h) - math.atan2(sa, h)
    total = phi(r0, r0) * angle          # the integrand beyond the disc
    if h * h < R2:
        sc = math.sqrt(R2 - h * h)
        s1 = max(sa, -sc)
        s2 = min(sb, sc)
        if s2 > s1:
            total += (edge_antiderivative(s2, h, z, r0) - edge_antiderivative(s1, h, z, r0)
                      - phi(r0, r0) * (math.atan2(s2, h) - math.atan2(s1, h)))
    if cross > 0.0:
        return total, angle
    return -total, -angle


@numba.njit(cache=True, fastmath=False)
def _disc_misses(px, py, q, R2):
    """Whether the disc of radius ``sqrt(R2)`` about (px, py) misses the
    counter-clockwise triangle ``q``."""
    inside = True
    best = math.inf
    for e in range(3):
        f = (e + 1) % 3
        ex = q[f, 0] - q[e, 0]
        ey = q[f, 1] - q[e, 1]
        wx = px - q[e, 0]
        wy = py - q[e, 1]
        if ex * wy - ey * wx < 0.0:
            inside = False
        L2 = ex * ex + ey * ey
        t = 0.0 if L2 <= 0.0 else min(1.0, max(0.0, (wx * ex + wy * ey) / L2))
        cx = wx - t * ex
        cy = wy - t * ey
        best = min(best, cx * cx + cy * cy)
    return not inside and best >= R2


@numba.njit(cache=True, fastmath=False)
def triangle_integral(px, py, q, z, r0):
    """``int_{triangle, r < r0} g(r) dA / A`` for the foot ``(px, py)`` at
    height ``0 < z < r0`` over the triangle ``q`` (3, 2) in its plane's
    coordinates, counter-clockwise; exactly 0 where the cut-off disc
    misses the triangle."""
    if _disc_misses(px, py, q, r0 * r0 - z * z):
        return 0.0
    out = 0.0
    winding = 0.0
    for e in range(3):
        f = (e + 1) % 3
        part, angle = edge_integral(px, py, q[e, 0], q[e, 1], q[f, 0], q[f, 1], z, r0)
        out += part
        winding += angle
    # 2 pi inside, 0 outside (to round-off); on an edge or a vertex its angle
    if abs(winding) < 1e-9:
        winding = 0.0
    elif abs(winding - 2.0 * math.pi) < 1e-9:
        winding = 2.0 * math.pi
    return out - phi(z, r0) * winding


@numba.njit(cache=True, fastmath=False)
def segment_integral(s, length, z, r0):
    """``int_{segment, r < r0} g(r) ds' / A`` for the foot at arc
    coordinate ``s`` and height ``0 < z < r0`` over the segment ``[0,
    length]`` (module doc)."""
    R = math.sqrt(r0 * r0 - z * z)
    s1 = max(-s, -R)
    s2 = min(length - s, R)
    if s2 <= s1:
        return 0.0
    z2 = z * z
    r1 = math.sqrt(z2 + s1 * s1)
    r2 = math.sqrt(z2 + s2 * s2)
    if s1 * s2 > 0.0:       # the foot beyond an end: t2 - t1 and 1 - t1 t2 are O(z^2)
        dt_z2 = (s2 - s1) * (s2 + s1) / (r1 * r2 * (s2 * r1 + s1 * r2))
        c_z2 = (s1 * s1 + s2 * s2 + z2) / (r1 * r2 * (r1 * r2 + s1 * s2))
        return dt_z2 * (r0 ** 4 / 3.0 * (1.0 / (r1 * r1) + 1.0 / (r2 * r2) + c_z2)
                        - r0 * r0)
    t1 = s1 / r1
    t2 = s2 / r2
    return (t2 - t1) * (r0 ** 4 / (3.0 * z2 * z2) * (3.0 - t1 * t1 - t1 * t2 - t2 * t2)
                        - r0 * r0 / z2)
