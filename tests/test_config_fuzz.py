"""Property-based fuzzing of run configs (hypothesis): a valid config mutated at random (keys
dropped, renamed or added, values replaced by random values of any type, the YAML text
corrupted, random --set overrides) either resolves to a complete valid config or raises
ConfigError with a one-line message — never another exception.

Run with ``--hypothesis-show-statistics`` to see the number of cases and their outcomes.
"""

import copy
import shutil
import sys
import tempfile
import types
from pathlib import Path

import jsonschema
import pytest
import yaml

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, event, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from cortex import config as cc  # noqa: E402
from cortex.config import ConfigError  # noqa: E402

SCENE_NAMES = ["sphere-harmonics", "furrow", "furrow-shear", "folds"]
FUZZ = settings(deadline=None, max_examples=200, suppress_health_check=[HealthCheck.too_slow])


@pytest.fixture(scope="module", autouse=True)
def plain_scenes():
    """Every scene of the enum without defaults, so the outcome depends on the config only."""
    module = types.ModuleType("cortex.scenes")
    module.SCENES = {name: {"defaults": {}} for name in SCENE_NAMES}
    saved = sys.modules.get("cortex.scenes")
    sys.modules["cortex.scenes"] = module
    yield
    if saved is None:
        del sys.modules["cortex.scenes"]
    else:
        sys.modules["cortex.scenes"] = saved


@pytest.fixture(scope="module")
def folder():
    path = Path(tempfile.mkdtemp(prefix="cortex-fuzz-"))
    yield path
    shutil.rmtree(path, ignore_errors=True)


def _schema_values():
    """Values that are valid somewhere in the schema (enum members, defaults), to reach deep rules."""
    out = set()

    def walk(node):
        if isinstance(node, dict):
            for value in node.get("enum", []):
                if value is not None:
                    out.add(value)
            default = node.get("default")
            if isinstance(default, (int, float, str)) and not isinstance(default, bool):
                out.add(default)
            for sub in node.values():
                walk(sub)
        elif isinstance(node, list):
            for sub in node:
                walk(sub)

    walk(cc.schema())
    return sorted(out, key=repr)


SCALARS = (st.none() | st.booleans() | st.integers(-10**6, 10**6) | st.integers()
           | st.floats(allow_nan=True, allow_infinity=True) | st.floats(-1e3, 1e3) | st.text(max_size=12)
           | st.sampled_from(_schema_values()))
VALUES = st.recursive(SCALARS, lambda inner: st.lists(inner, max_size=4) | st.dictionaries(
    st.text(max_size=8) | st.sampled_from(["position", "zeta_hat", "sigma", "p", "dt", "n_nodes"]), inner, max_size=3),
    max_leaves=8)
KEYS = st.text(max_size=10) | st.integers(-3, 3) | st.sampled_from(["eta_x", "dt", "rings", "limits", "file"])


def paths(node, prefix=()):
    """Every (path) into a nested dict/list config, the root excluded."""
    if isinstance(node, dict):
        for key, value in node.items():
            yield prefix + (key,)
            yield from paths(value, prefix + (key,))
    elif isinstance(node, list):
        for i, value in enumerate(node):
            yield prefix + (i,)
            yield from paths(value, prefix + (i,))


def parent_of(cfg, path):
    node = cfg
    for key in path[:-1]:
        node = node[key]
    return node


def mutate(data, cfg):
    for _ in range(data.draw(st.integers(1, 4), label="n_mutations")):
        options = list(paths(cfg))
        if not options:
            cfg[data.draw(KEYS, label="new top key")] = data.draw(VALUES)
            continue
        path = data.draw(st.sampled_from(options), label="path")
        parent = parent_of(cfg, path)
        op = data.draw(st.sampled_from(["drop", "rename", "replace", "add", "nudge"]), label="op")
        event(f"mutation: {op}")
        key = path[-1]
        if op == "drop":
            del parent[key]
        elif op == "rename" and isinstance(parent, dict):
            parent[data.draw(KEYS, label="new name")] = parent.pop(key)
        elif op == "add" and isinstance(parent, dict):
            parent[data.draw(KEYS, label="added key")] = data.draw(VALUES, label="added value")
        elif op == "nudge" and isinstance(parent[key], (int, float)) and not isinstance(parent[key], bool):
            parent[key] = parent[key] * data.draw(st.sampled_from([-1, 0, 0.5, 1.5, 2, 1e6, 1e-9]), label="factor")
        else:
            parent[key] = data.draw(VALUES, label="value")
    return cfg


def check_outcome(source, overrides=None):
    try:
        resolved = cc.resolve(source, overrides)
    except ConfigError as exc:
        message = str(exc)
        assert message and "\n" not in message and ": " in message, repr(message)
        assert "Traceback" not in message
        event("outcome: ConfigError")
        return
    event("outcome: resolved")
    jsonschema.Draft202012Validator(cc.schema()).validate(resolved)
    assert list(resolved) == list(cc.schema()["properties"])
    assert len(cc.config_hash(resolved)) == 64
    assert cc.resolve(cc.loads(cc.to_yaml(resolved))) == resolved


def start(data):
    full = copy.deepcopy(cc.resolve({}))
    del full["base_dir"]
    kind = data.draw(st.sampled_from(["full", "partial", "empty"]), label="start")
    if kind == "partial":
        keep = data.draw(st.sets(st.sampled_from(sorted(full))), label="sections kept")
        return {k: v for k, v in full.items() if k in keep}
    return {} if kind == "empty" else full


@FUZZ
@given(data=st.data())
def test_fuzz_mutated_dict_configs(data):
    check_outcome(mutate(data, start(data)))


@FUZZ
@given(data=st.data())
def test_fuzz_mutated_yaml_files(data, folder):
    text = yaml.safe_dump(mutate(data, start(data)), sort_keys=False, allow_unicode=True)
    for _ in range(data.draw(st.integers(0, 3), label="n_edits")):
        pos = data.draw(st.integers(0, len(text)), label="position")
        edit = data.draw(st.sampled_from(["delete", "insert"]), label="edit")
        event(f"edit: {edit}")
        if edit == "delete":
            text = text[:pos] + text[pos + 1:]
        else:
            text = text[:pos] + data.draw(st.sampled_from(list(":-[]{}#&*!|>'\"%@`\t\n ,.e0")) | st.text(max_size=2),
                                          label="inserted") + text[pos:]
    path = folder / "fuzz.yaml"
    path.write_text(text, encoding="utf-8", errors="surrogatepass")
    check_outcome(path)


OVERRIDE_KEYS = [".".join(p) for p in [("scene",), ("model",), ("mesh", "n_nodes"), ("mesh", "file"), ("time", "dt"),
                                       ("time", "limits", "residual"), ("active", "axis"), ("active", "rings"),
                                       ("solver", "fit_degree"), ("output", "n_shape_samples"), ("time",), ("nope", "x")]]


@FUZZ
@given(data=st.data())
def test_fuzz_overrides(data):
    items = data.draw(st.lists(
        st.builds(lambda k, v: f"{k}={v}", st.sampled_from(OVERRIDE_KEYS) | st.text(max_size=10),
                  st.text(max_size=12) | st.builds(lambda v: yaml.safe_dump(v, default_flow_style=True).strip(), VALUES))
        | st.text(max_size=15), max_size=4), label="overrides")
    check_outcome(start(data), items)
