"""Run configs: the schema, YAML reading, overrides, resolution order, refusals, the hash."""

import copy
import doctest
import importlib.util
import json
import sys
import types
from importlib import resources

import jsonschema
import numpy as np
import pytest
import yaml

from cortex import config as cc
from cortex.config import ConfigError, apply_overrides, config_hash, load, resolve, to_yaml

SCENE_NAMES = ["sphere-harmonics", "furrow", "furrow-shear", "folds"]


def install_scenes(monkeypatch, scenes):
    """Stand-in for cortex.scenes (the registry only: SCENES[name]['defaults'])."""
    module = types.ModuleType("cortex.scenes")
    module.SCENES = scenes
    monkeypatch.setitem(sys.modules, "cortex.scenes", module)


@pytest.fixture
def plain_scenes(monkeypatch):
    """Every scene of the enum, without defaults of its own: resolve = schema defaults + user."""
    install_scenes(monkeypatch, {name: {"defaults": {}} for name in SCENE_NAMES})


def leaves(node, path=()):
    if isinstance(node, dict):
        for k, v in node.items():
            yield from leaves(v, path + (k,))
    else:
        yield path, node


# --------------------------------------------------------------------------- the schema


def test_schema_is_valid_package_data_and_closed():
    text = resources.files("cortex").joinpath("schemas", "run.yaml").read_text()
    schema = yaml.safe_load(text)
    jsonschema.Draft202012Validator.check_schema(schema)
    assert schema["$schema"] == "https://json-schema.org/draft/2020-12/schema"

    def walk(node, where):
        if isinstance(node, dict):
            if node.get("type") == "object" or "properties" in node:
                assert node.get("additionalProperties") is False, f"{where} is open"
                for key, sub in node.get("properties", {}).items():
                    assert sub.get("description"), f"{where}.{key} has no description"
            for key, sub in node.items():
                walk(sub, f"{where}/{key}")
        elif isinstance(node, list):
            for i, sub in enumerate(node):
                walk(sub, f"{where}[{i}]")

    walk(schema, "")
    # ROADMAP §1 keys are all there (add, don't rename)
    props = schema["properties"]
    for section, keys in {"mesh": ["n_nodes", "file"], "physics": ["eta_s", "eta_b", "eta_cb", "friction", "shear_rate"],
                          "active": ["zeta0", "zeta_hat", "sigma", "p", "axis"],
                          "time": ["integrator", "dt", "t_end", "furrow_stop", "save_every"],
                          "solver": ["method", "fit_degree", "fit_rings"], "output": ["checkpoint_every", "compression"]}.items():
        assert set(keys) <= set(props[section]["properties"]), section
    assert props["scene"]["enum"] == SCENE_NAMES


def test_every_leaf_has_a_default_that_validates():
    d = cc.defaults()
    jsonschema.Draft202012Validator(cc.schema()).validate(d)
    assert d["time"]["limits"] == {"grid_mode": 0.5, "residual": 1e-6, "fit_condition": 1e8,
                                   "triangle_quality": 0.05, "volume_drift": 0.05}
    assert d["physics"]["eta_cb"] == 1e-6 and isinstance(d["physics"]["eta_cb"], float)
    assert d["scene"] == "furrow" and d["model"] == "auto" and d["mesh"]["n_nodes"] == 642


def test_integrator_enum_equals_registered_integrators():
    if importlib.util.find_spec("cortex.integrators") is None:
        pytest.skip("cortex.integrators does not exist yet")
    from cortex.integrators import DEFAULT_INTEGRATOR, INTEGRATORS

    enum = cc.schema()["properties"]["time"]["properties"]["integrator"]["enum"]
    # "auto" (the default) stands for the model's own choice, itself registered
    assert enum[0] == "auto" and set(DEFAULT_INTEGRATOR.values()) <= set(INTEGRATORS)
    assert enum[1:] == list(INTEGRATORS)


