"""model: auto (the schema default): each rule of cortex.config.choose_model with its reason,
through the API and `cortex simulate --dry-run`; the resolved model is what is hashed."""

from __future__ import annotations

import re
import warnings

import numpy as np
import pytest

from cortex import config as cc
from cortex.cli import main
from cortex.config import ConfigError, resolve

# (config, resolved model, the reason's text after "auto: ")
RULES = [
    ({}, "axisymmetric", "scene furrow is axisymmetric (an up-down symmetric ring pattern"),
    ({"physics": {"fixed_shape": True}}, "3d", "physics.fixed_shape: the shape cannot move"),
    ({"scene": "folds"}, "3d", "scene folds is not axisymmetric"),
    ({"scene": "furrow-shear"}, "3d", "scene furrow-shear is not axisymmetric"),
    ({"scene": "sphere-harmonics"}, "3d", "scene sphere-harmonics is not axisymmetric"),
    ({"physics": {"friction": 0.5}}, "3d", "physics.friction = 0.5 (the axisymmetric model has none)"),
    ({"physics": {"shear_rate": 1.0}}, "3d", "physics.shear_rate = 1.0 (the axisymmetric model has none)"),
    ({"active": {"modes": [[2, 0, 0.5]]}}, "3d", "active.modes: a spherical-harmonic pattern is not axisymmetric"),
    ({"active": {"rings": [{"position": 60}]}}, "3d", "active.rings are not mirror-symmetric about the equator"),
    ({"active": {"rings": [{"position": 60}, {"position": 120, "zeta_hat": 2.0}]}}, "3d",
     "active.rings are not mirror-symmetric"),
    ({"active": {"rings": [{"position": 60}, {"position": 120}, {"position": 90, "sigma": 4.0}]}}, "axisymmetric",
     "scene furrow is axisymmetric"),
    ({"mesh": {"n_nodes": 162}}, "3d", "mesh.n_nodes given (a key only the 3d model reads)"),
    ({"solver": {"fit_degree": 4, "fit_rings": 2}}, "3d", "solver.fit_degree given"),
    ({"solver": {"method": "least-squares"}}, "3d", "solver.method given"),
    ({"output": {"float32": True}}, "3d", "output.float32 given"),
    ({"mesh": {"regularisation": {"method": "isotropic"}}}, "3d", "mesh.regularisation.method given"),
    ({"time": {"integrator": "bdf2"}}, "3d", "time.integrator bdf2 exists only in the 3d model"),
    ({"time": {"integrator": "rosenbrock2"}}, "axisymmetric", "time.integrator rosenbrock2 exists only in the axisymmetric"),
    ({"time": {"integrator": "explicit-euler"}}, "axisymmetric", "scene furrow is axisymmetric"),
    # the division axis only orients the problem
    ({"active": {"axis": [1.0, 0.0, 0.0], "tilt": 30.0}}, "axisymmetric", "scene furrow is axisymmetric"),
    ({"mesh": {"n_intervals": 64}, "solver": {"rtol": 1e-5}}, "axisymmetric", "mesh.n_intervals = 64"),
]


@pytest.mark.parametrize("config, model, reason", RULES, ids=[f"{i}-{m}" for i, (_, m, _) in enumerate(RULES)])
def test_each_rule_with_its_reason(config, model, reason):
    r = resolve(config)
    assert r["model"] == model
    assert r["model_reason"].startswith("auto: ") and reason in r["model_reason"], r["model_reason"]
    assert r["time"]["integrator"] != "auto"


def test_mesh_file_means_3d(tmp_path):
    (tmp_path / "cell.vtp").write_text("")  # resolve checks only that it exists
    r = resolve({"mesh": {"file": "cell.vtp"}, "base_dir": str(tmp_path)})
    assert r["model"] == "3d" and r["model_reason"].startswith("auto: mesh.file given")


def test_an_explicit_model_is_kept_and_given():
    for model in ("3d", "axisymmetric"):
        r = resolve({"model": model})
        assert r["model"] == model and r["model_reason"] == "given"
    assert resolve({"scene": "folds", "model": "3d"})["model_reason"] == "given"


@pytest.mark.parametrize("config, message", [
    ({"mesh": {"n_nodes": 162, "n_intervals": 50}},
     "model: auto chose 3d (mesh.n_nodes given (a key only the 3d model reads): the 3D surface model), but "
     "mesh.n_intervals = 50 is read only by the axisymmetric model; remove it or set model explicitly"),
    ({"scene": "folds", "solver": {"max_nodes": 900}},
     "model: auto chose 3d (scene folds is not axisymmetric: the 3D surface model), but solver.max_nodes = 900 is read "
     "only by the axisymmetric model; remove it or set model explicitly"),
    ({"time": {"integrator": "bdf2"}, "output": {"n_shape_samples": 101}},
     "model: auto chose 3d (time.integrator bdf2 exists only in the 3d model), but output.n_shape_samples = 101 is read "
     "only by the axisymmetric model; remove it or set model explicitly"),
])
def test_a_key_of_the_other_model_is_refused_not_ignored(config, message):
    with pytest.raises(ConfigError) as info:
        resolve(config)
    assert str(info.value) == message
    # with the model given, the key is ignored with a warning that names it (sweeps share one base
    # config between the models), and not at its default value (a resolved config holds every key)
    key = message.split(", but ")[1].split(" is read only")[0]
    with pytest.warns(UserWarning, match=f"model is 3d: {re.escape(key)} ignored"):
        resolve({**config, "model": "3d"})


