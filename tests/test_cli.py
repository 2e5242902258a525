"""The `cortex` command line and the flow benchmark (fast; no timing assertions)."""

import csv
import math
import os
import shutil
import subprocess
import sys

import pytest

from cortex.bench import FIELDS, bench_flow
from cortex.cli import main


def run(*args, timeout=120):
    return subprocess.run(args, capture_output=True, text=True, timeout=timeout)


def test_entry_point_help():
    exe = shutil.which("cortex")
    if exe is None:
        pytest.skip("the `cortex` entry point is not installed (pip install -e .)")
    res = run(exe, "--help")
    assert res.returncode == 0, res.stderr
    assert "validate" in res.stdout and "bench" in res.stdout and "simulate" in res.stdout


def test_python_m_cortex_help():
    res = run(sys.executable, "-m", "cortex", "--help")
    assert res.returncode == 0, res.stderr
    assert "usage: cortex" in res.stdout


def test_version(capsys):
    from cortex import __version__

    assert main(["--version"]) == 0
    assert __version__ in capsys.readouterr().out


def test_validate_small():
    res = run(sys.executable, "-m", "cortex", "validate", "--n-nodes", "162")
    assert res.returncode == 0, res.stderr
    e2_lines = [line for line in res.stdout.splitlines() if line.strip().startswith("E_2")]
    assert len(e2_lines) == 2  # fixed and deformable
    for line in e2_lines:
        assert 0 < float(line.split("=")[1]) < 0.2
    assert "pressure" in res.stdout and "residual" in res.stdout
    assert "Traceback" not in res.stderr


def test_validate_bad_n_nodes():
    res = run(sys.executable, "-m", "cortex", "validate", "--n-nodes", "100")
    assert res.returncode == 1
    assert res.stderr.startswith("error:") and "n_nodes" in res.stderr
    assert "Traceback" not in res.stderr


def test_validate_library_value_error_in_process(capsys):
    assert main(["validate", "--n-nodes", "162", "--eta-b", "-1"]) == 1
    assert "error: eta_b" in capsys.readouterr().err


@pytest.mark.parametrize("argv", [["frobnicate"], ["bench", "nope"], ["validate", "--n-nodes", "abc"],
                                  ["bench", "flow", "--methods", "magic"], []])
def test_usage_errors_exit_2(argv, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "usage:" in err and "Traceback" not in err


def test_unknown_subcommand_subprocess():
    res = run(sys.executable, "-m", "cortex", "frobnicate")
    assert res.returncode == 2
    assert "invalid choice" in res.stderr and "Traceback" not in res.stderr


def test_bench_flow_small(tmp_path, capsys):
    path = tmp_path / "sub" / "bench_flow.csv"
    rows = bench_flow(sizes=(42, 162), repeats=1, methods=("collocation",), csv_path=path, progress=False)
    assert [(r["n_nodes"], r["mode"]) for r in rows] == [(42, "fixed"), (42, "deformable"),
                                                          (162, "fixed"), (162, "deformable")]
    for row in rows:
        assert set(FIELDS) <= set(row)
        assert row["method"] == "collocation" and row["repeats"] == 1
    ok = [r for r in rows if not r["error"]]
    # every cell solves, including the 42-node deformable sphere whose K block is singular
    assert len(ok) == len(rows), [r["error"] for r in rows]
    for row in ok:
        for key in ("geometry_s", "assembly_s", "solve_s", "total_s", "rss_peak_mib"):
            assert math.isfinite(row[key]) and row[key] > 0, (key, row)
        assert row["total_s"] >= row["solve_s"]
        assert row["unknowns"] > 2 * row["n_nodes"] and row["nnz"] > 0 and row["lu_fill"] >= row["nnz"] / 2
        assert 0 < row["E2"] < 0.5 and 0 < row["Einf"] < 0.5
    with open(path, newline="") as fh:
        reader = csv.DictReader(fh)
        assert reader.fieldnames == FIELDS
        data = list(reader)
    assert len(data) == len(rows)
    assert not [p for p in os.listdir(path.parent) if p.endswith(".tmp")]  # atomic write left no temp file
    out = capsys.readouterr().out
    assert "E_2" in out and "162" in out


def test_bench_flow_rejects_bad_arguments():
    with pytest.raises(ValueError, match="n_nodes"):
        bench_flow(sizes=(100,), progress=False)
    with pytest.raises(ValueError, match="method"):
        bench_flow(sizes=(42,), methods=("magic",), progress=False)
    with pytest.raises(ValueError, match="repeats"):
        bench_flow(sizes=(42,), repeats=0, progress=False)


def test_bench_flow_cli_bad_size(capsys):
    assert main(["bench", "flow", "--sizes", "100", "--quiet"]) == 1
    assert "n_nodes" in capsys.readouterr().err
