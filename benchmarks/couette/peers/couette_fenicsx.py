#!/usr/bin/python3
"""FEniCSx (dolfinx 0.5.2) peer of granflow's planar mu(I) Couette annulus.

What a researcher would write instead of granflow for the planar Couette
benchmark of docs/physics.md 4.1:

  * the annulus R_i = 0.05 m < r < R_o = 0.1 m as a structured polar mesh of
    nr x ntheta cells, built with numpy and dolfinx.mesh.create_mesh; the
    cells are quadratic (9-node quadrilaterals or 6-node triangles) with every
    node on the exact circles, so the curved walls are approximated by
    quadratic arcs.  With --refinements N the mesh is granflow's planar mesh
    at `Global refinements = N` (nr = 4 2^N shells, ntheta = 8 2^N cells
    around, uniform in r and theta);
  * Taylor-Hood elements, P2/P1 on triangles or Q2/Q1 on quadrilaterals;
  * the steady momentum balance with the mu(I) viscosity and the convective
    term rho (grad u) u with the bulk density rho = 0.64 rho_p = 1280 kg/m^3
    (granflow keeps it too; it only changes the radial pressure, which the
    rheology does not see; --no-inertia drops it);
  * the rheology sees the constant pressure p0 = 100 Pa; the solution's
    pressure is only the incompressibility multiplier, pinned to 0 at one
    vertex (R_o, 0);
  * eta = mu(I) p0 / |gdot|_reg, |gdot|_reg = sqrt(2 D:D + eps^2),
    I = |gdot|_reg d / sqrt(p0 / rho_p), mu(I) = mu_s + dmu / (I0/I + 1),
    eps = eps_hat Omega;
  * a Stokes start (eta = mu(I(Omega)) p0 / Omega, no inertia), then
    continuation eps_hat = start, start/factor, ... down to the target, each
    stage solved by Newton with the exact (UFL-derived) Jacobian, Armijo
    backtracking on the l2 norm of the residual (halving, at most 12 times)
    and a direct LU solve (MUMPS through PETSc) per Newton step;
  * the Newton target |R| <= rtol |R_0|, with R_0 the residual of the Stokes
    start's initial guess (granflow's definition, rtol = 1e-10).

A stage that does not converge (max iterations, three line searches in a row
without decrease, a non-finite residual, a failed LU) stops the run with
status "failed" and the message; there is no retry with a smaller step.

The error is ||u_theta - u_ref||_L2 / ||u_ref||_L2 over the (discrete)
annulus, by a 5x5-point Gauss rule per quadrilateral (granflow's QGauss(5)) or
a degree-9 rule per triangle, against the numpy reference of
../numpy_reference.py (the one run_benchmark.py checks granflow's against).

Usage:
  /usr/bin/python3 couette_fenicsx.py --refinements 2 --eps-hat 1e-3 \
      [--factor 10] [--cell quadrilateral|triangle] [--csv out.csv]
"""

import argparse
import csv
import logging
import math
import os
import sys
import time

T_PROCESS = time.perf_counter()

import numpy as np  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))
from numpy_reference import (RI, RO, P0, OMEGA0, D, RHO, MU_S, DMU, I0,  # noqa: E402
                             PyReference)

from mpi4py import MPI  # noqa: E402
from petsc4py import PETSc  # noqa: E402
import ufl  # noqa: E402
import basix  # noqa: E402
import dolfinx  # noqa: E402
from dolfinx import fem, mesh as dmesh  # noqa: E402
import dolfinx.fem.petsc as fpetsc  # noqa: E402
import dolfinx.cpp.io  # noqa: E402

T_IMPORTS = time.perf_counter()
# the form compiler's C build logs every JIT compilation at INFO on the root logger
logging.disable(logging.INFO)

SOLID_FRACTION = 0.64          # Material/Solids fraction of the scene
RHO_BULK = SOLID_FRACTION * RHO

