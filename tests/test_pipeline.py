"""The parameter-study pipeline without running it: cortex.summary on trajectories with known
answers, the figures, the DAG of every config (snakemake -n) and the config refusals."""

from __future__ import annotations

import itertools
import math
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
import yaml

from cortex import summary
from cortex.io import load_dataset, save_dataset

REPO = Path(__file__).resolve().parents[1]


SNAKEFILE = REPO / "Snakefile"
PNG = b"\x89PNG\r\n\x1a\n"


def trajectory(model="3d", n=162, eta_b=1.0, eta_s=1.0, zeta_hat=9.0, dt=0.01, t_end=1.0, rate=0.8,
               drift=1e-3, status="completed", reason="t_end", wall=2.5, eta_cb=1e-6, n_frames=3):
    """A trajectory Dataset in the layout of cortex.simulate with R_f(t) = 1 - rate t and
    V(t) = V0 (1 + drift t): every summary quantity is known exactly."""
    import xarray as xr

    time = np.arange(int(round(t_end / dt)) + 1) * dt
    config = dict(scene="furrow", model=model,
                  mesh={"n_nodes": n if model == "3d" else 642, "n_intervals": n if model != "3d" else 200},
                  physics={"eta_s": eta_s, "eta_b": eta_b, "eta_cb": eta_cb},
                  active={"zeta_hat": zeta_hat, "axis": [0.0, 0.0, 1.0]},
                  time={"dt": dt, "integrator": "explicit-euler", "t_end": t_end})
    data = {
        "furrow_radius": ("time", 1.0 - rate * time, {"units": "1", "long_name": "furrow radius in units of R"}),
        "volume": ("time", 4.0 * (1.0 + drift * time), {"units": "1", "long_name": "volume in units of R^3"}),
        "step_wall_time": ("time", np.full(time.size, wall / time.size), {"units": "s", "long_name": "wall time"}),
    }
    frame_time = np.linspace(0.0, time[-1], n_frames)
    if model == "3d":
        rng = np.random.default_rng(0)
        x = rng.normal(size=(n, 3))
        x /= np.linalg.norm(x, axis=1, keepdims=True)
        data["position"] = (("frame", "node", "xyz"), np.repeat(x[None], n_frames, axis=0))
    else:
        s = np.linspace(0.0, math.pi, 21)
        data["x"] = (("frame", "s_index"), np.repeat(np.sin(s)[None], n_frames, axis=0))
        data["z"] = (("frame", "s_index"), np.repeat(-np.cos(s)[None], n_frames, axis=0))
    return xr.Dataset(data, coords={"time": time, "frame_time": ("frame", frame_time)},
                      attrs=dict(config=yaml.safe_dump(config), status=status, status_reason=reason,
                                 status_time=float(time[-1]), wall_time=wall))


def test_run_summary_exact_values():
    ds = trajectory(rate=0.8, dt=0.01, t_end=1.0, drift=1e-3, eta_b=1.0, eta_s=2.0, wall=3.25)
    row = summary.run_summary(ds, "a.nc", "furrow")
    assert (row["model"], row["n_nodes"], row["n_intervals"], row["integrator"]) == ("3d", 162, 0, "explicit-euler")
    assert row["eta_b_ratio"] == 0.5 and row["zeta_hat"] == 9.0 and row["dt"] == 0.01 and row["eta_cb"] == 1e-6
    assert row["time_to_half"] == pytest.approx(0.625, abs=1e-12)  # 1 - 0.8 t = 0.5, between two steps
    assert row["final_furrow_radius"] == pytest.approx(0.2, abs=1e-12)
    assert row["min_furrow_radius"] == pytest.approx(0.2, abs=1e-12)
    assert row["volume_drift"] == pytest.approx(1e-3, rel=1e-9)
    assert row["max_volume_drift"] == pytest.approx(1e-3, rel=1e-9)
    assert row["final_time"] == pytest.approx(1.0) and row["n_steps"] == 100 and row["wall_time"] == 3.25
    assert (row["status"], row["status_reason"], row["path"], row["study"]) == ("completed", "t_end", "a.nc", "furrow")
    one_d = summary.run_summary(trajectory(model="axisymmetric", n=100))
    assert (one_d["n_nodes"], one_d["n_intervals"]) == (0, 100)


def test_time_to_radius_and_radius_at():
    assert math.isnan(summary.time_to_radius([0, 1, 2], [1.0, 0.9, 0.8]))
    assert summary.time_to_radius([0, 1], [0.4, 0.3]) == 0.0
    ds = trajectory(rate=0.5, t_end=0.6)
    assert summary.furrow_radius_at(ds, 0.333) == pytest.approx(1 - 0.5 * 0.333, abs=1e-12)
    assert math.isnan(summary.furrow_radius_at(ds, 0.7))  # the run ended before