def test_auto_integrator_resolves_to_the_models_default():
    assert cc.resolve({"model": "3d"})["time"]["integrator"] == "bdf2"
    assert cc.resolve({"model": "axisymmetric"})["time"]["integrator"] == "rosenbrock2"
    assert cc.resolve({})["time"]["integrator"] == "rosenbrock2"  # model auto: the axisymmetric furrow
    assert cc.resolve({"scene": "sphere-harmonics"})["time"]["integrator"] == "explicit-euler"
    assert cc.resolve({"time": {"integrator": "linearly-implicit"}})["time"]["integrator"] == "linearly-implicit"
    # the resolved name is what is hashed: auto and its value give the same run
    assert cc.config_hash(cc.resolve({"model": "3d"})) == cc.config_hash(cc.resolve({"model": "3d", "time": {"integrator": "bdf2"}}))


def test_registered_scenes_are_in_the_enum():
    if importlib.util.find_spec("cortex.scenes") is None:
        pytest.skip("cortex.scenes does not exist yet")
    from cortex.scenes import SCENES

    assert set(SCENES) <= set(SCENE_NAMES)
    for name, entry in SCENES.items():  # each scene's defaults are a valid partial config
        jsonschema.Draft202012Validator(cc.schema()).validate(entry["defaults"])


def test_module_doctests():
    assert doctest.testmod(cc, optionflags=doctest.ELLIPSIS).failed == 0


# --------------------------------------------------------------------------- YAML


@pytest.mark.parametrize("text", ["1e-3", "1.0e-6", ".5", "-2e+3", "1E3", "+1e5", "-.5", "1.", "3.25", "1_0.5e-1"])
def test_yaml_numbers_with_exponents_are_floats(text):
    value = yaml.load(f"x: {text}", Loader=cc.Loader)["x"]
    assert type(value) is float and value == float(text.replace("_", ""))


@pytest.mark.parametrize("text, expected", [("10", 10), ("-3", -3), ("010", 10), ("0x1f", 31), ("1_000", 1000)])
def test_yaml_integers(text, expected):
    value = yaml.load(f"x: {text}", Loader=cc.Loader)["x"]
    assert type(value) is int and value == expected


@pytest.mark.parametrize("text", ["1e", "e3", "1.2.3", "3d", "1e-3x", "3:20", "explicit-euler"])
def test_yaml_strings_stay_strings(text):
    assert yaml.load(f"x: {text}", Loader=cc.Loader)["x"] == text


def test_loader_does_not_change_safe_loader():
    assert yaml.safe_load("x: 1e-3")["x"] == "1e-3"  # PyYAML's own behaviour, untouched


def test_file_numbers_resolve_as_floats(tmp_path, plain_scenes):
    path = tmp_path / "run.yaml"
    path.write_text("time:\n  dt: 1e-3\n  t_end: 2\nphysics: {eta_cb: 1.0e-6, eta_b: .5}\n")
    r = resolve(path)
    assert r["time"]["dt"] == 1e-3 and type(r["time"]["dt"]) is float
    assert r["time"]["t_end"] == 2.0 and type(r["time"]["t_end"]) is float
    assert r["physics"]["eta_b"] == 0.5 and r["physics"]["eta_cb"] == 1e-6
    assert r["base_dir"] == str(tmp_path.resolve())


def test_malformed_yaml_names_file_line_and_text(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text("scene: furrow\ntime:\n  dt: 1e-3\n  t_end 5\n")
    with pytest.raises(ConfigError) as info:
        load(path)
    msg = str(info.value)
    assert msg == f"{path}, line 4: malformed YAML: could not find expected ':': '  t_end 5'"


@pytest.mark.parametrize("text, line, shown", [
    ("a: [1, 2\nb: 3\n", 2, "'b: 3'"),
    ("time:\n\tdt: 1\n", 2, "'\\tdt: 1'"),
    ("time:\n  dt: 1\n  dt: 2\n", 3, "'  dt: 2'"),   # a repeated key is refused, not silently overwritten
    ("a: 'open\n", 1, '"a: \'open"'),   # an unclosed quote: the line where it opens
])
def test_malformed_yaml_variants(tmp_path, text, line, shown):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError) as info:
        load(path)
    msg = str(info.value)
    assert msg.startswith(f"{path}, line {line}: malformed YAML: ") and msg.endswith(shown) and "\n" not in msg