CSV_COLS = ["code", "cell", "refinements", "nr", "ntheta", "eps_hat", "eps_hat_start", "factor",
            "inertia", "n_cells", "n_dofs", "stages", "newton_total", "newton_max_per_stage",
            "stage_iterations", "backtracks_total", "wall_s", "residual_s", "jacobian_s", "lu_s",
            "import_s", "post_s",
            "l2_rel_u", "l2_rel_u_unregularised", "max_rel_u", "l2_rel_u_away_from_yield",
            "status", "message"]


class NewtonFailure(RuntimeError):
    def __init__(self, message, iterations=0):
        super().__init__(message)
        self.iterations = iterations    # Newton iterations done in the failed stage


# ----------------------------------------------------------------------------
# mesh: structured polar annulus with quadratic cells, nodes on exact circles
# ----------------------------------------------------------------------------

def annulus_mesh(nr, nt, cell):
    """nr shells x nt sectors; quadratic geometry (nodes at the exact radii and
    angles of a uniform (2 nr + 1) x (2 nt) polar grid of nodes)."""
    nR, nT = 2 * nr + 1, 2 * nt
    rr = np.linspace(RI, RO, nR)
    tt = 2 * np.pi * np.arange(nT) / nT
    R, T = np.meshgrid(rr, tt, indexing="ij")
    x = np.column_stack([(R * np.cos(T)).ravel(), (R * np.sin(T)).ravel()])

    def nid(i, j):
        return i * nT + (j % nT)

    cells = []
    for i in range(nr):
        for j in range(nt):
            a, b = 2 * i, 2 * j          # lower-left node in (r, theta) index space
            n00, n20, n22, n02 = nid(a, b), nid(a + 2, b), nid(a + 2, b + 2), nid(a, b + 2)
            n10, n21, n12, n01, n11 = (nid(a + 1, b), nid(a + 2, b + 1), nid(a + 1, b + 2),
                                       nid(a, b + 1), nid(a + 1, b + 1))
            if cell == "quadrilateral":
                # VTK biquadratic quad: corners counter-clockwise, edge mids, centre
                cells.append([n00, n20, n22, n02, n10, n21, n12, n01, n11])
            else:
                # two 6-node triangles (VTK order: corners, mids 0-1, 1-2, 2-0),
                # diagonal n00-n22 through the centre node n11
                cells.append([n00, n20, n22, n10, n21, n11])
                cells.append([n00, n22, n02, n11, n12, n01])
    cells = np.array(cells, dtype=np.int64)
    ctype = dmesh.CellType.quadrilateral if cell == "quadrilateral" else dmesh.CellType.triangle
    cells = cells[:, dolfinx.cpp.io.perm_vtk(ctype, cells.shape[1])]
    domain = ufl.Mesh(ufl.VectorElement("Lagrange", cell, 2))
    return dmesh.create_mesh(MPI.COMM_WORLD, cells, x, domain)


# ----------------------------------------------------------------------------
# solver
# ----------------------------------------------------------------------------

def mu_of_I(I):
    return MU_S + DMU / (I0 / I + 1.0)


