"""Every ``-gsph_*`` option of the solver, declared once.

The declarations (name, type, default, choices, help, group); the table
and its reading, validation and ``-help`` are :mod:`gsph.option_table`'s,
whose functions this module re-exports, so that cases and solver modules
import the options from one place.  Every number the paper fixes is a
named default here.  Case modules declare their own parameters with
:func:`declare` under the prefix ``-gsph_<case>_``.
"""
from __future__ import annotations

from .option_table import (Option, OptionError, case_default, check_given, declare, get,  # noqa: F401
                           in_range, paper_case_defaults, print_help, range_text, read,
                           set_default, table, unknown_options)

# --------------------------------------------------------------------------
# The solver's own options.  Every number the paper fixes is a named default.
# --------------------------------------------------------------------------
G = "method"
declare("gsph_case", str, "dam_break", "case to run: a module of cases/, or a "
        "case file of your own (path/to/my_case.py, docs/cases.md)", files=".py",
        choices=("dam_break", "hydrostatic", "elliptical_drop", "taylor_green",
                 "poiseuille", "two_fluid_dam_break", "gate", "drop_impact",
                 "mould_filling", "standing_wave", "cavity", "dam_break_3d",
                 "hydrostatic_3d", "drop_3d", "lobovsky", "jet_impact", "poiseuille_3d"),
        group="run")
declare("gsph_output_dir", str, "", "directory for HDF5/XDMF/CSV/PNG output "
        "(default out/<case>)", group="run")
declare("gsph_output_every", float, -1.0, "simulated seconds between HDF5 "
        "outputs, > 0 (not given: the case's default)", group="run", positive=True)
declare("gsph_resolution", float, 1.0, "scale factor on the case's particle "
        "density per direction (2 = half the spacing)", group="run", positive=True)
declare("gsph_monitor_every", float, 2.0, "wall-clock seconds between progress "
        "lines (0 = every step, <0 = never)", group="run")
declare("gsph_restart", str, "", "continue from an output file of an earlier "
        "run (particles_NNNN.h5 or checkpoint.h5); options not given take the "
        "values stored in it, output goes to its directory unless "
        "-gsph_output_dir", group="run")
declare("gsph_checkpoint_every", float, 0.0, "wall-clock minutes between "
        "writes of checkpoint.h5 (0: only on SIGINT/SIGTERM)", group="run",
        nonnegative=True)
declare("gsph_probes", str, "", "points x,y;x,y;... (3D x,y,z;...) [m] where "
        "pressure and velocity are sampled over time into probes.csv (empty: none)",
        group="run")
declare("gsph_probe_every", float, 0.0, "simulated seconds between probe "
        "samples, the steps landing on them (0: every step)", group="run",
        nonnegative=True)
declare("gsph_sensors", str, "", "wall pressure sensors x,y,size;... (3D: "
        "x,y,z,size) [m]: the mean normal traction the wall model applies on a patch "
        "of that size centred at a point of a wall, into sensors.csv (empty: none)",
        group="run")
declare("gsph_sensor_every", float, 0.0, "simulated seconds between sensor "
        "samples (0: every step)", group="run", nonnegative=True)
declare("gsph_force_every", float, -1.0, "simulated seconds between rows of "
        "forces.csv, the force on each wall (0: every step; -1: with each output)",
        group="run")
declare("gsph_png", bool, True, "write a PNG of the last frame coloured by "
        "pressure", group="run")

declare("gsph_kernel", str, "cubic", "kernel: cubic spline (18), tensor-product "
        "cubic (19), Wendland C2", choices=("cubic", "cubic_tensor", "wendland2"),
        group=G)
declare("gsph_hdx", float, 1.3, "smoothing length h over particle spacing",
        group=G, positive=True, low=1.0, high=4.0,
        why="below 1 the support 2h holds too few neighbours for linear shape "
            "functions and the shift's weights; above 4 hundreds in 2D")
declare("gsph_shape", str, "mls", "shape functions: SPH (1), Shepard, linear MLS "
        "(14)-(15)", choices=("sph", "shepard", "mls"), group=G)
declare("gsph_weight", str, "rkpm", "MLS weights: rkpm = W*V (11), mls = W (12)",
        choices=("rkpm", "mls"), group=G)
declare("gsph_mls_cond_max", float, 20.0, "per-point fallback to Shepard when the "
        "1-norm condition number of the moment matrix, isotropically scaled "
        "(1 on a full lattice, 5-8 at the corners of a block), exceeds this",
        group=G, positive=True, low=1.0, why="a condition number is at least 1")