def test_unreadable_files(tmp_path):
    with pytest.raises(ConfigError, match=r"^.*nope\.yaml: no such file$"):
        load(tmp_path / "nope.yaml")
    with pytest.raises(ConfigError, match="is a folder"):
        load(tmp_path)
    binary = tmp_path / "bin.yaml"
    binary.write_bytes(b"scene: \xff\xfe\n")
    with pytest.raises(ConfigError, match=r"not a UTF-8 text file \(byte 0xff at offset 7\)"):
        load(binary)
    listing = tmp_path / "list.yaml"
    listing.write_text("- 1\n- 2\n")
    with pytest.raises(ConfigError, match=r"must hold a mapping of sections .* got \[1, 2\]$"):
        load(listing)
    with pytest.raises(ConfigError, match="must be a YAML file path or a mapping, got 3"):
        load(3)


def test_empty_file_is_all_defaults(tmp_path, plain_scenes):
    path = tmp_path / "empty.yaml"
    path.write_text("# nothing\n")
    r = resolve(path)
    expected = {k: v for k, v in cc.defaults().items() if k != "base_dir"}
    assert expected["time"]["integrator"] == "auto" and expected["model"] == "auto"
    expected["time"] = {**expected["time"], "integrator": "rosenbrock2"}  # auto: the 1D model's default
    expected["model"] = "axisymmetric"  # auto: the furrow is axisymmetric
    expected["model_reason"] = r["model_reason"]
    assert r["model_reason"].startswith("auto: scene furrow is axisymmetric")
    assert {k: v for k, v in r.items() if k != "base_dir"} == expected


# --------------------------------------------------------------------------- refusals