class CouetteFenicsx:
    def __init__(self, nr, nt, cell="quadrilateral", inertia=True, quad_degree=4,
                 rtol=1e-10, max_it=30, max_backtracks=12, verbose=True):
        self.rtol, self.max_it, self.max_bt, self.verbose = rtol, max_it, max_backtracks, verbose
        self.msh = msh = annulus_mesh(nr, nt, cell)
        self.cell = cell
        P2 = ufl.VectorElement("Lagrange", msh.ufl_cell(), 2)
        P1 = ufl.FiniteElement("Lagrange", msh.ufl_cell(), 1)
        self.W = W = fem.FunctionSpace(msh, ufl.MixedElement([P2, P1]))
        self.w = fem.Function(W)
        u, p = ufl.split(self.w)
        v, q = ufl.TestFunctions(W)
        dw = ufl.TrialFunction(W)

        # boundary conditions: u = Omega (-y, x) on r = R_i, 0 on r = R_o,
        # pressure pinned at the vertex (R_o, 0)
        V0, _ = W.sub(0).collapse()
        Q0, _ = W.sub(1).collapse()
        fdim = msh.topology.dim - 1
        rmid = 0.5 * (RI + RO)
        inner = dmesh.locate_entities_boundary(
            msh, fdim, lambda x: np.hypot(x[0], x[1]) < rmid)
        outer = dmesh.locate_entities_boundary(
            msh, fdim, lambda x: np.hypot(x[0], x[1]) > rmid)
        u_in, u_out = fem.Function(V0), fem.Function(V0)
        u_in.interpolate(lambda x: np.vstack([-OMEGA0 * x[1], OMEGA0 * x[0]]))
        u_out.x.array[:] = 0.0
        p_pin = fem.Function(Q0)
        p_pin.x.array[:] = 0.0
        pin_dofs = fem.locate_dofs_geometrical(
            (W.sub(1), Q0), lambda x: np.isclose(x[0], RO) & np.isclose(x[1], 0.0))
        if len(pin_dofs[0]) != 1:
            raise RuntimeError(f"pressure pin: found {len(pin_dofs[0])} dofs at (R_o, 0)")
        self.bcs = [
            fem.dirichletbc(u_in, fem.locate_dofs_topological((W.sub(0), V0), fdim, inner), W.sub(0)),
            fem.dirichletbc(u_out, fem.locate_dofs_topological((W.sub(0), V0), fdim, outer), W.sub(0)),
            fem.dirichletbc(p_pin, pin_dofs, W.sub(1)),
        ]

        # forms
        self.eps = fem.Constant(msh, PETSc.ScalarType(OMEGA0))
        Du = ufl.sym(ufl.grad(u))
        s = ufl.sqrt(2.0 * ufl.inner(Du, Du) + self.eps ** 2)      # |gdot|_reg
        I = s * D / math.sqrt(P0 / RHO)
        eta = mu_of_I(I) * P0 / s
        self.eta_start = mu_of_I(OMEGA0 * D / math.sqrt(P0 / RHO)) * P0 / OMEGA0
        dx = ufl.dx(metadata={"quadrature_degree": quad_degree})
        rho = RHO_BULK if inertia else 0.0
        F = (2.0 * eta * ufl.inner(Du, ufl.sym(ufl.grad(v))) - p * ufl.div(v)
             - q * ufl.div(u)) * dx
        if rho > 0.0:
            F += rho * ufl.inner(ufl.grad(u) * u, v) * dx
        F_stokes = (2.0 * self.eta_start * ufl.inner(Du, ufl.sym(ufl.grad(v))) - p * ufl.div(v)
                    - q * ufl.div(u)) * dx
        self.forms = {}
        for name, form in (("stokes", F_stokes), ("mu_I", F)):
            self.forms[name] = (fem.form(form), fem.form(ufl.derivative(form, self.w, dw)))

        self.A = fpetsc.create_matrix(self.forms["mu_I"][1])
        self.b = fpetsc.create_vector(self.forms["mu_I"][0])
        self.dx_vec = self.w.vector.duplicate()
        self.ksp = PETSc.KSP().create(msh.comm)
        self.ksp.setType("preonly")
        pc = self.ksp.getPC()
        pc.setType("lu")
        pc.setFactorSolverType("mumps")
        self.ksp.setOperators(self.A)
        self.n_dofs = W.dofmap.index_map.size_global * W.dofmap.index_map_bs
        self.n_cells = msh.topology.index_map(msh.topology.dim).size_global
        self.residual_scale = None
        self.backtracks_total = 0
        self.t_residual = self.t_jacobian = self.t_lu = 0.0   # seconds, summed over the run

    # -- assembly --------------------------------------------------------------
    def residual_norm(self, F_form, state):
        """|R(state)| with the Dirichlet rows zeroed (state satisfies the BCs).
        Leaves state in self.w and R(state) in self.b."""
        t0 = time.perf_counter()
        state.copy(self.w.vector)
        self.w.vector.ghostUpdate(PETSc.InsertMode.INSERT, PETSc.ScatterMode.FORWARD)
        with self.b.localForm() as bl:
            bl.set(0.0)
        fpetsc.assemble_vector(self.b, F_form)
        self.b.ghostUpdate(PETSc.InsertMode.ADD, PETSc.ScatterMode.REVERSE)
        fpetsc.set_bc(self.b, self.bcs, x0=self.w.vector, scale=-1.0)
        self.t_residual += time.perf_counter() - t0
        return self.b.norm()

    def assemble_jacobian(self, J_form):
        t0 = time.perf_counter()
        self.A.zeroEntries()
        fpetsc.assemble_matrix(self.A, J_form, bcs=self.bcs)
        self.A.assemble()
        self.t_jacobian += time.perf_counter() - t0

    # -- one Newton stage --------------------------------------------------------
    def solve_stage(self, name, which):
        F_form, J_form = self.forms[which]
        x = self.w.vector.copy()            # the current iterate
        res = self.residual_norm(F_form, x)
        if self.residual_scale is None:
            self.residual_scale = res if res > 0 else 1.0
        target = self.rtol * self.residual_scale
        stalled, it = 0, 0
        trial = x.duplicate()
        while True:
            if not math.isfinite(res):
                raise NewtonFailure(f"Newton diverged in stage {name}: the residual is not "
                                    f"finite", it)
            if res <= target:
                x.copy(self.w.vector)
                self.w.x.scatter_forward()
                return it, res
            if it == self.max_it:
                raise NewtonFailure(f"Newton did not converge in stage {name} within {it} "
                                    f"iterations: |R| = {res:.3e}, target {target:.3e}", it)
            # self.w holds x and self.b holds R(x) (residual_norm was called last with x)
            self.assemble_jacobian(J_form)
            rhs = self.b.copy()
            rhs.scale(-1.0)
            t0 = time.perf_counter()
            self.ksp.setOperators(self.A)
            self.ksp.solve(rhs, self.dx_vec)
            self.t_lu += time.perf_counter() - t0
            reason = self.ksp.getConvergedReason()
            if reason < 0:
                raise NewtonFailure(f"LU solve failed in stage {name} (KSP reason {reason})", it)
            # Armijo backtracking on |R|
            alpha, bt = 1.0, 0
            while True:
                x.copy(trial)
                trial.axpy(alpha, self.dx_vec)
                trial_res = self.residual_norm(F_form, trial)
                if trial_res <= (1.0 - 1e-4 * alpha) * res or bt == self.max_bt:
                    break
                alpha *= 0.5
                bt += 1
            self.backtracks_total += bt
            decreased = trial_res <= (1.0 - 1e-4 * alpha) * res
            stalled = 0 if decreased else stalled + 1
            # accept the trial (self.w now holds it and self.b its residual)
            trial.copy(x)
            it += 1
            if self.verbose:
                print(f"    Newton {it:2d}  |R| = {trial_res:.3e}  step {alpha:g}", flush=True)
            if stalled == 3:
                raise NewtonFailure(f"Newton stalled in stage {name}: the line search found no "
                                    f"decrease of |R| = {res:.3e} three times in a row "
                                    f"(target {target:.3e})", it)
            res = trial_res

    # -- continuation ----------------------------------------------------------
    def run(self, eps_hat, eps_hat_start=1.0, factor=10.0):
        self.stages = []
        # initial guess: zero with the boundary values
        self.w.x.array[:] = 0.0
        fem.set_bc(self.w.vector, self.bcs)
        self.w.x.scatter_forward()

        plan = [("stokes start", None)]
        e = max(eps_hat, eps_hat_start)
        plan.append((f"eps_hat {e:g}", e))
        while e > eps_hat * (1 + 1e-9):
            e = max(eps_hat, e / factor)
            plan.append((f"eps_hat {e:g}", e))
        for name, e in plan:
            t0 = time.perf_counter()
            if e is not None:
                self.eps.value = e * OMEGA0
            if self.verbose:
                print(f"  stage {len(self.stages)} ({name})", flush=True)
            rec = {"name": name, "eps_hat": e, "iterations": None}
            self.stages.append(rec)
            try:
                its, res = self.solve_stage(name, "stokes" if e is None else "mu_I")
            except NewtonFailure as exc:
                rec["failed_after"] = exc.iterations
                raise
            rec.update(iterations=its, residual=res, wall_s=time.perf_counter() - t0)
            if self.verbose:
                print(f"  stage {name}: {its} Newton iterations, |R| = {res:.3e}, "
                      f"{rec['wall_s']:.2f} s", flush=True)

    # -- error against the numpy reference ---------------------------------------
    def errors(self, eps_hat):
        msh = self.msh
        if self.cell == "quadrilateral":
            X, wq = basix.make_quadrature(basix.CellType.quadrilateral, 9)  # 5 x 5 Gauss
        else:
            X, wq = basix.make_quadrature(basix.CellType.triangle, 9)
        u = self.w.sub(0)
        xs = ufl.SpatialCoordinate(msh)
        ut = (-u[0] * xs[1] + u[1] * xs[0]) / ufl.sqrt(xs[0] ** 2 + xs[1] ** 2)
        ncell = msh.topology.index_map(msh.topology.dim).size_local
        cells = np.arange(ncell, dtype=np.int32)
        uh = fem.Expression(ut, X).eval(cells).reshape(ncell, -1)
        xq = fem.Expression(xs, X).eval(cells).reshape(ncell, len(wq), 2)
        detJ = fem.Expression(abs(ufl.JacobianDeterminant(msh)), X).eval(cells).reshape(ncell, -1)
        r = np.hypot(xq[..., 0], xq[..., 1])
        W = detJ * wq[None, :]
        out = {}
        # the reference tabulated on 40001 radii and interpolated linearly: at most
        # 5e-8 of the wall speed from its direct evaluation (checked at 3e5 radii
        # for eps_hat = 0, 1e-4, 1e-3, 1e-2)
        refs = {"reg": PyReference(OMEGA0, P0, eps_hat * OMEGA0),
                "unreg": PyReference(OMEGA0, P0, 0.0)}
        for tag, ref in refs.items():
            rg = np.linspace(RI, RO, 40001)
            ug, _ = ref.profile(rg)
            ur = np.interp(np.clip(r, RI, RO), rg, ug)
            err2 = W * (uh - ur) ** 2
            out[tag] = math.sqrt(err2.sum() / (W * ur ** 2).sum())
            if tag == "reg":
                out["max"] = float(np.max(np.abs(uh - ur))) / (OMEGA0 * RI)
                ry = refs["unreg"].yield_radius()      # eps = 0 yield radius, 0.0642 m
                away = np.abs(r - ry) > 0.1 * (RO - RI)
                out["away"] = math.sqrt(err2[away].sum() / (W * ur ** 2)[away].sum())
        return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--refinements", type=int, default=2,
                    help="granflow's planar 'Global refinements': nr = 4 2^N, ntheta = 8 2^N")
    ap.add_argument("--nr", type=int, help="radial cells (overrides --refinements)")
    ap.add_argument("--ntheta", type=int, help="cells around (overrides --refinements)")
    ap.add_argument("--cell", choices=["quadrilateral", "triangle"], default="quadrilateral")
    ap.add_argument("--eps-hat", type=float, default=1e-3)
    ap.add_argument("--eps-hat-start", type=float, default=1.0)
    ap.add_argument("--factor", type=float, default=10.0, help="eps_hat divided by this per stage")
    ap.add_argument("--rtol", type=float, default=1e-10)
    ap.add_argument("--max-it", type=int, default=30, help="Newton iterations per stage")
    ap.add_argument("--no-inertia", action="store_true")
    ap.add_argument("--quiet", action="store_true", help="no per-iteration lines")
    ap.add_argument("--csv", help="write the one-line summary (with header) here")
    a = ap.parse_args(argv)
    nr = a.nr or 4 * 2 ** a.refinements
    nt = a.ntheta or 8 * 2 ** a.refinements
    row = {"code": "fenicsx", "cell": a.cell, "refinements": a.refinements if not (a.nr or a.ntheta) else "",
           "nr": nr, "ntheta": nt, "eps_hat": a.eps_hat, "eps_hat_start": a.eps_hat_start,
           "factor": a.factor, "inertia": not a.no_inertia,
           "import_s": f"{T_IMPORTS - T_PROCESS:.3f}"}
    print(f"dolfinx {dolfinx.__version__}, PETSc {'.'.join(map(str, PETSc.Sys.getVersion()))}; "
          f"{a.cell} mesh {nr} x {nt}, eps_hat {a.eps_hat:g} (start {a.eps_hat_start:g}, "
          f"factor {a.factor:g})", flush=True)
    t0 = time.perf_counter()
    solver = None
    try:
        solver = CouetteFenicsx(nr, nt, a.cell, inertia=not a.no_inertia, rtol=a.rtol,
                                max_it=a.max_it, verbose=not a.quiet)
        row.update(n_cells=solver.n_cells, n_dofs=solver.n_dofs)
        print(f"mesh: {solver.n_cells} cells, {solver.n_dofs} dofs; setup (mesh, spaces, "
              f"forms/JIT) {time.perf_counter() - t0:.2f} s", flush=True)
        solver.run(a.eps_hat, a.eps_hat_start, a.factor)
        row["wall_s"] = f"{time.perf_counter() - t0:.3f}"
        row["status"], row["message"] = "ok", ""
    except (NewtonFailure, RuntimeError) as exc:
        row["wall_s"] = f"{time.perf_counter() - t0:.3f}"
        row["status"], row["message"] = "failed", str(exc)
        print(f"FAILED: {exc}", flush=True)
    if solver is not None:
        st = solver.stages if hasattr(solver, "stages") else []
        done = [s["iterations"] if s["iterations"] is not None else s.get("failed_after", 0)
                for s in st]
        row.update(stages=len(st), newton_total=sum(done),
                   newton_max_per_stage=max([s["iterations"] for s in st[1:]
                                             if s["iterations"] is not None] or [0]),
                   stage_iterations=";".join(
                       f"{s['name']}:" + (str(s["iterations"]) if s["iterations"] is not None else
                                          f"FAILED after {s.get('failed_after', '?')}")
                       for s in st),
                   backtracks_total=solver.backtracks_total,
                   residual_s=f"{solver.t_residual:.3f}", jacobian_s=f"{solver.t_jacobian:.3f}",
                   lu_s=f"{solver.t_lu:.3f}")
        print("per-stage Newton iterations: " + row["stage_iterations"], flush=True)
        if row["status"] == "ok":
            t1 = time.perf_counter()
            err = solver.errors(a.eps_hat)
            row.update(l2_rel_u=f"{err['reg']:.6e}", l2_rel_u_unregularised=f"{err['unreg']:.6e}",
                       max_rel_u=f"{err['max']:.6e}", l2_rel_u_away_from_yield=f"{err['away']:.6e}",
                       post_s=f"{time.perf_counter() - t1:.3f}")
            print(f"relative L2 error of u_theta {err['reg']:.4e} (vs eps = 0: {err['unreg']:.4e}), "
                  f"max {err['max']:.3e} of the wall speed; away from the yield radius "
                  f"{err['away']:.4e}", flush=True)
            print(f"Newton: {row['newton_total']} iterations in {row['stages']} stages (at most "
                  f"{row['newton_max_per_stage']} per stage), {row['wall_s']} s", flush=True)
    if a.csv:
        with open(a.csv, "w", newline="") as f:
            wr = csv.DictWriter(f, fieldnames=CSV_COLS, extrasaction="ignore")
            wr.writeheader()
            wr.writerow(row)
    return 0 if row["status"] == "ok" else 1


if __name__ == "__main__":
    sys.exit(main())
