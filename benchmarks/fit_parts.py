"""Per-part CPU times of the geometry of a warm furrow step, the numpy path against the compiled
kernels (cortex.fit_kernels), in one process: thread-CPU medians, so that the load of other jobs
weighs less than in wall times.

Usage: python benchmarks/fit_parts.py [--n-nodes 2562] [--degree 2] [--rings 1] [--repeats 40]

The state is the furrow scene's after 6 explicit-Euler steps (cortex.bench._furrow_model/_step).
"""

from __future__ import annotations

import argparse
import copy
import os
import statistics
import sys
import time

import numpy as np

# Geometry's cached properties of the force balance that the fit kernels compute (besides the chart
# derivatives ∂g, ∂g⁻¹, ∂C, C^ab, ∂C^ab)
CALCULUS = ("christoffel", "log_area_gradient", "mean_curvature_gradient", "tangent_projectors", "tangent_basis")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n-nodes", type=int, default=2562)
    parser.add_argument("--degree", type=int, default=2)
    parser.add_argument("--rings", type=int, default=1)
    parser.add_argument("--repeats", type=int, default=40)
    args = parser.parse_args(argv)
    from threadpoolctl import threadpool_limits

    from cortex import fit as F
    from cortex import fit_kernels as FK
    from cortex.bench import _furrow_model, _step

    deg, rings, reps = args.degree, args.rings, args.repeats
    kernel = FK._module()
    if kernel is None:
        print("the compiled kernels are off (numba missing or CORTEX_NUMBA=0): nothing to compare")
        return 1

    def numpy_path(f):
        def g(*a):
            FK._STATE["kernel"] = None
            try:
                return f(*a)
            finally:
                FK._STATE["kernel"] = kernel
        return g

    def cpu(f, fresh=None):
        ts = []
        for _ in range(reps + 1):
            arg = () if fresh is None else (fresh(),)
            t0 = time.thread_time()
            f(*arg)
            ts.append(time.thread_time() - t0)
        return 1e3 * statistics.median(ts[1:])

    with threadpool_limits(limits=1):
        model, dt = _furrow_model(args.n_nodes)
        reuse: dict = {}
        state = model.initial_state()
        for _ in range(6):
            state, _, _ = _step(model, state, dt, reuse)
        m0 = state.mesh
        F.Geometry(m0, degree=deg, rings=rings)
        m = m0.moved(m0.points)
        m.vertex_normals, m.face_normals
        stencil, mask = m.topology_cache[("fit_stencil", rings)]
        ref = F.reference_directions(m, 0)
        scale = np.where(mask, np.linalg.norm(m.points[stencil] - m.points[:, None, :], axis=2), 0.0).max(axis=1)
        ff = F.local_frames(m.vertex_normals, ref)
        local1 = np.ascontiguousarray(np.matmul(m.points[stencil] - m.points[:, None, :], np.swapaxes(ff, 1, 2)))
        sl = numpy_path(F._fitted_slope)(m.points, stencil, mask, ff, scale, deg)
        nf = F.local_frames(F.chart_normals(ff, sl), ref)
        local2 = np.ascontiguousarray(np.matmul(m.points[stencil] - m.points[:, None, :], np.swapaxes(nf, 1, 2)))
        basis, basis_t, alpha = F._normal_matrices(local2[..., :2], mask, scale, deg)
        fs = F.fit_surface(m, degree=deg, rings=rings)
        geo = F.Geometry(m, degree=deg, rings=rings)
        rows = {}

        def fresh():
            return m0.moved(m0.points)

        def geometry(mesh):
            F.Geometry(mesh, degree=deg, rings=rings)

        rows["Geometry (a step's new mesh)"] = (cpu(numpy_path(geometry), fresh), cpu(geometry, fresh))
        rows["  vertex normals (mesh.py)"] = (cpu(lambda mesh: mesh.vertex_normals, fresh), None)
        rows["  check_not_folded"] = (cpu(numpy_path(lambda: F.check_not_folded(m))), cpu(lambda: F.check_not_folded(m)))
        rows["  fit_surface"] = (cpu(numpy_path(lambda: F.fit_surface(m, degree=deg, rings=rings))),
                                 cpu(lambda: F.fit_surface(m, degree=deg, rings=rings)))
        rows["    distance/scale lines"] = (cpu(lambda: np.where(mask, np.linalg.norm(
            m.points[stencil] - m.points[:, None, :], axis=2), 0.0).max(axis=1)), None)
        rows["    local_frames (first)"] = (cpu(lambda: F.local_frames(m.vertex_normals, ref)), None)
        rows["    first pass (_fitted_slope; numba: slopes)"] = (
            cpu(numpy_path(lambda: F._fitted_slope(m.points, stencil, mask, ff, scale, deg))),
            cpu(lambda: FK.slopes(local1, mask, scale, deg)))
        rows["    chart normals + second frames"] = (cpu(lambda: F.local_frames(F.chart_normals(ff, sl), ref)), None)
        rows["    second pass (_fit_in_frame)"] = (cpu(numpy_path(lambda: F._fit_in_frame(
            m.points, stencil, mask, nf, scale, deg, rings=rings))), None)
        rows["      fit_weights"] = (cpu(numpy_path(lambda: F.fit_weights(local2[..., :2], mask, scale, deg, True))),
                                     cpu(lambda: FK.fit_weights(local2, mask, scale, deg, True, None)))
        rows["        _normal_matrices"] = (cpu(lambda: F._normal_matrices(local2[..., :2], mask, scale, deg)), None)
        rows["        _equilibrated_condition"] = (cpu(lambda: F._equilibrated_condition(alpha)), None)
        rows["        _solve_weights"] = (cpu(lambda: F._solve_weights(basis, basis_t, alpha, scale, True,
                                                                      np.arange(m.n_nodes))), None)
        if deg == 2:
            rows["      fit_weights without the conditions"] = (
                None, cpu(lambda: FK.fit_weights(local2, mask, scale, deg, False, None)))
        rows["  chart quantities (after the fit)"] = (cpu(lambda: F._chart_geometry(fs.frame, fs.shape)),
                                                      cpu(lambda: FK.chart_geometry(fs.frame, fs.shape)))

        def calculus(use_kernel):
            def run():
                g = copy.copy(geo)
                for name in CALCULUS + ("_tangent_frames",):
                    g.__dict__.pop(name, None)
                for name in CALCULUS:
                    getattr(g, name)
            return run if use_kernel else numpy_path(run)

        rows["Γ, Γ^b_ba, ∇H, P, tangent basis (cached properties)"] = (cpu(calculus(False)), cpu(calculus(True)))
    print(f"n={args.n_nodes} degree={deg} rings={rings}: CPU ms (thread_time medians of {reps}), "
          f"load {'/'.join(f'{x:.1f}' for x in os.getloadavg())}")
    print(f"  {'part':50s} {'numpy':>8s} {'numba':>8s}")
    for key, (a, b) in rows.items():
        print(f"  {key:50s} " + " ".join(f"{v:8.2f}" if v is not None else "       -" for v in (a, b)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