def test_a_resolved_config_holding_the_other_models_defaults_resolves_without_a_warning():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for model in ("3d", "axisymmetric"):
            resolved = resolve({"model": model})
            assert resolve(resolved) == resolved


def test_the_resolved_model_is_hashed_and_resolves_to_itself():
    auto = resolve({"time": {"t_end": 1.0}})
    explicit = resolve({"model": "axisymmetric", "time": {"t_end": 1.0}})
    assert auto["model_reason"] != explicit["model_reason"]
    assert cc.config_hash(auto) == cc.config_hash(explicit)
    assert cc.config_hash(auto) != cc.config_hash(resolve({"model": "3d", "time": {"t_end": 1.0}}))
    assert resolve(auto) == auto
    assert resolve(cc.loads(cc.to_yaml(auto))) == auto


def test_model_keys_come_from_the_schema():
    keys = cc.model_keys()
    assert set(keys["3d"]) == {"mesh.n_nodes", "mesh.file", "solver.method", "solver.fit_degree", "solver.fit_rings",
                               "solver.reference_neighbour", "output.float32", "mesh.regularisation.method",
                               "mesh.regularisation.flips", "mesh.regularisation.remesh",
                               "mesh.regularisation.tangential_flow"}
    assert set(keys["axisymmetric"]) == {"mesh.n_intervals", "solver.rtol", "solver.atol", "solver.max_nodes",
                                         "solver.bvp_method", "output.n_shape_samples"}
    props = cc.schema()["properties"]
    assert props["model"]["default"] == "auto" and props["model"]["enum"] == ["auto", "3d", "axisymmetric"]


@pytest.mark.parametrize("extra, model, reason", [
    ([], "axisymmetric", "auto: scene furrow is axisymmetric"),
    (["--set", "mesh.n_nodes=162"], "3d", "auto: mesh.n_nodes given"),
    (["--set", "model=3d"], "3d", "given"),
])
def test_dry_run_prints_the_choice_and_its_reason(tmp_path, capsys, extra, model, reason):
    path = tmp_path / "run.yaml"
    path.write_text("scene: furrow\ntime: {t_end: 0.5}\n")
    assert main(["simulate", str(path), "--dry-run", *extra]) == 0
    out = capsys.readouterr().out
    printed = cc.loads(out)
    assert printed["model"] == model and printed["model_reason"].startswith(reason)
    assert f"# model: {model} ({printed['model_reason']})\n" in out
    assert resolve(printed) == printed


def test_auto_runs_the_axisymmetric_furrow_and_records_why():
    import cortex

    cfg = {"time": {"t_end": 0.05}, "mesh": {"n_intervals": 64}}
    ds = cortex.simulate(cfg)
    assert ds.attrs["model"] == "axisymmetric" and ds.attrs["status"] == "completed"
    assert ds.attrs["model_reason"].startswith("auto: scene furrow is axisymmetric")
    same = cortex.simulate({**cfg, "model": "axisymmetric"})
    assert same.attrs["config_hash"] == ds.attrs["config_hash"]
    np.testing.assert_array_equal(ds["furrow_radius"].values, same["furrow_radius"].values)
    r = ds["furrow_radius"].values
    assert 0.9 < r[-1] < r[0] == 1.0  # the ring contracts


def test_fit_auto_is_the_measured_quartic_two_ring():
    r = resolve({"model": "3d", "solver": {"fit_degree": "auto"}})
    assert (r["solver"]["fit_degree"], r["solver"]["fit_rings"]) == (4, 2)
    assert cc.config_hash(r) == cc.config_hash(resolve({"model": "3d", "solver": {"fit_degree": 4, "fit_rings": 2}}))
    small = resolve({"mesh": {"n_nodes": 42}, "solver": {"fit_degree": "auto"}})
    assert (small["model"], small["solver"]["fit_degree"], small["solver"]["fit_rings"]) == ("3d", 2, 1)
    # auto asks for a choice, not for the 3D model: the furrow stays axisymmetric, its fit the default
    one = resolve({"solver": {"fit_degree": "auto"}})
    assert one["model"] == "axisymmetric" and (one["solver"]["fit_degree"], one["solver"]["fit_rings"]) == (2, 1)
    assert resolve({"solver": {"fit_degree": "auto"}, "scene": "folds"})["solver"]["fit_degree"] == 4
    with pytest.raises(ConfigError, match=r"^solver.fit_rings: a degree-4 fit \(solver.fit_degree\) needs fit_rings 2, got 1$"):
        resolve({"model": "3d", "solver": {"fit_degree": "auto", "fit_rings": 1}})
    # the default stays the seed's quadratic 1-ring
    d = resolve({"model": "3d"})["solver"]
    assert (d["fit_degree"], d["fit_rings"]) == (2, 1)