def test_run_parameters_needs_config():
    import xarray as xr

    with pytest.raises(ValueError, match="config"):
        summary.run_parameters(xr.Dataset())


def test_pareto_front_matches_a_sort_based_front():
    rng = np.random.default_rng(3)
    cost, error = rng.random(60), rng.random(60)
    cost[5], error[7] = np.nan, np.inf
    order = np.argsort(cost)  # independent: after sorting by cost, the front lowers the best error
    expected, best = np.zeros(60, bool), np.inf
    for i in order:
        if np.isfinite(cost[i]) and np.isfinite(error[i]) and error[i] < best:
            expected[i], best = True, error[i]
    np.testing.assert_array_equal(summary.pareto_front(cost, error), expected)
    assert summary.pareto_front([1.0, 1.0], [0.5, 0.5]).tolist() == [True, True]  # ties: neither beats


def test_accuracy_table(tmp_path):
    ref = save_dataset(trajectory(rate=1.0, dt=0.005, t_end=0.5, wall=10.0), tmp_path / "ref.nc")
    good = save_dataset(trajectory(rate=1.1, dt=0.01, t_end=0.5, wall=1.0), tmp_path / "good.nc")
    slow = save_dataset(trajectory(rate=1.2, dt=0.01, t_end=0.5, wall=5.0), tmp_path / "slow.nc")
    short = save_dataset(trajectory(rate=1.0, dt=0.01, t_end=0.3, wall=0.1, status="unstable",
                                    reason="grid_mode"), tmp_path / "short.nc")
    table = summary.accuracy_table([good, slow, short], ref, 0.4)
    assert table["reference_radius"].iloc[0] == pytest.approx(0.6)
    np.testing.assert_allclose(table["error"].iloc[:2], [0.04 / 0.6, 0.08 / 0.6], rtol=1e-9)
    assert math.isnan(table["error"].iloc[2])
    assert table["pareto"].tolist() == [True, False, False]
    with pytest.raises(ValueError, match="reference"):
        summary.accuracy_table([good], short, 0.4)


def test_summary_and_export_round_trip(tmp_path):
    a = save_dataset(trajectory(dt=0.01, t_end=0.5), tmp_path / "a.nc")
    b = save_dataset(trajectory(model="axisymmetric", n=100, dt=0.02, t_end=0.3, eta_b=2.0), tmp_path / "b.nc")
    c = save_dataset(trajectory(dt=0.05, t_end=0.2, status="unstable", reason="grid_mode"), tmp_path / "c.nc")
    table = summary.study_table({"furrow": [a, b], "stability": [c, a]})  # `a` listed twice: once
    assert table["study"].tolist() == ["furrow", "furrow", "stability"]
    summary.write_summary(table, tmp_path / "s.csv", tmp_path / "s.nc")
    assert len((tmp_path / "s.csv").read_text().strip().splitlines()) == 4
    back = load_dataset(tmp_path / "s.nc")
    assert back["final_furrow_radius"].attrs["units"] == "1" and back.sizes["run"] == 3
    ds = load_dataset(save_dataset(summary.export_dataset(table), tmp_path / "export.nc"))
    assert ds.sizes == {"run": 3, "step": 51}
    assert ds["model"].values.tolist() == ["3d", "axisymmetric", "3d"]
    assert ds["eta_b_ratio"].values.tolist() == [1.0, 2.0, 1.0]
    assert ds["dt"].values.tolist() == [0.01, 0.02, 0.05]
    assert set(summary.SWEPT) <= set(ds.coords)
    assert ds["n_times"].values.tolist() == [51, 16, 5]
    np.testing.assert_allclose(ds["time"].values[1, :16], np.arange(16) * 0.02)
    assert np.isnan(ds["time"].values[1, 16:]).all() and np.isnan(ds["furrow_radius"].values[2, 5:]).all()
    np.testing.assert_allclose(ds["furrow_radius"].values[0], 1 - 0.8 * np.arange(51) * 0.01)
    assert ds["status"].values.tolist() == ["completed", "completed", "unstable"]
    assert ds["path"].values.tolist() == [str(a), str(b), str(c)]
    assert "own time grid" in ds.attrs["data_dictionary"] and ds.attrs["Conventions"] == "CF-1.11"
    assert ds["furrow_radius"].attrs["units"] == "1" and ds["time"].attrs["long_name"].startswith("time")
    with pytest.raises(ValueError, match="no run paths"):
        summary.study_table({"furrow": []})