REFUSALS = [
    ({"foo": 1}, "foo: unknown key (allowed: scene, model, model_reason, base_dir, mesh, physics, active, time, solver, output)"),
    ({"physics": {"eta_x": 1}}, "physics.eta_x: unknown key (allowed: eta_s, eta_b, eta_cb, friction, shear_rate, fixed_shape)"),
    ({"time": {"limits": {"speed": 1}}},
     "time.limits.speed: unknown key (allowed: grid_mode, residual, fit_condition, triangle_quality, volume_drift)"),
    ({"active": {"rings": [{"position": 30, "width": 2}]}},
     "active.rings[0].width: unknown key (allowed: position, zeta_hat, sigma, p)"),
    ({"time": {"save_every": 2.5}}, "time.save_every: must be an integer, got 2.5"),
    ({"time": {"dt": "fast"}}, "time.dt: must be a number, got 'fast'"),
    ({"time": {"dt": True}}, "time.dt: must be a number, got true"),
    ({"physics": {"fixed_shape": 1}}, "physics.fixed_shape: must be true or false, got 1"),
    ({"physics": None}, "physics: must be a mapping, got null"),
    ({"physics": [1, 2]}, "physics: must be a mapping, got [1, 2]"),
    ({"active": {"seed": 1.5}}, "active.seed: must be an integer or null, got 1.5"),
    ({"time": {"dt": -1e-3}}, "time.dt: must be > 0, got -0.001"),
    ({"time": {"dt": 0}}, "time.dt: must be > 0, got 0"),
    ({"physics": {"eta_cb": -1e-9}}, "physics.eta_cb: must be >= 0, got -1e-09"),
    ({"physics": {"eta_s": 0.0}}, "physics.eta_s: must be > 0, got 0.0"),
    ({"active": {"tilt": 200}}, "active.tilt: must be <= 180, got 200"),
    ({"mesh": {"n_intervals": 4}}, "mesh.n_intervals: must be >= 8, got 4"),
    ({"time": {"save_every": 0}}, "time.save_every: must be >= 1, got 0"),
    ({"time": {"limits": {"residual": 0}}}, "time.limits.residual: must be > 0, got 0"),
    ({"active": {"rings": [{"position": 190}]}}, "active.rings[0].position: must be <= 180, got 190"),
    ({"active": {"rings": [{"zeta_hat": 2}]}}, "active.rings[0].position: required key missing"),
    ({"active": {"modes": [[2, 1]]}}, "active.modes[0]: must be a list of 3 items, got [2, 1]"),
    ({"active": {"modes": [[-1, 0, 1.0]]}}, "active.modes[0][0]: must be >= 0, got -1"),
    ({"active": {"degrees": [2, 2]}}, "active.degrees: must not repeat an item, got [2, 2]"),
    ({"active": {"degrees": [0]}}, "active.degrees[0]: must be >= 1, got 0"),
    ({"scene": "blob"}, "scene: unknown scene 'blob' (choose from sphere-harmonics, furrow, furrow-shear, folds)"),
    ({"time": {"integrator": "rk4"}},
     "time.integrator: unknown integrator 'rk4' (choose from auto, explicit-euler, linearly-implicit, implicit-midpoint, bdf2, rosenbrock2)"),
    ({"model": "1d"}, "model: must be one of auto, 3d, axisymmetric, got '1d'"),
    ({"mesh": {"n_nodes": 100}}, "mesh.n_nodes: must be one of 42, 162, 642, 2562, 10242, 40962, 163842, got 100"),
    ({"solver": {"fit_degree": 5}}, "solver.fit_degree: must be one of auto, 2, 3, 4, got 5"),
    ({"solver": {"method": "magic"}}, "solver.method: must be one of collocation, least-squares, got 'magic'"),
    ({"mesh": {"file": ""}}, "mesh.file: must not be empty, got ''"),
    ({"active": {"axis": [0, 0]}}, "active.axis: must be a list of 3 items, got [0, 0]"),
    # cross-field rules (code, same message style)
    ({"active": {"axis": [0, 0.0, 0]}}, "active.axis: must not be the zero vector, got [0.0, 0.0, 0.0]"),
    ({"active": {"modes": [[2, 0, 0.5], [2, -3, 1.0]]}}, "active.modes[1]: |m| must be <= l, got [2, -3, 1.0]"),
    ({"solver": {"fit_degree": 3}}, "solver.fit_rings: a degree-3 fit (solver.fit_degree) needs fit_rings 2, got 1"),
    ({"output": {"n_shape_samples": 200}}, "output.n_shape_samples: must be odd (the equator is a sample), got 200"),
    ({"time": {"furrow_stop": 1}}, "time.furrow_stop: must be below the initial furrow radius 1 (0 disables it), got 1.0"),
    ({"time": {"dt": 1.0, "t_end": 0.5}}, "time.dt: must be <= time.t_end (0.5), got 1.0"),
    ({"solver": {"max_nodes": 200}}, "solver.max_nodes: must be > mesh.n_intervals (200), got 200"),
    ({"time": {"dt": float("nan")}}, "time.dt: must be a finite number, got nan"),
    ({"time": {"t_end": float("inf")}}, "time.t_end: must be a finite number, got inf"),
    ({"mesh": {"n_nodes": None}}, "mesh.n_nodes: must be an icosphere size 10*4**k+2 (or give mesh.file), got null"),
    ({"mesh": {"n_nodes": 642, "file": "m.vtp"}}, "mesh: give n_nodes or file, not both (got n_nodes 642, file 'm.vtp')"),
]


@pytest.mark.parametrize("config, message", REFUSALS, ids=[m.split(":")[0] + f"-{i}" for i, (_, m) in enumerate(REFUSALS)])
def test_refusals(config, message, plain_scenes):
    with pytest.raises(ConfigError) as info:
        resolve(config)
    assert str(info.value) == message
    assert isinstance(info.value, ValueError)


def test_missing_mesh_file_is_named(tmp_path, plain_scenes):
    with pytest.raises(ConfigError) as info:
        resolve({"mesh": {"file": "meshes/none.vtp"}, "base_dir": str(tmp_path)})
    assert str(info.value) == f"mesh.file: no such file {str(tmp_path / 'meshes' / 'none.vtp')!r}"


