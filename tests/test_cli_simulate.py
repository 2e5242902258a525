"""`cortex simulate`: refusals (exit 2, one line, before any work), exit status per run status,
the progress bar, and the real subprocess."""

import subprocess
import sys
import types

import pytest

from cortex import config as cc
from cortex.cli import ProgressBar, main


@pytest.fixture
def fake_simulation(monkeypatch):
    """A stand-in cortex.simulation whose run() records its call and returns a Dataset-like
    object with the given status (no physics: only the CLI's handling is under test)."""
    module = types.ModuleType("cortex.simulation")
    module.calls = []
    module.status = "completed"
    module.raises = None
    module.steps = []

    def run(resolved, *, output=None, progress=None, resume=False, log=None):
        module.calls.append({"resolved": resolved, "output": output, "resume": resume, "log": log})
        for info in module.steps:
            progress(info)
        if module.raises is not None:
            raise module.raises
        return types.SimpleNamespace(attrs={"status": module.status, "status_reason": "t_end", "status_time": 0.5,
                                            "status_message": "time.t_end = 0.5 reached"})

    module.run = run
    monkeypatch.setitem(sys.modules, "cortex.simulation", module)
    return module


@pytest.fixture
def good(tmp_path):
    path = tmp_path / "run.yaml"
    path.write_text("scene: furrow\ntime: {dt: 1e-3, t_end: 0.5}\n")
    return path


def one_error_line(err: str) -> str:
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("error: ") and "Traceback" not in err
    return lines[0]


REFUSED = {
    "unknown-key": ("frobnicate: 1\n", [], "error: frobnicate: unknown key (allowed: scene, model, "),
    "unknown-nested-key": ("physics: {eta_x: 1}\n", [], "error: physics.eta_x: unknown key (allowed: eta_s, "),
    "wrong-type": ("time: {save_every: 2.5}\n", [], "error: time.save_every: must be an integer, got 2.5"),
    "out-of-range": ("time: {dt: -1e-3}\n", [], "error: time.dt: must be > 0, got -0.001"),
    "unknown-scene": ("scene: blob\n", [], "error: scene: unknown scene 'blob' (choose from "),
    "unknown-integrator": ("time: {integrator: rk4}\n", [], "error: time.integrator: unknown integrator 'rk4'"),
    "cross-field": ("solver: {fit_degree: 4}\n", [], "error: solver.fit_rings: a degree-4 fit"),
    "malformed-yaml": ("time:\n  dt 1e-3\n  t_end: 1\n", [], "malformed YAML: "),
    "bad-override-value": ("{}\n", ["--set", "time.dt=abc"], "error: time.dt: must be a number, got 'abc'"),
    "unknown-override-key": ("{}\n", ["--set", "tim.dt=1"], "error: tim: unknown key (allowed: "),
    "bad-override-form": ("{}\n", ["--set", "time.dt"], "error: --set 'time.dt': expected section.key=value"),
}


@pytest.mark.parametrize("name", list(REFUSED))
def test_refused_configs_exit_2_before_any_work(name, tmp_path, capsys, fake_simulation):
    text, extra, expected = REFUSED[name]
    path = tmp_path / "run.yaml"
    path.write_text(text)
    out = tmp_path / "run.nc"
    assert main(["simulate", str(path), "-o", str(out), *extra]) == 2
    captured = capsys.readouterr()
    line = one_error_line(captured.err)
    assert expected in line
    assert captured.out == ""
    assert fake_simulation.calls == [] and not out.exists()


def test_malformed_yaml_line_and_text(tmp_path, capsys, fake_simulation):
    path = tmp_path / "run.yaml"
    path.write_text("time:\n  dt 1e-3\n  t_end: 1\n")
    assert main(["simulate", str(path), "-o", str(tmp_path / "r.nc")]) == 2
    line = one_error_line(capsys.readouterr().err)
    assert line.startswith(f"error: {path}, line 3: malformed YAML: ") and line.endswith("'  t_end: 1'")


def test_missing_config_file(tmp_path, capsys, fake_simulation):
    missing = tmp_path / "none.yaml"
    assert main(["simulate", str(missing), "-o", str(tmp_path / "r.nc")]) == 2
    assert one_error_line(capsys.readouterr().err) == f"error: {missing}: no such file"


@pytest.mark.parametrize("output, expected", [("nofolder/r.nc", "folder"), (".", "is a folder")])
def test_bad_output_exits_2(good, tmp_path, capsys, fake_simulation, output, expected):
    target = str(tmp_path / output)
    assert main(["simulate", str(good), "-o", target]) == 2
    assert expected in one_error_line(capsys.readouterr().err)
    assert fake_simulation.calls == []


