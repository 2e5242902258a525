"""Furrow accuracy and cost of the time integrators (issue 7): one run per (mesh, integrator, Δt).

    PYTHONPATH=$PWD python benchmarks/implicit_furrow.py 642 bdf2 0.02777777777777778 [--plain-volume]

Prints one JSON line: status, furrow radius at t_end (default 0.5), the largest and the final
relative volume drift, CPU and wall seconds per step.  ζ = 1 + 9 exp(−10(θ − π/2)²) (scene
furrow), η_s = η_b = 1, η_cb = 1e-6, icosphere.  ``--plain-volume``: time.volume_correction false.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

import cortex


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("n_nodes", type=int)
    ap.add_argument("integrator")
    ap.add_argument("dt", type=float)
    ap.add_argument("--t-end", type=float, default=0.5)
    ap.add_argument("--plain-volume", action="store_true")
    args = ap.parse_args(argv)
    c0, w0 = time.process_time(), time.perf_counter()
    ds = cortex.simulate({"scene": "furrow", "mesh": {"n_nodes": args.n_nodes},
                          "time": {"dt": args.dt, "t_end": args.t_end, "furrow_stop": 0.0, "save_every": 10**6,
                                   "integrator": args.integrator, "volume_correction": not args.plain_volume}})
    steps = max(1, int(ds.attrs["n_steps"]) - 1)
    drift = np.asarray(ds["volume_drift"])
    print(json.dumps(dict(
        n_nodes=args.n_nodes, integrator=args.integrator, dt=args.dt, volume_correction=not args.plain_volume,
        status=str(ds.attrs["status"]), t=float(ds["time"][-1]), furrow_radius=float(ds["furrow_radius"][-1]),
        max_volume_drift=float(np.abs(drift).max()), final_volume_drift=float(drift[-1]),
        cpu_per_step=(time.process_time() - c0) / steps, wall_per_step=(time.perf_counter() - w0) / steps,
        max_grid_mode=float(np.max(ds["grid_mode"])))))


if __name__ == "__main__":
    main()