def test_mesh_file_relative_to_the_config_folder(tmp_path, plain_scenes):
    (tmp_path / "meshes").mkdir()
    (tmp_path / "meshes" / "cell.vtp").write_text("")
    path = tmp_path / "run.yaml"
    path.write_text("mesh: {file: meshes/cell.vtp}\n")
    r = resolve(path)
    assert r["mesh"] == {"n_nodes": None, "file": "meshes/cell.vtp", "n_intervals": 200,
                         "regularisation": {"method": "none", "strength": 0.5, "every": 1, "flips": False,
                                                           "remesh": False, "remesh_ratio": 1.5,
                                                           "remesh_target": "curvature", "tangential_flow": 0.0}}
    assert cc.mesh_path(r) == tmp_path.resolve() / "meshes" / "cell.vtp"
    assert resolve(r) == r
    assert cc.mesh_path(resolve({})) is None


def test_scene_registry_refusals(monkeypatch):
    install_scenes(monkeypatch, {"furrow": {"models": ("3d", "axisymmetric"), "defaults": {}},
                                 "sphere-harmonics": {"models": ("3d",), "defaults": {"time": {"save_every": 0}}}})
    with pytest.raises(ConfigError, match=r"^scene: scene 'folds' is not available yet \(available: furrow, sphere-harmonics\)$"):
        resolve({"scene": "folds"})
    with pytest.raises(ConfigError, match=r"^model: scene sphere-harmonics has no 'axisymmetric' model \(choose from 3d\)$"):
        resolve({"scene": "sphere-harmonics", "model": "axisymmetric", "time": {"save_every": 1}})
    # a scene's own defaults are checked too
    with pytest.raises(ConfigError, match=r"^time.save_every: must be >= 1, got 0$"):
        resolve({"scene": "sphere-harmonics"})


def test_unregistered_integrator_refused(monkeypatch, plain_scenes):
    module = types.ModuleType("cortex.integrators")
    module.INTEGRATORS = {"explicit-euler": type("E", (), {"models": ("3d", "axisymmetric")}),
                          "implicit-midpoint": type("M", (), {"models": ("3d",)})}
    monkeypatch.setitem(sys.modules, "cortex.integrators", module)
    with pytest.raises(ConfigError, match=r"^time.integrator: integrator 'linearly-implicit' is not available yet "
                                          r"\(available: explicit-euler, implicit-midpoint\)$"):
        resolve({"time": {"integrator": "linearly-implicit"}})
    with pytest.raises(ConfigError, match=r"^time.integrator: 'implicit-midpoint' is not available for the "
                                          r"axisymmetric model \(it supports 3d\)$"):
        resolve({"time": {"integrator": "implicit-midpoint"}, "model": "axisymmetric"})
    assert resolve({"time": {"integrator": "implicit-midpoint"}})["time"]["integrator"] == "implicit-midpoint"


# --------------------------------------------------------------------------- overrides


def test_overrides(plain_scenes):
    base = {"time": {"dt": 1e-3, "t_end": 1.0}}
    out = apply_overrides(base, ["time.dt=5e-4", "active.axis=[1,0,0]", "time.limits.residual=1e-8",
                                 "mesh.file=null", "physics.fixed_shape=true", "scene=furrow"])
    assert out == {"time": {"dt": 5e-4, "t_end": 1.0, "limits": {"residual": 1e-8}}, "active": {"axis": [1, 0, 0]},
                   "mesh": {"file": None}, "physics": {"fixed_shape": True}, "scene": "furrow"}
    assert base == {"time": {"dt": 1e-3, "t_end": 1.0}}  # not mutated
    assert apply_overrides(base, ["time.dt=1e-2", "time.dt=2e-2"])["time"]["dt"] == 2e-2  # in order
    assert apply_overrides(base, ["time={save_every: 3}"])["time"] == {"dt": 1e-3, "t_end": 1.0, "save_every": 3}
    r = resolve(base, overrides=["time.dt=5e-4", "active.axis=[1,0,0]"])
    assert r["time"]["dt"] == 5e-4 and r["active"]["axis"] == [1.0, 0.0, 0.0]


