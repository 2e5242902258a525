"""The sphere validation sweep: cortex.validation, the plot, and the Snakemake pipeline (fast)."""

from __future__ import annotations

import csv
import math
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from cortex import __version__, exact
from cortex.io import load_dataset, save_dataset
from cortex.validation import SCALARS, aggregate_validation, convergence_table, validate_case

REPO = Path(__file__).resolve().parents[1]


SNAKEFILE = REPO / "Snakefile"
NODE_VARS = {"position": ("node", "xyz"), "velocity": ("node", "xyz"), "velocity_exact": ("node", "xyz"),
             "zeta": ("node",), "node_area": ("node",)}
#: E2 of the seed-1 mixture at 162 nodes, collocation, eta_b = eta_s (results/bench_flow.csv level)
E2_162 = {"fixed": 6.80e-2, "deformable": 2.26e-2}


@pytest.fixture(scope="module")
def case_files(tmp_path_factory):
    """Saved cases over N = 42, 162, 642 x fixed/deformable x eta_b/eta_s = 1, 2 (collocation)."""
    out = tmp_path_factory.mktemp("cases")
    paths = []
    for n in (42, 162, 642):
        for mode in ("fixed", "deformable"):
            for ratio in (1.0, 2.0):
                paths.append(save_dataset(validate_case(n, "collocation", mode, ratio),
                                          out / f"N{n}_{mode}_eb{ratio}.nc"))
    return paths


@pytest.mark.parametrize("mode", ["fixed", "deformable"])
def test_validate_case_contents(mode):
    ds = validate_case(162, "collocation", mode, 1.0)
    for name, dims in NODE_VARS.items():
        assert ds[name].dims == dims and ds[name].shape[0] == 162
    for name in SCALARS:
        assert ds[name].ndim == 0 and np.isfinite(ds[name].item())
    for name in ds.variables:
        if name in ds.data_vars:
            assert ds[name].attrs["units"] and ds[name].attrs["long_name"], name
    assert list(ds["xyz"].values) == ["x", "y", "z"]
    assert ds["velocity"].attrs["units"] == "R/t_a" and ds["node_area"].attrs["units"] == "R^2"
    assert ds["solve_time"].attrs["units"] == "s" and ds["E2"].attrs["units"] == "1"
    a = ds.attrs
    assert a["Conventions"] == "CF-1.11" and a["cortex_version"] == __version__ and a["created"]
    assert (a["n_nodes"], a["method"], a["mode"], a["eta_b_ratio"], a["seed"], a["eta_cb"]) == \
        (162, "collocation", mode, 1.0, 1, 0.0)
    assert (a["fit"], a["fit_degree"], a["fit_rings"], a["reference_neighbour"]) == ("d2r1", 2, 1, 0)
    assert int(ds["n_unknowns"]) == {"fixed": 327, "deformable": 493}[mode]


