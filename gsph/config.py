"""The run's resolved configuration and what it refuses.

:class:`Config` turns a case and the ``-gsph_*`` options into the numbers
the method uses (h, the support, the Tait constant, the wall constants...),
once.  :data:`CAPABILITIES` is the one table of combinations that do not
run, each with the reason; :func:`refusal` returns the first that applies,
before anything is built (the driver turns it into exit status 2).
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Callable, NamedTuple

import numpy as np

from . import fluid
from .case import CaseSetup
from .kernels import BOX_SUPPORT, KERNELS, SUPPORT
from .ops import for_dim


@dataclass(frozen=True)
class Config:
    """Scalars of the method for one run (read-only)."""
    dim: int
    kernel_id: int
    box: float            # the kernel's support in the max-norm (cell lists)
    h: float              # smoothing length (-gsph_hdx times dx)
    cutoff: float         # support radius SUPPORT * h
    gamma: float          # Tait exponent (64)
    rho0: float
    c0: float
    mu: float
    kappa: float          # Tait constant rho0 c0^2 / gamma (64)
    zeta_per_rho: float   # bulk viscosity zeta = alpha rho c0 h in (60), over rho
    p_back: float         # background pressure of the stress (64)
    r0: float             # Lennard-Jones reach (113)
    wall_A: float         # Lennard-Jones strength (113)
    mass_solver: str | None
    wall_nodes: str       # none, fixed, noslip, freeslip
    wall_nodes_ghosts: bool   # mirror nodes as the particles' reflections

    @classmethod
    def resolve(cls, case: CaseSetup, opts: dict) -> "Config":
        check_scales(case, opts)
        kid = KERNELS[opts["kernel"]]
        h = opts["hdx"] * case.dx
        pb = opts["background_pressure"]
        A = opts["wall_strength"]
        mode = case.wall_nodes if opts["wall_nodes"] == "case" else opts["wall_nodes"]
        if case.fixed_mirror is None and mode in ("noslip", "freeslip"):
            mode = "fixed" if len(case.fixed_position) else "none"
        return cls(dim=case.dim, kernel_id=kid, box=BOX_SUPPORT[kid], h=h, cutoff=SUPPORT * h,
                   gamma=opts["gamma"], rho0=case.rho0, c0=case.c0, mu=case.mu,
                   kappa=fluid.tait_kappa(case.rho0, case.c0, opts["gamma"]),
                   zeta_per_rho=opts["bulk_viscosity"] * case.c0 * h,
                   p_back=case.background_pressure if pb < 0 else pb,
                   r0=opts["wall_r0"] * h, wall_A=A if A > 0 else default_wall_strength(
                       case, opts),
                   mass_solver=mass_solver(opts), wall_nodes=mode,
                   wall_nodes_ghosts=opts["wall_nodes_layout"] == "ghosts")


def default_wall_strength(case: CaseSetup, opts: dict) -> float:
    """A of (113) when not given: 0.1 c0^2; none with -gsph_scheme projection,
    whose pressure keeps the fluid out of the walls (a stiff penalty would
    bring back a time step of the sound speed's order)."""
    return 0.0 if opts["scheme"] == "projection" else 0.1 * case.c0 ** 2


def check_scales(case: CaseSetup, opts: dict) -> None:
    """The scalars the method derives from the options must be finite and
    positive: a sound speed of 1e300 overflows c0^2 in the Tait constant
    and the wall strength, one of 1e-300 makes both 0 (NaN densities at the
    start); a bad input (OptionError, exit 2) naming the options."""
    from .options import OptionError
    c0, rho0, gamma = float(case.c0), float(case.rho0), float(opts["gamma"])
    h = opts["hdx"] * case.dx
    kappa = rho0 * c0 * c0 / gamma if math.isfinite(c0) else math.inf
    for what, value in (("the Tait constant rho0 c0^2/gamma", kappa),
                        ("c0^2", c0 * c0), ("the smoothing length h", h)):
        if not (math.isfinite(value) and value > 0.0):
            raise OptionError(f"sound speed c0 {c0:g} m/s (-gsph_c0 or the case's c0), "
                              f"rho0 {rho0:g} kg/m^3, -gsph_gamma {gamma:g}, h {h:g} m: "
                              f"{what} is {value:g}; valid: finite and > 0")


def mass_solver(opts) -> str | None:
    """The consistent-mass solve used (``None`` for the diagonal masses):
    ``polynomial`` or ``iterated`` (:mod:`gsph.mass_iterated`), or a
    converged one, where
    ``auto`` takes the factored solve wherever N is square (nodal
    quadrature)."""
    if opts["mass"] != "consistent":
        return None
    if opts["mass_solver"] == "auto":
        return "factored" if opts["quadrature"] == "nodal" else "assembled"
    return opts["mass_solver"]


def _wall_nodes(c, o) -> str:
    return c.wall_nodes if o["wall_nodes"] == "case" else o["wall_nodes"]


def _projection(o) -> bool:
    return o["scheme"] == "projection"


class Capability(NamedTuple):
    """A combination that does not run: the restriction in words, naming the
    options it restricts (the option reference's, docs/options.md), when it
    applies (case, opts, ranks) and the one-line refusal then."""
    restriction: str
    applies: Callable[[CaseSetup, dict, int], bool]
    message: Callable[[CaseSetup, dict, int], str]

    @property
    def options(self) -> tuple[str, ...]:
        """The options the restriction names."""
        return tuple(dict.fromkeys(re.findall(r"-(gsph_\w+)", self.restriction)))


_P = "-gsph_scheme projection: "
# what -gsph_scheme projection (gsph/projection_scheme.py) does not run
PROJECTION_REFUSALS = [
    Capability("-gsph_scheme projection: 2D cases only",
               lambda c, o, r: o["scheme"] not in for_dim(c.dim).schemes,
               lambda c, o, r: f"-gsph_scheme {o['scheme']}: case {c.name} is {c.dim}D, and "
               f"{c.dim}D runs have the schemes {', '.join(for_dim(c.dim).schemes)} "
               f"(the projection is 2D only)"),
    Capability("-gsph_scheme projection: not with several fluids",
               lambda c, o, r: _projection(o) and len(c.materials or [1]) > 1,
               lambda c, o, r: f"{_P}case {c.name} has several fluids; the pressure "
               f"equation has one density"),
    Capability("-gsph_scheme projection: not with inflow or outflow",
               lambda c, o, r: _projection(o) and bool(c.open),
               lambda c, o, r: f"{_P}case {c.name} has inflow or outflow; the projection "
               f"has no inlet condition"),
    Capability("-gsph_scheme projection takes -gsph_quadrature nodal only",
               lambda c, o, r: _projection(o) and o["quadrature"] != "nodal",
               lambda c, o, r: f"{_P}-gsph_quadrature {o['quadrature']}: the projection "
               f"corrects the particles' own velocities; valid: nodal"),
    Capability("-gsph_scheme projection takes -gsph_mass lumped or physical",
               lambda c, o, r: _projection(o) and o["mass"] == "consistent",
               lambda c, o, r: f"{_P}-gsph_mass consistent: valid: lumped, physical"),
    Capability("-gsph_scheme projection takes -gsph_wall_nodes none",
               lambda c, o, r: _projection(o) and _wall_nodes(c, o) != "none",
               lambda c, o, r: f"{_P}case {c.name} uses boundary nodes "
               f"({_wall_nodes(c, o)}); the projection takes the Lennard-Jones walls: add "
               f"-gsph_wall_nodes none"),
    Capability("-gsph_scheme projection: not in a periodic case",
               lambda c, o, r: _projection(o) and any(b is not None for b in c.periodic),
               lambda c, o, r: f"{_P}case {c.name} is periodic; the pressure equation has "
               f"no periodic images"),
    Capability("-gsph_scheme projection: walls at rest only",
               lambda c, o, r: _projection(o) and c.wall_velocity is not None,
               lambda c, o, r: f"{_P}case {c.name} has moving walls; the wall flux of the "
               f"pressure equation is for walls at rest"),
    Capability("-gsph_scheme projection: walls need the case's mirror planes",
               lambda c, o, r: _projection(o) and len(c.wall_position) > 0
               and not c.mirror_planes,
               lambda c, o, r: f"{_P}case {c.name} gives no mirror planes for its walls, "
               f"which the free-surface detection needs next to a wall"),
    Capability("-gsph_scheme projection takes -gsph_wall_model particles",
               lambda c, o, r: _projection(o) and o["wall_model"] in ("planes", "facets"),
               lambda c, o, r: f"{_P}-gsph_wall_model {o['wall_model']}: the free-surface "
               f"detection next to a wall needs the wall particles; add -gsph_wall_model "
               f"particles"),
    Capability("-gsph_scheme projection takes -gsph_move nodal",
               lambda c, o, r: _projection(o) and o["move"] == "xsph",
               lambda c, o, r: f"{_P}-gsph_move xsph: the particles move with their "
               f"projected velocities; valid: nodal"),
]

CAPABILITIES = [
    Capability("several fluids: -gsph_quadrature nodal only",
               lambda c, o, r: len(c.materials or [1]) > 1 and o["quadrature"] != "nodal",
               lambda c, o, r: f"-gsph_quadrature {o['quadrature']}: a case with several "
               f"fluids needs nodal quadrature (the other variants interpolate densities "
               f"(49) across the interfaces)"),
    Capability("-gsph_mass_solver factored needs -gsph_quadrature nodal",
               lambda c, o, r: o["mass"] == "consistent" and o["mass_solver"] == "factored"
               and o["quadrature"] != "nodal",
               lambda c, o, r: f"-gsph_mass_solver factored: needs -gsph_quadrature nodal "
               f"(the quadrature points must be the nodes for a square N); with "
               f"-gsph_quadrature {o['quadrature']} use -gsph_mass_solver assembled or auto"),
    Capability("inflow or outflow: -gsph_quadrature nodal only",
               lambda c, o, r: bool(c.open) and o["quadrature"] != "nodal",
               lambda c, o, r: f"-gsph_quadrature {o['quadrature']}: a case with inflow or "
               f"outflow (case {c.name}) needs nodal quadrature (the other variants keep "
               f"quadrature points of their own that do not follow entering and leaving "
               f"particles)"),
    # several ranks (gsph/layout.py): what is not distributed yet
    Capability("-gsph_case with inflow or outflow: one rank only",
               lambda c, o, r: r > 1 and bool(c.open),
               lambda c, o, r: f"mpiexec -n {r}: case {c.name} has inflow or outflow; the "
               f"swarm grows and shrinks on one rank only, or run on one rank"),
    Capability("several ranks: -gsph_quadrature nodal only",
               lambda c, o, r: r > 1 and o["quadrature"] != "nodal",
               lambda c, o, r: f"mpiexec -n {r}: -gsph_quadrature {o['quadrature']} keeps "
               f"quadrature points of their own that do not migrate yet; use "
               f"-gsph_quadrature nodal, or run on one rank"),
    Capability("-gsph_probes: one rank only",
               lambda c, o, r: r > 1 and bool(o.get("probes", "").strip()),
               lambda c, o, r: f"mpiexec -n {r}: -gsph_probes are not distributed yet (a "
               f"point's support may cross ranks), or run on one rank"),
    Capability("-gsph_wall_model planes: 3D walls of planes at rest, without "
               "-gsph_wall_friction or periodic sides",
               lambda c, o, r: o["wall_model"] == "planes"
               and _planes_refusal(c, o) is not None,
               lambda c, o, r: f"-gsph_wall_model planes: case {c.name}: "
               f"{_planes_refusal(c, o)}; valid: particles"),
    Capability("-gsph_wall_model facets: walls of flat facets at rest, without "
               "-gsph_wall_friction or periodic sides",
               lambda c, o, r: o["wall_model"] == "facets"
               and _facets_refusal(c, o) is not None,
               lambda c, o, r: f"-gsph_wall_model facets: case {c.name}: "
               f"{_facets_refusal(c, o)}; valid: particles"),
    # what a dimension has (gsph.ops; docs/three-dimensions.md)
    Capability("3D: -gsph_quadrature " + ", ".join(for_dim(3).quadratures)
               + " only",
               lambda c, o, r: o["quadrature"] not in for_dim(c.dim).quadratures,
               lambda c, o, r: f"-gsph_quadrature {o['quadrature']}: case {c.name} is "
               f"{c.dim}D, and {c.dim}D runs use "
               f"{' or '.join(for_dim(c.dim).quadratures)} quadrature only; "
               f"valid: {', '.join(for_dim(c.dim).quadratures)}"),
] + PROJECTION_REFUSALS


def _planes_refusal(case: CaseSetup, opts: dict) -> str | None:
    from .wall_planes import check
    return check(case, opts)


def _facets_refusal(case: CaseSetup, opts: dict) -> str | None:
    from .wall_facets import check
    return check(case, opts)


def refusal(case: CaseSetup, opts: dict, ranks: int) -> str | None:
    """The reason this combination does not run, or None."""
    for cap in CAPABILITIES:
        if cap.applies(case, opts, ranks):
            return cap.message(case, opts, ranks)
    return None


def domain_box(case: CaseSetup) -> np.ndarray:
    """The domain bounding box (xmin, xmax, ymin, ymax[, zmin, zmax]) of the
    check "particle outside the domain": the case's, or the box of the
    initial fluid, the wall particles, planes and facets enlarged by its
    own size on every side
    (a splash above an open tank stays inside; a blow-up leaves it)."""
    if case.domain is not None:
        return np.asarray(case.domain, dtype=float)
    d = case.dim
    from .wall_planes import corners
    rects = [np.zeros((0, d))] + [corners(p) for p in case.wall_planes]
    if case.wall_facets is not None:
        rects.append(np.reshape(case.wall_facets[0], (-1, d)))
    pts = np.concatenate([np.reshape(case.fluid_position, (-1, d)),
                          np.reshape(case.wall_position, (-1, d))] + rects)
    lo, hi = pts.min(0), pts.max(0)
    ext = np.maximum(hi - lo, case.dx)
    return np.column_stack([lo - ext, hi + ext]).ravel()