def test_overrides_win_over_the_file(tmp_path, plain_scenes):
    path = tmp_path / "run.yaml"
    path.write_text("time: {dt: 1e-3}\n")
    assert resolve(path, ["time.dt=2.5e-4"])["time"]["dt"] == 2.5e-4


@pytest.mark.parametrize("item, message", [
    ("physic.eta_s=1", "physic: unknown key (allowed: scene, model, model_reason, base_dir, mesh, physics, active, time, solver, output)"),
    ("physics.eta_x=1", "physics.eta_x: unknown key (allowed: eta_s, eta_b, eta_cb, friction, shear_rate, fixed_shape)"),
    ("active.axis.0=1", "active.axis.0: active.axis is a value, not a section (set it whole, e.g. active.axis=...)"),
    ("time.dt", "--set 'time.dt': expected section.key=value, e.g. time.dt=5e-4"),
    ("time..dt=1", "--set 'time..dt=1': expected section.key=value, e.g. time.dt=5e-4"),
    ("active.axis=[1, 0", "active.axis: cannot read the value '[1, 0' as YAML (expected ',' or ']', but got '<stream end>')"),
])
def test_override_refusals(item, message, plain_scenes):
    with pytest.raises(ConfigError) as info:
        resolve({}, overrides=[item])
    assert str(info.value) == message


def test_override_values_are_checked(plain_scenes):
    with pytest.raises(ConfigError, match=r"^time.dt: must be > 0, got -0.001$"):
        resolve({}, ["time.dt=-1e-3"])
    with pytest.raises(ConfigError, match=r"^time.save_every: must be an integer, got 'ten'$"):
        resolve({}, ["time.save_every=ten"])


# --------------------------------------------------------------------------- resolution order


def test_defaults_resolution_order(monkeypatch, tmp_path):
    install_scenes(monkeypatch, {
        "furrow": {"defaults": {"time": {"t_end": 2.0, "dt": 0.01}, "active": {"zeta_hat": 3.0, "axis": [1, 0, 0]}}},
        "folds": {"defaults": {"active": {"zeta_hat": 4.0}}},
    })
    path = tmp_path / "run.yaml"
    path.write_text("time: {dt: 0.005}\nactive: {axis: [0, 1, 0]}\n")
    r = resolve(path, ["time.save_every=4"])
    assert r["time"]["dt"] == 0.005           # the user's value over the scene's
    assert r["time"]["t_end"] == 2.0          # the scene's over the schema's
    assert r["time"]["furrow_stop"] == 0.3    # the schema's
    assert r["time"]["save_every"] == 4       # the override over everything
    assert r["active"]["zeta_hat"] == 3.0 and r["active"]["axis"] == [0.0, 1.0, 0.0]  # lists are replaced whole
    assert resolve({"scene": "folds"})["active"]["zeta_hat"] == 4.0
    assert resolve({"scene": "folds"})["time"]["t_end"] == 5.0


def test_ring_defaults_come_from_the_active_section(plain_scenes):
    r = resolve({"scene": "folds", "active": {"zeta_hat": 2.0, "sigma": 5, "rings": [{"position": 60}, {"position": 120, "p": 4}]}})
    assert r["active"]["rings"] == [{"position": 60.0, "zeta_hat": 2.0, "sigma": 5.0, "p": 2.0},
                                    {"position": 120.0, "zeta_hat": 2.0, "sigma": 5.0, "p": 4.0}]


def test_resolved_types_and_order(plain_scenes):
    r = resolve({"time": {"save_every": 10.0, "dt": 1, "t_end": 5}, "active": {"axis": (0, 1, 0), "modes": [[2.0, 1, 1]]}})
    assert type(r["time"]["save_every"]) is int and type(r["time"]["dt"]) is float
    assert r["active"]["axis"] == [0.0, 1.0, 0.0] and all(type(x) is float for x in r["active"]["axis"])
    assert r["active"]["modes"] == [[2, 1, 1.0]] and [type(x) for x in r["active"]["modes"][0]] == [int, int, float]
    assert list(r) == list(cc.schema()["properties"])
    assert list(r["time"]) == list(cc.schema()["properties"]["time"]["properties"])