def test_output_required_unless_dry_run(good, capsys, fake_simulation):
    assert main(["simulate", str(good)]) == 2
    assert "-o/--output" in one_error_line(capsys.readouterr().err)


def test_dry_run_prints_the_resolved_config(good, capsys, fake_simulation):
    assert main(["simulate", str(good), "--dry-run", "--set", "time.dt=5e-4", "mesh.n_nodes=162"]) == 0
    out = capsys.readouterr().out
    printed = cc.loads(out)
    expected = cc.resolve(good, ["time.dt=5e-4", "mesh.n_nodes=162"])
    assert cc.resolve(printed) == expected
    assert f"# config_hash: {cc.config_hash(expected)}" in out
    assert fake_simulation.calls == []


@pytest.mark.parametrize("status, code", [("completed", 0), ("stopped", 0), ("unstable", 0), ("failed", 1),
                                          ("interrupted", 130), ("weird", 1)])
def test_exit_status_per_run_status(status, code, good, tmp_path, capsys, fake_simulation):
    fake_simulation.status = status
    out = tmp_path / "run.nc"
    assert main(["simulate", str(good), "-o", str(out), "--set", "mesh.n_nodes=162", "time.t_end=0.25"]) == code
    (call,) = fake_simulation.calls
    assert call["output"] == str(out)
    assert call["resolved"] == cc.resolve(good, ["mesh.n_nodes=162", "time.t_end=0.25"])
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    if status in ("completed", "stopped", "unstable", "interrupted"):
        assert err.startswith(f"{status} (t_end) at t = 0.5") and err.rstrip().endswith(f"wrote {out}")
    elif status == "failed":
        assert err.startswith("error: failed (t_end) at t = 0.5")
    else:
        assert err.startswith("error: internal error: the run returned no known status (got 'weird')")


@pytest.mark.parametrize("flag, resume", [([], False), (["--resume"], True)])
def test_resume_flag_is_passed_on(flag, resume, good, tmp_path, capsys, fake_simulation):
    assert main(["simulate", str(good), "-o", str(tmp_path / "r.nc"), *flag]) == 0
    (call,) = fake_simulation.calls
    assert call["resume"] is resume and callable(call["log"])


def test_quiet_success_prints_nothing(good, tmp_path, capsys, fake_simulation):
    assert main(["simulate", str(good), "-o", str(tmp_path / "r.nc"), "--quiet"]) == 0
    captured = capsys.readouterr()
    assert captured.err == "" and captured.out == ""


@pytest.mark.parametrize("exc, code, text", [(KeyboardInterrupt(), 130, "interrupted"),
                                             (RuntimeError("boom\nsecond line"), 1, "error: internal error: RuntimeError: boom; second line"),
                                             (ValueError("mesh.file: has 2 holes"), 2, "error: mesh.file: has 2 holes")])
def test_exceptions_from_the_run(exc, code, text, good, tmp_path, capsys, fake_simulation):
    fake_simulation.raises = exc
    assert main(["simulate", str(good), "-o", str(tmp_path / "r.nc")]) == code
    err = capsys.readouterr().err
    assert err.strip() == text and "Traceback" not in err


def steps(n, t_end=0.5):
    return [{"step": k, "time": t_end * k / n, "t_end": t_end, "furrow_radius": 1.0 - 0.1 * k / n,
             "step_wall_time": 0.01} for k in range(1, n + 1)]


def test_progress_bar_forced(good, tmp_path, capsys, fake_simulation):
    fake_simulation.steps = steps(5)
    assert main(["simulate", str(good), "-o", str(tmp_path / "r.nc"), "--progress"]) == 0
    err = capsys.readouterr().err
    assert "furrow radius 0.9000" in err and "steps/s" in err and "t = 0.5/0.5 t_a" in err and "100%" in err


def test_no_progress_bar_when_not_a_terminal(good, tmp_path, capsys, fake_simulation):
    fake_simulation.steps = steps(5)
    assert main(["simulate", str(good), "-o", str(tmp_path / "r.nc")]) == 0
    err = capsys.readouterr().err
    assert "steps/s" not in err and len(err.splitlines()) == 1