declare("gsph_mls_grad_max", float, 2.0, "per-point fallback to Shepard when "
        "the largest |grad N_j| h of the linear MLS functions exceeds this (the "
        "gradients amplify where the neighbours cluster or line up)", group=G,
        positive=True)
declare("gsph_quadrature", str, "nodal", "quadrature of the weak form: nodal "
        "(41)-(44), background cells with Gauss points (45)-(47), stress points "
        "attached to the particles (54), a dual cloud of stress points "
        "(48)-(51), nodal + stress points with Voronoi weights (52)-(53)",
        choices=("nodal", "background", "attached", "stress_points",
                 "nodal_stress"), group=G)
declare("gsph_fused", bool, True, "nodal quadrature: shape functions, "
        "stresses, forces and rates in one compiled pass over the particles "
        "(PETSc event gsph.nodal; grad N is not stored); false: three passes, "
        "timed apart as gsph.shape, gsph.forces and gsph.rates (same sums)",
        group=G)
declare("gsph_quadrature_background_order", str, "2", "Gauss points per "
        "direction in each background cell (45)", choices=("1", "2", "3"),
        group=G)
declare("gsph_quadrature_attached_points", str, "4", "attached stress points "
        "per particle (54): an m x m sub-lattice of its nodal cell (1 = the "
        "particle itself)", choices=("1", "4", "9", "16"), group=G)
declare("gsph_quadrature_attached_motion", str, "rigid", "attached points keep "
        "their offsets to the particle (rigid) or move with the interpolated "
        "velocity (48) (interpolated)", choices=("rigid", "interpolated"),
        group=G)
declare("gsph_mass", str, "lumped", "mass matrix: consistent (42) solved by "
        "KSP (prefix mass_), lumped row sum (56), physical (58)",
        choices=("consistent", "lumped", "physical"), group=G)
declare("gsph_mass_solver", str, "polynomial", "consistent mass solve: "
        "polynomial (a = p(A) M_L^-1 F with A = M_L^-1 M and p(l) = 1 + l - l^2: "
        "consistent on smooth modes, the lumped response on the roughest, at the "
        "lumped time step; M applied as N^T D N, never formed), iterated "
        "(-gsph_mass_iterations Richardson iterations preconditioned by the row "
        "sums (56), from the lumped solution; rough modes gain up to k, the time "
        "step is scaled by 1/k), converged solves: factored (N^T y = F, N a = "
        "y/(rho W) with the shape matrix; nodal quadrature only), assembled (M as "
        "an AIJ Mat, CG + ICC), auto (factored with nodal quadrature, else "
        "assembled)",
        choices=("polynomial", "iterated", "auto", "factored", "assembled"), group=G)
declare("gsph_mass_iterations", int, 2, "iterated consistent mass: the "
        "iteration count k (1 = lumped); rough modes are amplified by at most "
        "k and the acoustic and viscous time-step limits are scaled by 1/k",
        group=G, positive=True, high=100,
        why="the time step shrinks as 1/k; a converged solve is -gsph_mass_solver "
            "factored or assembled")
declare("gsph_lumped_min", float, 0.0, "lumped mass: bound the row-sum "
        "masses (56) below by this fraction of the physical masses in a = f/M_L "
        "(0: no bound)", group=G, nonnegative=True, low=0.0, high=1.0,
        why="a fraction of the physical masses")
declare("gsph_move", str, "interpolated", "particle motion: interpolated "
        "velocity (75)-(76), nodal parameters, or XSPH (84)",
        choices=("interpolated", "nodal", "xsph"), group=G)
declare("gsph_init_solve", bool, True, "initial velocity parameters from the "
        "solve (99); false: v0_j = v^0(x_j), the classic SPH identification",
        group=G)
declare("gsph_delta", float, 0.1, "delta-SPH density diffusion in the "
        "continuity equation (70): delta of Molteni & Colagrossi's term in "
        "Antuono's renormalised form (gsph/diffusion.py); 0: none", group=G,
        nonnegative=True)
declare("gsph_delta_hydrostatic", bool, True, "subtract the hydrostatic "
        "density difference from the delta-SPH term (Fourtakas et al. 2019), so "
        "that a fluid at rest does not drift", group=G)
declare("gsph_delta_ghosts", bool, False, "the ghost nodes take part in the "
        "delta-SPH sums and its density gradient (gsph/regularisation.py): next to a "
        "wall the diffusion runs over the mirrored support, not a truncated one",
        group=G)