def test_numpy_values_are_accepted(plain_scenes):
    r = resolve({"time": {"dt": np.float64(2e-3), "save_every": np.int64(5)}, "active": {"axis": np.array([0, 0, 2])},
                 "physics": {"fixed_shape": np.bool_(True)}})
    assert r["time"]["dt"] == 2e-3 and type(r["time"]["dt"]) is float
    assert r["time"]["save_every"] == 5 and type(r["time"]["save_every"]) is int
    assert r["active"]["axis"] == [0.0, 0.0, 2.0] and r["physics"]["fixed_shape"] is True


def test_resolve_is_idempotent_and_yaml_round_trips(tmp_path, plain_scenes):
    r = resolve({"scene": "folds", "time": {"dt": 5e-4}, "active": {"rings": [{"position": 45}], "modes": [[3, -2, 0.25]]}})
    assert resolve(r) == r
    path = tmp_path / "again.yaml"
    path.write_text(to_yaml(r))
    again = resolve(path)
    assert again == r and config_hash(again) == config_hash(r)
    assert "base_dir" not in to_yaml(r, base_dir=False)


# --------------------------------------------------------------------------- hash


def reordered(node):
    if isinstance(node, dict):
        return {k: reordered(node[k]) for k in reversed(list(node))}
    return node


def test_hash_is_stable_under_key_order_and_base_dir(tmp_path, plain_scenes):
    r = resolve({"time": {"dt": 5e-4}})
    h = config_hash(r)
    assert len(h) == 64 and int(h, 16) >= 0
    assert config_hash(reordered(r)) == h
    assert config_hash(resolve(reordered({"time": {"dt": 5e-4}}))) == h
    other = dict(r, base_dir=str(tmp_path))
    assert config_hash(other) == h
    assert config_hash(resolve({"time": {"dt": 5e-4, "t_end": 5}})) == h  # 5 and 5.0 are the same value
    assert config_hash(dict(r, model_reason="another reason")) == h  # derived, not hashed
    canonical = json.dumps({k: v for k, v in r.items() if k not in ("base_dir", "model_reason")}, sort_keys=True,
                           separators=(",", ":"))
    import hashlib
    assert h == hashlib.sha256(canonical.encode()).hexdigest()


def test_hash_changes_with_every_value(plain_scenes):
    r = resolve({})
    seen = {config_hash(r)}
    count = 0
    for path, value in leaves(r):
        if path in (("base_dir",), ("model_reason",)):
            continue
        changed = copy.deepcopy(r)
        node = changed
        for key in path[:-1]:
            node = node[key]
        if isinstance(value, bool):
            node[path[-1]] = not value
        elif isinstance(value, (int, float)):
            node[path[-1]] = value + 1
        elif isinstance(value, str):
            node[path[-1]] = value + "x"
        elif value is None:
            node[path[-1]] = 0
        else:
            node[path[-1]] = value + [0.0]
        h = config_hash(changed)
        assert h not in seen, path
        seen.add(h)
        count += 1
    assert count == 2 + 11 + 6 + 10 + 13 + 8 + 4  # every leaf but base_dir: top, mesh, physics, active, time, solver, output


@pytest.mark.parametrize("text", ['time: {integrator: "\\U99999999"}', 'scene: "\\U0011ffff"', "[" * 5000])
def test_yaml_that_breaks_the_scanner_is_a_config_error(tmp_path, text):
    """Found by the fuzz test: PyYAML's scanner raises OverflowError/ValueError (not YAMLError) on
    out-of-range escapes; they are refused in one line like any malformed YAML."""
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=r"^.*bad\.yaml.*: malformed YAML: ") as info:
        resolve(path)
    assert "\n" not in str(info.value)