def test_progress_bar_survives_odd_info(capsys):
    bar = ProgressBar(1.0, enabled=True, file=sys.stderr, min_interval=0.0)
    bar({"step": 1, "time": 0.1, "t_end": 1.0, "furrow_radius": float("nan"), "step_wall_time": 0.0})
    bar({"step": "x"})  # a malformed call disables the bar instead of raising into the run
    assert bar.enabled is False
    bar({"step": 3, "time": 0.3})
    bar.close()
    assert "furrow radius nan" in capsys.readouterr().err


def test_help_lists_simulate(capsys):
    assert main(["--help"]) == 0
    assert "simulate" in capsys.readouterr().out
    assert main(["simulate", "--help"]) == 0
    out = capsys.readouterr().out
    assert "--set" in out and "CONFIG.yaml" in out and "--quiet" in out


def test_subprocess_refusal_and_dry_run(tmp_path):
    path = tmp_path / "run.yaml"
    path.write_text("time: {dt: 1e-3}\nphysics: {eta_s: -1}\n")
    res = subprocess.run([sys.executable, "-m", "cortex", "simulate", str(path), "-o", str(tmp_path / "r.nc")],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 2
    assert res.stderr == "error: physics.eta_s: must be > 0, got -1\n"
    assert not (tmp_path / "r.nc").exists()
    res = subprocess.run([sys.executable, "-m", "cortex", "simulate", str(path), "--dry-run", "--set", "physics.eta_s=2"],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    assert cc.loads(res.stdout)["physics"]["eta_s"] == 2.0


# --------------------------------------------------------------------------- the real simulation


def test_end_to_end_subprocess_tiny_furrow(tmp_path):
    xr = pytest.importorskip("xarray")
    path = tmp_path / "furrow.yaml"
    path.write_text("scene: furrow\ntime: {dt: 1e-3}\n")
    out = tmp_path / "run.nc"
    overrides = ["mesh.n_nodes=162", "time.t_end=0.01"]
    res = subprocess.run([sys.executable, "-m", "cortex", "simulate", str(path), "-o", str(out), "--set", *overrides],
                         capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr
    assert res.stderr.startswith("completed (t_end) at t = 0.01") and "Traceback" not in res.stderr
    resolved = cc.resolve(path, overrides)
    with xr.open_dataset(out) as ds:
        assert ds.attrs["status"] == "completed" and ds.attrs["status_reason"] == "t_end"
        assert ds.attrs["config_hash"] == cc.config_hash(resolved)
        # the stored YAML carries no machine path (base_dir) and resolves to the same config
        assert "base_dir" not in cc.loads(ds.attrs["config"])
        assert cc.config_hash(cc.resolve(cc.loads(ds.attrs["config"]))) == ds.attrs["config_hash"]
        assert ds.sizes["node"] == 162 and ds.sizes["time"] == 11  # steps 0..10 of dt = 1e-3
        assert float(ds["time"][-1]) == pytest.approx(0.01)
        r = ds["furrow_radius"].values
        assert 0.9 < r[-1] < r[0] < 1.0  # the furrow ring contracts


def test_end_to_end_unstable_run_exits_0_with_its_file(tmp_path, capsys):
    xr = pytest.importorskip("xarray")
    path = tmp_path / "furrow.yaml"
    path.write_text("scene: furrow\nmesh: {n_nodes: 162}\ntime: {integrator: explicit-euler, dt: 0.05, t_end: 2.0}\n")
    out = tmp_path / "run.nc"
    assert main(["simulate", str(path), "-o", str(out)]) == 0  # dt far above the explicit limit
    err = capsys.readouterr().err
    assert err.startswith("unstable (grid_mode) at t = ") and len(err.splitlines()) == 1
    with xr.open_dataset(out) as ds:
        assert ds.attrs["status"] == "unstable" and ds.attrs["status_reason"] == "grid_mode"
        assert 0 < float(ds.attrs["status_time"]) < 2.0 and ds.sizes["time"] >= 2


def test_simulation_calls_progress_with_the_documented_fields():
    from cortex.simulation import simulate

    infos = []
    ds = simulate({"scene": "furrow"}, overrides=["mesh.n_nodes=162", "time.t_end=0.003", "time.dt=1e-3"],
                  progress=infos.append)
    assert ds.attrs["status"] == "completed"
    assert [info["step"] for info in infos] == [0, 1, 2, 3]
    for info in infos:
        assert set(cc.PROGRESS_FIELDS) <= set(info)
        assert info["t_end"] == 0.003 and info["step_wall_time"] > 0 and 0.9 < info["furrow_radius"] < 1.0
    assert [info["time"] for info in infos] == pytest.approx([0.0, 0.001, 0.002, 0.003])
