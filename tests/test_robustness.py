"""Nothing lost, nothing breaks (issue 12): checkpoints and resume, killed runs, identical reruns."""

from __future__ import annotations

import signal
import subprocess
import sys
import textwrap

import pytest
import xarray as xr
from conftest import deterministic

from cortex import config
from cortex.simulation import checkpoint_path, run

SMALL = {"mesh": {"n_nodes": 162}, "time": {"integrator": "explicit-euler", "dt": 2e-3, "t_end": 0.03, "save_every": 4},
         "output": {"checkpoint_every": 5}}


def test_rerun_is_identical_but_for_the_listed_nondeterministic_fields(tmp_path, monkeypatch):
    resolved = config.resolve(SMALL)
    a = run(resolved, output=tmp_path / "a.nc")
    b = run(resolved, output=tmp_path / "b.nc")
    assert deterministic(a).identical(deterministic(b))
    fa, fb = xr.open_dataset(tmp_path / "a.nc"), xr.open_dataset(tmp_path / "b.nc")
    assert deterministic(fa).identical(deterministic(fb))
    assert "step_wall_time" in a.attrs["nondeterministic"] and "date_created" in a.attrs["nondeterministic"]
    monkeypatch.setenv("SOURCE_DATE_EPOCH", "1700000000")
    c = run(resolved)
    assert c.attrs["date_created"].startswith("2023-11-14T22:13:20")


@pytest.mark.parametrize("n_nodes", [162, 642])  # 642: the solver reuses factorisations across steps
def test_resume_after_an_interruption_repeats_the_uninterrupted_run(tmp_path, n_nodes):
    resolved = config.resolve({**SMALL, "mesh": {"n_nodes": n_nodes}})
    full = run(resolved, output=tmp_path / "full.nc")
    assert not checkpoint_path(tmp_path / "full.nc").exists()  # deleted after success

    def interrupt(info):
        if info["step"] == 12:
            raise KeyboardInterrupt("test")

    out = tmp_path / "part.nc"
    part = run(resolved, output=out, progress=interrupt)
    assert part.attrs["status"] == "interrupted" and part.sizes["time"] == 13
    assert checkpoint_path(out).exists()  # kept for --resume
    lines = []
    resumed = run(resolved, output=out, resume=True, log=lines.append)
    assert resumed.attrs["resumed_from_step"] == 10  # the last checkpoint before the interruption
    assert "resuming" in lines[0]
    assert deterministic(resumed).drop_attrs().identical(deterministic(full).drop_attrs())
    assert not checkpoint_path(out).exists()