def test_trajectory_figures(tmp_path):
    from cortex import plotting

    runs = [trajectory(eta_b=q, zeta_hat=zh, model=m, n=162 if m == "3d" else 100, rate=0.1 * zh * q,
                       wall=1.0 + zh)
            for q in (0.5, 1.0) for zh in (3.0, 9.0) for m in ("3d", "axisymmetric")]
    runs.append(trajectory(dt=0.05, t_end=0.2, status="unstable", reason="grid_mode"))
    out = [plotting.plot_furrow_radius(runs, tmp_path / "radius.png"),
           plotting.plot_meridians(runs[2:4], [0.0, 0.5, 2.0], tmp_path / "meridians.png")]
    paths = [save_dataset(ds, tmp_path / f"r{i}.nc") for i, ds in enumerate(runs)]
    acc = summary.accuracy_table(paths[1:], paths[0], 0.1)
    assert np.count_nonzero(acc["error"] > 0) >= 4
    out.append(plotting.plot_accuracy_speed(None, acc, tmp_path / "acc.png", time=0.1))
    for path in out:
        assert Path(path).read_bytes()[:8] == PNG and Path(path).stat().st_size > 5000


# --------------------------------------------------------------------------- Snakemake


def snakemake(workdir, *args, timeout=300):
    exe = shutil.which("snakemake")
    if exe is None:
        pytest.skip("the `snakemake` executable is not on PATH (pip install -e . installs it)")
    cmd = [exe, "--cores", "2", "--snakefile", str(SNAKEFILE), "--directory", str(workdir), *args]
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    return res, res.stdout + res.stderr


def job_counts(text):
    """rule -> count from the job-stats table of `snakemake -n`."""
    table = text[text.index("Job stats:"):]
    return {m.group(1): int(m.group(2)) for m in re.finditer(r"^(\w+)\s+(\d+)$", table, re.M)}


def validation_cases(grid):
    return (len(grid["sizes"]) * len(grid["methods"]) * len(grid["modes"]) * len(grid["eta_b_ratios"])
            * len(grid["fits"]) * len(grid.get("reference_neighbours", [0])))


@pytest.mark.parametrize("configfile", [None, "config/paper.yaml", ".test/config.yaml"])
def test_dry_run_builds_the_dag(tmp_path, configfile):
    args = ["-n"] + (["--configfile", str(REPO / configfile)] if configfile else [])
    res, text = snakemake(tmp_path, *args)
    assert res.returncode == 0, text[-3000:]
    counts = job_counts(text)
    config = yaml.safe_load((REPO / "config/config.yaml").read_text())
    if configfile:
        config.update(yaml.safe_load((REPO / configfile).read_text()))
    # the grids share the cases they repeat (one file per parameter set)
    cases = set()
    for name in ("validation", "reference_neighbour", "viscosity_ratio"):
        g = config[name]
        cases |= set(itertools.product(g["sizes"], g["methods"], g["modes"], g["eta_b_ratios"],
                                       [(f["degree"], f["rings"]) for f in g["fits"]],
                                       g.get("reference_neighbours", [0]), [g.get("seed", 1)], [g.get("eta_cb", 0.0)]))
    assert counts["validate_sphere"] == len(cases)
    furrow = sum(len(g["resolution"]) * len(g.get("eta_b_ratio", [1])) * len(g.get("zeta_hat", [1]))
                 * len(g["dt"]) * len(g.get("integrator", [1])) for g in config["furrow"]["grid"])
    assert counts["simulate"] >= furrow
    cells = sum(len(g["resolution"]) * len(g.get("eta_cb", [1])) * len(g["dt"]) * len(g.get("integrator", [1]))
                for g in config["stability"]["grid"])
    assert counts["stability_cell"] == cells  # one bisection job per (N, eta_cb, integrator)
    depth = config["depth"]
    fits = depth.get("fits") or yaml.safe_load((REPO / "config/config.yaml").read_text())["depth"]["fits"]
    runs = sum(len(g["resolution"]) * len(g["dt"]) * len(g["integrator"]) for g in depth["grid"])
    assert counts["depth_run"] == runs * len(fits) * len(depth["regularisations"])  # one run per fit x regularisation
    for rule in ("aggregate_validation", "accuracy_table", "stability_table", "export", "plot_convergence",
                 "plot_accuracy_speed", "plot_furrow_radius", "plot_stability_map", "aggregate_viscosity_ratio",
                 "plot_viscosity_ratio", "all"):
        assert counts[rule] == 1, rule
    assert not (tmp_path / "results").exists()