declare("gsph_shift", float, 4.0, "particle shifting: A of the Fickian shift "
        "delta r = -A h U dt grad C (Lind et al. 2012; Sun et al. 2017), as a "
        "shifting velocity with ALE transport terms (gsph/shifting.py); 0: none",
        group=G, nonnegative=True)
declare("gsph_shift_surface", float, 0.75, "free-surface detection of the shift: "
        "a particle with div r / dim below this is at the surface; it and its "
        "neighbours keep only the shift's anti-clustering part", group=G,
        nonnegative=True, low=0.0, high=1.0,
        why="div r / dim is 1 in the bulk; above 1 every particle is at the surface")
declare("gsph_shift_close", float, 0.2, "R of the shift's tensile term "
        "1 + R (W_ij/W(dx))^4 (Sun et al. 2017) and of its anti-clustering part "
        "R ((W_ij/W(dx/2))^4 - 1) for neighbours closer than dx/2, the only part "
        "that acts near a free surface", group=G, nonnegative=True)
declare("gsph_xsph_eps", float, 0.5, "XSPH epsilon in (84)", group=G,
        nonnegative=True, low=0.0, high=1.0,
        why="the weight of the neighbours' mean velocity")

G = "fluid"
declare("gsph_gamma", float, 7.0, "Tait exponent gamma (64)", group=G, positive=True)
declare("gsph_c0", float, -1.0, "numerical sound speed c0 in m/s (<=0: the "
        "case's default, 10x its expected max speed)", group=G)
declare("gsph_viscosity", float, -1.0, "dynamic viscosity mu in kg/(m s) "
        "(<0: the case's default)", group=G)

declare("gsph_riemann", float, 0.0, "eta of a pair dissipation between the "
        "particles: the dissipative part of Zhang, Hu & Adams (2017)'s low-dissipation "
        "Riemann solver, beta = min(eta max(U_L - U_R, 0), c0), as an antisymmetric "
        "force (gsph/dissipation.py); 0: none", group=G, nonnegative=True)
declare("gsph_bulk_viscosity", float, 0.0, "alpha of a bulk viscosity "
        "zeta = alpha rho c0 h added to the stress (60), sigma += zeta div(v) I: "
        "damps acoustic noise, leaves isochoric flow untouched", group=G,
        nonnegative=True)

declare("gsph_background_pressure", float, -1.0, "background pressure p_b in Pa "
        "added to the Tait pressure (64) in the stress; it cancels in the weak "
        "form of a closed or periodic domain and keeps the pressure positive "
        "(no tensile instability); wrong at a free surface (<0: the case's, "
        "0 in every case)", group=G)

G = "walls"
declare("gsph_wall_spacing_ratio", float, 1.0 / 3.0, "wall particle spacing over "
        "fluid spacing (paper: 1/3)", group=G, positive=True, high=1.0,
        why="walls coarser than the fluid let particles through")
declare("gsph_wall_r0", float, 0.7, "Lennard-Jones cut-off r0 over h (113); "
        "paper: 0.7", group=G, positive=True)
declare("gsph_wall_strength", float, -1.0, "Lennard-Jones constant A of (113) in "
        "m^2/s^2 (force per unit fluid mass times r); <=0: 0.1 c0^2", group=G)
declare("gsph_wall_distribute", bool, True, "spread each boundary force to the "
        "neighbours i through N_i(x_j) (94); false: apply it to j alone",
        group=G)
declare("gsph_wall_friction", float, 0.0, "no-slip penalty on the tangential "
        "relative velocity of particles within r0 of a wall, force per unit mass "
        "and velocity (1/s), the tangential part of (90)-(98); 0: free slip",
        group=G, nonnegative=True)
declare("gsph_wall_nodes", str, "case", "boundary nodes behind the walls in "
        "the approximation and the reflections of the particles near a wall as "
        "extra quadrature points (the wall traction of (44) in volume form): "
        "noslip (parameters 2 v_wall - v^(mirror)), freeslip (normal component "
        "reflected), none (walls by (111)-(113) alone); case: the case's choice "
        "(poiseuille, poiseuille_3d and cavity noslip; hydrostatic, hydrostatic_3d, "
        "drop_impact, standing_wave, lobovsky and jet_impact freeslip; the others "
        "none)",
        choices=("case", "none", "noslip", "freeslip"), group=G)