@pytest.mark.parametrize("mode", ["fixed", "deformable"])
def test_validate_case_matches_exact(mode):
    ds = validate_case(162, "collocation", mode, 1.0)
    modes = exact.random_modes((2, 3, 4), seed=1)
    x = ds["position"].values
    v_exact = (exact.fixed_sphere_velocity(x, modes) if mode == "fixed"
               else exact.deformable_sphere_velocity(x, modes))
    np.testing.assert_allclose(ds["velocity_exact"].values, v_exact, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(ds["zeta"].values, exact.zeta_from_modes(modes, x, 1.0), rtol=1e-12)
    e2, einf = exact.error_norms(ds["velocity"].values, v_exact, ds["node_area"].values)
    assert float(ds["E2"]) == pytest.approx(e2, rel=1e-12)
    assert float(ds["Einf"]) == pytest.approx(einf, rel=1e-12)
    assert float(ds["E2"]) == pytest.approx(E2_162[mode], rel=0.03)
    assert float(ds["pressure_exact"]) == 2.0
    assert float(ds["pressure"]) == pytest.approx(2.0, rel=0.05)
    assert float(ds["residual"]) < 1e-10


@pytest.mark.parametrize("mode", ["fixed", "deformable"])
def test_validate_case_fit_and_reference_neighbour(mode):
    base = validate_case(642, "collocation", mode, 1.0)
    quartic = validate_case(642, "collocation", mode, 1.0, fit_degree=4, fit_rings=2)
    assert quartic.attrs["fit"] == "d4r2"
    assert float(quartic["E2"]) < float(base["E2"]) / 10  # quartic 2-ring: far below the quadratic
    other = validate_case(642, "collocation", mode, 1.0, reference_neighbour=3)
    assert other.attrs["reference_neighbour"] == 3  # the frame choice does not change the result
    assert float(other["E2"]) == pytest.approx(float(base["E2"]), rel=1e-6)


def test_validate_case_round_trip_and_bad_arguments(tmp_path):
    ds = validate_case(42, "collocation", "deformable", 0.5, seed=2, eta_cb=1e-6)
    back = load_dataset(save_dataset(ds, tmp_path / "case.nc"))
    assert back["velocity"].attrs["units"] == "R/t_a" and back.attrs["eta_b"] == 0.5
    np.testing.assert_array_equal(back["velocity"].values, ds["velocity"].values)
    for kwargs, word in [(dict(method="magic"), "method"), (dict(mode="soft"), "mode"),
                         (dict(eta_b_ratio=0.0), "eta_b_ratio"), (dict(n_nodes=100), "n_nodes"),
                         (dict(fit_degree=5), "degree"), (dict(fit_degree=4, fit_rings=1), "rings"),
                         (dict(reference_neighbour=-1), "reference_neighbour")]:
        args = dict(n_nodes=42, method="collocation", mode="fixed", eta_b_ratio=1.0) | kwargs
        with pytest.raises(ValueError, match=word):
            validate_case(**args)


def test_aggregate_validation_coordinates(case_files):
    ds = aggregate_validation(case_files[::-1])  # order of the paths does not matter
    assert ds["E2"].dims == ("n_nodes", "method", "mode", "eta_b_ratio", "fit", "reference_neighbour")
    assert list(ds["n_nodes"].values) == [42, 162, 642]
    assert list(ds["method"].values) == ["collocation"]
    assert sorted(ds["mode"].values) == ["deformable", "fixed"]
    assert list(ds["eta_b_ratio"].values) == [1.0, 2.0]
    assert ds["E2"].attrs["units"] == "1" and ds.attrs["seed"] == 1 and ds.attrs["n_runs"] == 12
    one = load_dataset(case_files[2])  # N=42 deformable eta_b/eta_s = 1
    cell = ds.sel({"n_nodes": 42, "method": "collocation", "mode": "deformable", "eta_b_ratio": 1.0})
    for name in SCALARS:
        assert cell[name].item() == one[name].item()


def test_aggregate_validation_missing_and_duplicate(case_files, tmp_path):
    ds = aggregate_validation(case_files[1:])  # N=42 fixed eta_b/eta_s = 1 not run
    cell = ds.sel({"n_nodes": 42, "method": "collocation", "mode": "fixed", "eta_b_ratio": 1.0})
    assert math.isnan(cell["E2"].item())
    with pytest.raises(ValueError, match="more than once"):
        aggregate_validation([case_files[0], case_files[0]])
    with pytest.raises(ValueError, match="empty"):
        aggregate_validation([])


def test_convergence_table_order_two(case_files):
    ds = aggregate_validation(case_files).sel(n_nodes=[162, 642])
    rows = convergence_table(ds)
    assert len(rows) == 4
    for row in rows:
        assert row["sizes"] == "162 642" and row["n_sizes"] == 2
        assert row["order"] == pytest.approx(2.0, abs=0.15), row


def test_plot_convergence(case_files, tmp_path):
    from cortex.plotting import plot_convergence

    path = plot_convergence(aggregate_validation(case_files), tmp_path / "fig" / "convergence.png")
    assert Path(path).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


# --------------------------------------------------------------------------- Snakemake


def _snakemake(workdir, *args, timeout=240):
    exe = shutil.which("snakemake")
    if exe is None:
        pytest.skip("the `snakemake` executable is not on PATH (pip install -e . installs it)")
    cmd = [exe, "--cores", "2", "--snakefile", str(SNAKEFILE), "--directory", str(workdir), *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)


def test_snakemake_tiny_sweep(tmp_path):
    config = tmp_path / "tiny.yaml"
    config.write_text("validation: {sizes: [42, 162], methods: [collocation], modes: [fixed], "
                      "eta_b_ratios: [1.0, 2.0], fits: [{degree: 2, rings: 1}], seed: 1, eta_cb: 0.0}\n")
    targets = ["results/validation/validation.nc", "results/validation/convergence.csv",
               "results/figures/convergence.png"]
    res = _snakemake(tmp_path, *targets, "--configfile", str(config))
    assert res.returncode == 0, res.stderr[-3000:]
    out = tmp_path / "results"
    assert sorted(p.name for p in (out / "validation" / "cases").glob("N*.nc")) == [
        f"N{n}_collocation_fixed_eb{q}_fitd2r1_rn0_seed1_ecb0.nc" for n in (162, 42) for q in (1, 2)]
    for case in (out / "validation" / "cases").glob("N*.nc"):  # every case has its log and benchmark
        rel = case.relative_to(out).with_suffix("")
        assert (out / "logs" / rel).with_suffix(".log").exists()
        assert (out / "benchmarks" / rel).with_suffix(".tsv").exists()
    ds = load_dataset(out / "validation" / "validation.nc")
    assert list(ds["n_nodes"].values) == [42, 162] and list(ds["mode"].values) == ["fixed"]
    assert list(ds["fit"].values) == ["d2r1"] and list(ds["reference_neighbour"].values) == [0]
    with open(out / "validation" / "convergence.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["eta_b_ratio"] for r in rows] == ["1", "2"]
    assert all(abs(float(r["order"]) - 2.0) < 0.15 for r in rows)
    assert (out / "figures" / "convergence.png").stat().st_size > 0
    again = _snakemake(tmp_path, *targets, "--configfile", str(config), "-n")
    assert "Nothing to be done" in again.stdout + again.stderr


def test_snakemake_dry_run_default_config(tmp_path):
    res = _snakemake(tmp_path, "-n", "results/validation/validation.nc", timeout=120)
    assert res.returncode == 0, res.stderr[-3000:]
    text = res.stdout + res.stderr
    # 3 sizes x 2 methods x 2 modes x 3 ratios x 2 fits
    assert re.search(r"validate_sphere\s+72\b", text), text[-2000:]
    assert "results/validation/cases/N2562_least-squares_deformable_eb0.5_fitd4r2_rn0_seed1_ecb0.nc" in text
    assert not (tmp_path / "results").exists()


def test_snakemake_invalid_config_rejected(tmp_path):
    config = tmp_path / "bad.yaml"
    config.write_text("validation: {sizes: [42], methods: [magic], modes: [fixed], eta_b_ratios: [1.0], "
                      "fits: [{degree: 2, rings: 1}]}\n")
    res = _snakemake(tmp_path, "-n", "--configfile", str(config), timeout=120)
    text = res.stdout + res.stderr  # snakemake -n reports on stdout
    assert res.returncode != 0
    assert "Error validating config file: validation.methods.0: 'magic' is not one of" in text
    assert not (tmp_path / "results").exists()