@pytest.mark.parametrize("bad, key", [
    ("bogus: 1\n", "(top level): Additional properties are not allowed ('bogus' was unexpected)"),
    ("figures: {dpi: 100, colour: red}\n", "figures: Additional properties are not allowed ('colour'"),
    ("run: {physics: {eta_bx: 1.0}}\n", "run.physics: Additional properties are not allowed ('eta_bx'"),
    ("validation: {seed: abc}\n", "validation.seed: 'abc' is not of type 'integer'"),
    ("furrow: {grid: [{model: 3d, resolution: [162], dt: [-1.0e-3]}]}\n",
     "furrow.grid.0.dt.0: -0.001 is less than or equal to the minimum of 0"),
    ("run: {time: {integrator: magic}}\n", "run.time.integrator: 'magic' is not one of"),
    ("depth: {regularisations: [none, umbrela-flips]}\n", "depth.regularisations: 'umbrela-flips' is not a regularisation"),
    ("depth: {regularisations: [none-flips]}\n", "depth.regularisations: 'none-flips': flips, remeshing and a tangential flow need a method"),
])
def test_bad_config_stops_at_start_naming_the_key(tmp_path, bad, key):
    config = tmp_path / "bad.yaml"
    config.write_text(bad)
    res, text = snakemake(tmp_path, "-n", "--configfile", str(config), timeout=120)
    assert res.returncode != 0
    assert "Error validating config file: " + key in text, text[-2000:]
    assert not (tmp_path / "results").exists()


def test_slurm_profile_dry_run(tmp_path):
    pytest.importorskip("snakemake_executor_plugin_slurm", reason='the slurm extra: pip install -e ".[slurm]"')
    res, text = snakemake(tmp_path, "-n", "--profile", str(REPO / "workflow/profiles/slurm"),
                          "--configfile", str(REPO / ".test/config.yaml"))
    assert res.returncode == 0, text[-3000:]
    assert job_counts(text)["simulate"] > 0


def test_renders_headless(tmp_path):
    """pyvista off screen (EGL / OSMesa without a display): a PNG grid and a GIF of every frame."""
    import imageio.v3 as iio
    import xarray as xr

    from cortex import icosphere
    from cortex.render import animate, render_shapes

    mesh = icosphere(162)
    x = mesh.points
    frames = np.stack([x * (1 + 0.1 * k * x[:, 2:3] ** 2) for k in range(3)])
    ds = xr.Dataset({"position": (("frame", "node", "xyz"), frames),
                     "zeta": (("frame", "node"), np.repeat((1 + 9 * np.exp(-10 * x[:, 2] ** 2))[None], 3, 0)),
                     "normal_velocity": (("frame", "node"), np.repeat(x[:, 2][None] ** 2 - 0.3, 3, 0)),
                     "face_nodes": (("face", "three"), mesh.faces)},
                    coords={"frame_time": ("frame", [0.0, 0.1, 0.2])})
    png = render_shapes(ds, [0.0, 0.2, 5.0], tmp_path / "shapes.png", window=(200, 200))
    image = iio.imread(png)
    assert image.shape[:2] == (400, 400)  # 2 fields x 2 frames (t = 5 is after the run)
    assert image[..., :3].std() > 10  # not a blank picture
    gif = animate(ds, tmp_path / "furrow.gif", fps=5, window=(160, 160))
    assert iio.imread(gif, index=None).shape[0] == 3
    with pytest.raises(ValueError, match="field"):
        animate(ds, tmp_path / "x.gif", field="pressure")


def _objects(node, path="config"):
    """Every object schema (path, node) under `node` (properties and items; not $defs)."""
    if isinstance(node, dict):
        if node.get("type") == "object" or "properties" in node:
            yield path, node
        for key, value in node.items():
            if key == "properties":
                for name, sub in value.items():
                    yield from _objects(sub, f"{path}.{name}")
            elif key == "items":
                yield from _objects(value, f"{path}[]")
    elif isinstance(node, list):
        for sub in node:
            yield from _objects(sub, path)


def test_schema_closed_and_defaults_written_in_the_config():
    schema = yaml.safe_load((REPO / "config/schema.yaml").read_text())
    for path, node in _objects(schema):
        assert node.get("additionalProperties") is False, f"{path} is not closed"
    for name, sub in schema["$defs"].items():
        for path, node in _objects(sub, f"$defs.{name}"):
            assert node.get("additionalProperties") is False or "$ref" in node, f"{path} is not closed"
    config = yaml.safe_load((REPO / "config/config.yaml").read_text())
    assert set(config) == set(schema["properties"]) == set(schema["required"])

    def check(cfg, node, path):
        node = _resolve(schema, node)
        for name, sub in node.get("properties", {}).items():
            if "default" in sub:
                assert name in cfg, f"{path}.{name}: default not written in config/config.yaml"
            if name in cfg and isinstance(cfg[name], dict):
                check(cfg[name], sub, f"{path}.{name}")

    check(config, schema, "config")


def _resolve(schema, node):
    ref = node.get("$ref", "")
    if ref.startswith("#/$defs/"):
        return _resolve(schema, schema["$defs"][ref.split("/")[-1]])
    return node