def test_foreign_or_truncated_checkpoints_are_reported_and_ignored(tmp_path):
    resolved = config.resolve(SMALL)
    out = tmp_path / "run.nc"

    def interrupt(info):
        if info["step"] == 7:
            raise KeyboardInterrupt

    run(resolved, output=out, progress=interrupt)
    ckpt = checkpoint_path(out)
    # another config: same file name, different dt
    other = config.resolve({**SMALL, "time": {**SMALL["time"], "dt": 1e-3}})
    lines = []
    ds = run(other, output=out, resume=True, log=lines.append)
    assert len(lines) == 1 and "another config" in lines[0]
    assert "resumed_from_step" not in ds.attrs and ds.attrs["status"] == "completed"
    # truncated file
    run(resolved, output=out, progress=interrupt)
    data = ckpt.read_bytes()
    ckpt.write_bytes(data[: len(data) // 3])
    lines.clear()
    ds = run(resolved, output=out, resume=True, log=lines.append)
    assert len(lines) == 1 and "unreadable" in lines[0]
    assert ds.attrs["status"] == "completed" and ds.sizes["time"] == 16
    # a foreign NetCDF file
    xr.Dataset({"a": ("x", [1.0])}).to_netcdf(ckpt)
    lines.clear()
    run(resolved, output=out, resume=True, log=lines.append)
    assert "not a cortex checkpoint" in lines[0]


_CHILD = textwrap.dedent("""
    import sys
    from cortex import config
    from cortex.simulation import run
    resolved = config.resolve({"mesh": {"n_nodes": 642},
                               "time": {"integrator": "explicit-euler", "dt": 1e-3, "t_end": 0.1, "save_every": 10},
                               "output": {"checkpoint_every": 3}})
    def progress(info):
        print(info["step"], flush=True)
    ds = run(resolved, output=sys.argv[1], progress=progress, resume=len(sys.argv) > 2)
    print(ds.attrs["status"], flush=True)
""")


def _start(out, *extra):
    return subprocess.Popen([sys.executable, "-c", _CHILD, str(out), *extra], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def _wait_for_step(proc, step):
    for line in proc.stdout:
        if line.strip().isdigit() and int(line) >= step:
            return
    raise AssertionError(f"the child ended early: {proc.stderr.read()}")


@pytest.mark.slow
def test_sigkill_leaves_no_output_and_the_next_run_resumes(tmp_path):
    out = tmp_path / "run.nc"
    proc = _start(out)
    _wait_for_step(proc, 8)
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    assert not out.exists()  # Snakemake sees the output as missing
    assert checkpoint_path(out).exists()
    proc = _start(out, "--resume")
    stdout, stderr = proc.communicate(timeout=600)
    assert proc.returncode == 0, stderr
    assert "resuming" in stderr
    ds = xr.open_dataset(out)
    assert ds.attrs["status"] == "completed" and ds.sizes["time"] == 101
    assert not checkpoint_path(out).exists()
    assert not list(tmp_path.glob(".*.tmp"))


@pytest.mark.slow
def test_sigterm_ends_the_run_cleanly_with_its_steps(tmp_path):
    out = tmp_path / "run.nc"
    proc = _start(out)
    _wait_for_step(proc, 5)
    proc.send_signal(signal.SIGTERM)
    stdout, stderr = proc.communicate(timeout=60)
    assert "interrupted" in stdout
    ds = xr.open_dataset(out)
    assert ds.attrs["status"] == "interrupted" and ds.sizes["time"] >= 6
    assert "SIGTERM" in ds.attrs["status_message"]


@pytest.mark.parametrize("model, integrator", [("3d", "bdf2"), ("axisymmetric", "rosenbrock2")])
def test_resume_of_multistep_integrators_repeats_the_uninterrupted_run(tmp_path, model, integrator):
    """The integrators' own history (last positions, lagged tension, warm start) is checkpointed."""
    cfg = {"model": model, "time": {"integrator": integrator, "dt": 1e-2, "t_end": 0.1, "save_every": 3},
           "output": {"checkpoint_every": 4}}
    if model == "3d":
        cfg["mesh"] = {"n_nodes": 642}
    resolved = config.resolve(cfg)
    full = run(resolved, output=tmp_path / "full.nc")

    def interrupt(info):
        if info["step"] == 6:
            raise KeyboardInterrupt

    run(resolved, output=tmp_path / "part.nc", progress=interrupt)
    resumed = run(resolved, output=tmp_path / "part.nc", resume=True, log=lambda line: None)
    assert resumed.attrs["resumed_from_step"] == 4
    assert deterministic(resumed).drop_attrs().identical(deterministic(full).drop_attrs())


@pytest.mark.parametrize("content", [b"garbage", b"", b"CDF\x01" + b"\x00" * 20])
def test_unreadable_trajectory_files_are_refused_in_one_line(tmp_path, capsys, content):
    from cortex.cli import main

    path = tmp_path / "bad.nc"
    path.write_bytes(content)
    assert main(["export-vtk", str(path), str(tmp_path / "out")]) == 1
    err = capsys.readouterr().err
    assert err.startswith("error: export-vtk:") and len(err.strip().splitlines()) == 1