declare("gsph_wall_nodes_layout", str, "ghosts", "mirror boundary nodes (noslip, "
        "freeslip): ghosts, the reflections of the particles within twice the support "
        "of a wall, moving with them; rows, the case's fixed rows behind the walls "
        "(the layout of walls sliding along themselves whose case gives no plane "
        "velocity)",
        choices=("ghosts", "rows"), group=G)
declare("gsph_wall_model", str, "case", "the Lennard-Jones walls (111)-(113): "
        "particles, the paper's rows of wall particles (-gsph_wall_spacing_ratio); "
        "planes, the same force summed over a continuum of them at that spacing, "
        "from each particle's distance to the walls' planes: no wall particles "
        "(3D box tanks; gsph/wall_planes.py); facets, that sum over the facets "
        "of a mesh in closed form (triangles of STL tanks and obstacles, "
        "segments in 2D; gsph/wall_facets.py); case: the case's choice (planes in "
        "dam_break_3d, facets in the dam breaks of gsph.case_api, particles in the "
        "others)",
        choices=("case", "particles", "planes", "facets"), group=G)
declare("gsph_wall_switch", bool, True, "apply the boundary force only while "
        "the particle approaches the wall, f1 of (112)", group=G)

G = "time"
declare("gsph_scheme", str, "pc", "time scheme of the default python TS: "
        "pc = predictor-corrector (108)-(110) with a^k ~ a^(k-1/2); leapfrog "
        "= kick-drift-kick of the implementation listing (I-X); projection = "
        "incompressible, the pressure from a Poisson solve (KSP prefix pressure_), "
        "dt free of c0 (gsph/projection_scheme.py)",
        choices=("pc", "leapfrog", "projection"), group=G)
declare("gsph_cfl", float, 0.125, "CFL constant: dt <= C h/(c0 + max|v|) "
        "(projection: C h/max|v|)", group=G, positive=True)
declare("gsph_pressure_penalty", float, 1.0, "projection: beta of the penalty "
        "on pressure parameters that differ from the values they interpolate "
        "(gsph/pressure.py, value_weights); 0: none", group=G, nonnegative=True)
declare("gsph_pressure_test", str, "corrected", "projection: the test functions "
        "of the pressure equation: corrected (gradients corrected so that a uniform "
        "translation has no weak divergence; not symmetric, GMRES), plain (the MLS "
        "functions: the symmetric K, CG; the free surface's truncation counts as a "
        "flux and slows the flow there)", choices=("corrected", "plain"), group=G)
declare("gsph_pressure_correction_max", float, 2.0, "projection: a row whose "
        "corrected test function needs |xi| h above this is a free-surface row too "
        "(its support lies mostly outside the fluid: thin layers, jets)", group=G,
        positive=True)
declare("gsph_pressure_surface", float, 0.75, "projection: a particle with "
        "div r / dim below this (the walls filled by their mirror images) is at the "
        "free surface, a Dirichlet row of the pressure equation", group=G,
        positive=True, high=1.0, why="div r / dim is 1 in the bulk")
declare("gsph_pressure_rtol", float, 1e-8, "projection: relative tolerance of "
        "the pressure KSP (-pressure_ksp_rtol overrides it)", group=G, positive=True,
        high=0.1, why="a looser solve leaves the velocity far from divergence-free")
declare("gsph_cfl_viscous", float, 0.125, "viscous limit: dt <= C rho h^2/mu",
        group=G, positive=True)
declare("gsph_cfl_force", float, 0.25, "force limit: dt <= C sqrt(h/max|a|)",
        group=G, positive=True)
declare("gsph_dt", float, -1.0, "fixed time step (<=0: adaptive from the three "
        "limits)", group=G)
declare("gsph_dt_min", float, 1e-12, "stop when the adaptive dt falls below this",
        group=G, positive=True)
declare("gsph_debug", bool, False, "check after every step that no particle "
        "was lost or duplicated (global count, ids, total mass; always checked "
        "at the end)", group=G)
declare("gsph_traceback", bool, False, "on an internal error (an exception "
        "nothing else handles) print the Python traceback before its one line",
        group=G)
declare("gsph_fault_rank", int, -1, "the failure path's test: raise an error "
        "inside the first evaluation on this rank (-1: never)", group=G)
declare("gsph_mpi_imbalance", float, 1.1, "under mpiexec: recompute the "
        "bisection from the particle counts when a rank holds more than this times "
        "the mean number of fluid particles (times the last bisection's own "
        "imbalance)", group=G, positive=True, low=1.0,
        why="the largest count is at least the mean")


#: the solver's own options, as declared above (cases and tools add theirs)
SOLVER_OPTIONS = tuple(table())
