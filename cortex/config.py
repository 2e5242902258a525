"""Run configurations: read, override, resolve against the schema, hash.

The schema ``cortex/schemas/run.yaml`` (JSON Schema draft 2020-12, package data) is the one
source of the keys, types, ranges, enums and defaults of a run; :func:`resolve` turns a YAML
file or a dict into the complete config that ``cortex.simulation.run`` takes:

1. the schema's defaults, then
2. the scene's own defaults (``cortex.scenes.SCENES[scene]["defaults"]``, a partial config), then
3. the user's values (the file or dict), then
4. the ``--set section.key=value`` overrides;

checked at every level (unknown keys, types, ranges, enums) and by the cross-field rules the
schema cannot express (:func:`_check_combinations`). Integer-valued keys come out as ``int``,
other numbers as ``float``, so that equal configs have equal hashes.

``base_dir``: the resolved config records, under its top-level key ``base_dir``, the absolute
folder that relative paths (``mesh.file``) are read from: the config file's folder, or the
current folder for a dict (a ``base_dir`` the user gives wins; relative to that folder). It is
not part of :func:`config_hash`; :func:`mesh_path` joins it with ``mesh.file``.

Every refusal raises :class:`ConfigError` (a ``ValueError``) with one line naming the key path
and the value, e.g. ``time.dt: must be > 0, got -0.001``.

Progress callback contract (``progress=`` of ``cortex.simulation.run`` / ``cortex.simulate``):
the simulation calls ``progress(info)`` after every step with a dict holding at least the keys
of :data:`PROGRESS_FIELDS` (more keys are allowed). The callback must return quickly; the
command line's progress bar is one.

>>> cfg = resolve({"scene": "furrow", "time": {"dt": 5e-4}}, overrides=["mesh.n_nodes=162"])
>>> cfg["time"]["dt"], cfg["mesh"]["n_nodes"], cfg["physics"]["eta_b"]
(0.0005, 162, 1.0)
>>> resolve({"time": {"dt": -1e-3}})
Traceback (most recent call last):
...
cortex.config.ConfigError: time.dt: must be > 0, got -0.001
"""

from __future__ import annotations

import copy
import functools
import hashlib
import importlib
import importlib.util
import json
import math
import os
import re
import sys
from importlib import resources
from pathlib import Path
from typing import Any, Iterable, Mapping

import yaml

__all__ = ["ConfigError", "Loader", "PROGRESS_FIELDS", "schema", "defaults", "load", "loads",
           "apply_overrides", "resolve", "choose_model", "choose_fit", "model_keys", "config_hash", "to_yaml", "mesh_path"]

#: Top-level keys of a resolved config that are not part of :func:`config_hash` (where to read
#: files from; why ``model`` has its value, derived from the hashed keys and the user's input).
UNHASHED = ("base_dir", "model_reason")

#: Keys every ``progress(info)`` call of the simulation layer provides (after every step).
PROGRESS_FIELDS = {
    "step": "index of the step just recorded (int; 0 is the flow on the initial shape)",
    "time": "simulated time of that step [t_a]",
    "t_end": "the run's final time, time.t_end [t_a]",
    "furrow_radius": "furrow radius at that step [R] (NaN where undefined)",
    "step_wall_time": "wall time of that step [s]",
}


class ConfigError(ValueError):
    """A refused run configuration; the message is one line naming the key path and the value."""


# --------------------------------------------------------------------------- YAML

_FLOAT = re.compile(r"""^(?:
      [-+]?[0-9][0-9_]*(?:\.[0-9_]*)?[eE][-+]?[0-9]+    # 1e-3  1.0e-6  -2e+3  1.e5
    | [-+]?(?:[0-9][0-9_]*)?\.[0-9_]+(?:[eE][-+]?[0-9]+)?  # .5  -0.25  1.5e3
    | [-+]?[0-9][0-9_]*\.                                # 1.
    | [-+]?\.(?:inf|Inf|INF)
    | \.(?:nan|NaN|NAN)
    )$""", re.X)
_FLOAT_TAG = "tag:yaml.org,2002:float"
_MERGE_TAG = "tag:yaml.org,2002:merge"


class Loader(yaml.SafeLoader):
    """PyYAML's SafeLoader, except that every YAML 1.2 float (``1e-3``, ``1.0e-6``, ``.5``,
    ``-2e+3``) is a float (SafeLoader reads ``1e-3`` as a string) and a key repeated in one
    mapping is an error (SafeLoader keeps the last silently)."""

    def construct_mapping(self, node, deep=False):
        if isinstance(node, yaml.MappingNode):
            seen = set()
            for key_node, _ in node.value:
                if key_node.tag == _MERGE_TAG or not isinstance(key_node, yaml.ScalarNode):
                    continue
                key = self.construct_object(key_node, deep=True)
                try:
                    duplicate = key in seen
                    seen.add(key)
                except TypeError:
                    continue
                if duplicate:
                    raise yaml.constructor.ConstructorError(
                        None, None, f"duplicate key {key!r}", key_node.start_mark)
        return super().construct_mapping(node, deep=deep)


Loader.yaml_implicit_resolvers = {
    first: [(tag, regexp) for tag, regexp in resolvers if tag != _FLOAT_TAG]
    for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()
}
Loader.add_implicit_resolver(_FLOAT_TAG, _FLOAT, list("-+0123456789."))


def _construct_int(loader, node):
    """YAML 1.2 integers: ``010`` is ten (YAML 1.1 reads octal 8), ``0o17``/``0x1f`` as written."""
    text = loader.construct_scalar(node).replace("_", "")
    sign = -1 if text[:1] == "-" else 1
    text = text.lstrip("+-")
    if text[:2] in ("0x", "0X"):
        return sign * int(text[2:], 16)
    if text[:2] in ("0o", "0O"):
        return sign * int(text[2:], 8)
    return sign * int(text, 10)


_INT_TAG = "tag:yaml.org,2002:int"
_INT = re.compile(r"^(?:[-+]?[0-9][0-9_]*|0[xX][0-9a-fA-F_]+|0[oO][0-7_]+)$")
Loader.yaml_implicit_resolvers = {
    first: [(tag, regexp) for tag, regexp in resolvers if tag != _INT_TAG]
    for first, resolvers in Loader.yaml_implicit_resolvers.items()
}
Loader.add_implicit_resolver(_INT_TAG, _INT, list("-+0123456789"))
Loader.add_constructor(_INT_TAG, _construct_int)


def _yaml_error(exc: yaml.YAMLError, text: str, source: str) -> ConfigError:
    """One line: the source, the line number, the problem and that line's text."""
    lines = text.splitlines()
    mark = getattr(exc, "problem_mark", None) or getattr(exc, "context_mark", None)
    context = getattr(exc, "context_mark", None)
    if context is not None and mark is not None and (mark.line >= len(lines) or not lines[mark.line].strip()):
        mark = context  # "could not find expected ':'" is reported where the next token starts
    problem = getattr(exc, "problem", None) or getattr(exc, "context", None) or str(exc)
    problem = _one_line(str(problem))
    if mark is None:
        return ConfigError(f"{source}: malformed YAML: {problem}")
    shown = repr(lines[mark.line]) if mark.line < len(lines) else "(end of file)"
    return ConfigError(f"{source}, line {mark.line + 1}: malformed YAML: {problem}: {shown}")


def loads(text: str, source: str = "<string>") -> Any:
    """Parse YAML text with :class:`Loader`; a syntax error is a ConfigError naming ``source``,
    the line and its text. An empty document is ``{}``."""
    try:
        data = yaml.load(text, Loader=Loader)
    except yaml.YAMLError as exc:
        raise _yaml_error(exc, text, source) from None
    except (ValueError, OverflowError) as exc:  # PyYAML's scanner on an out-of-range escape such as "\U99999999"
        raise ConfigError(f"{source}: malformed YAML: invalid escape sequence in a quoted string "
                          f"({_one_line(str(exc))})") from None
    except RecursionError:
        raise ConfigError(f"{source}: malformed YAML: nested too deeply") from None
    return {} if data is None else data


def load(path_or_dict) -> dict:
    """The user's config, unresolved: a YAML file (str or path-like) or a mapping (deep-copied).

    Raises ConfigError for an unreadable file (its path), malformed YAML (file, line, text) or a
    document that is not a mapping. See :func:`resolve` for the complete, checked config.
    """
    if isinstance(path_or_dict, Mapping):
        return _plain(copy.deepcopy(dict(path_or_dict)))
    if not isinstance(path_or_dict, (str, os.PathLike)):
        raise ConfigError(f"config: must be a YAML file path or a mapping, got {_show(path_or_dict)}")
    path = os.fspath(path_or_dict)
    try:
        raw = Path(path).read_bytes()
    except FileNotFoundError:
        raise ConfigError(f"{path}: no such file") from None
    except IsADirectoryError:
        raise ConfigError(f"{path}: is a folder, not a config file") from None
    except PermissionError:
        raise ConfigError(f"{path}: cannot read the file (permission denied)") from None
    except (OSError, ValueError) as exc:
        raise ConfigError(f"{path}: cannot read the file ({_one_line(getattr(exc, 'strerror', None) or str(exc))})") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{path}: not a UTF-8 text file (byte {raw[exc.start]:#04x} at offset {exc.start})") from None
    data = loads(text, source=path)
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: must hold a mapping of sections (scene: ..., time: {{...}}), got {_show(data)}")
    return _plain(data)


# --------------------------------------------------------------------------- schema


@functools.lru_cache(maxsize=1)
def _schema() -> dict:
    text = resources.files("cortex").joinpath("schemas", "run.yaml").read_text(encoding="utf-8")
    return yaml.load(text, Loader=Loader)


def schema() -> dict:
    """The run schema (a deep copy of ``cortex/schemas/run.yaml``)."""
    return copy.deepcopy(_schema())


@functools.lru_cache(maxsize=1)
def _validator():
    import jsonschema

    return jsonschema.Draft202012Validator(_schema())


def _defaults_of(node: dict):
    if "properties" in node:
        out = {}
        for key, sub in node["properties"].items():
            value = _defaults_of(sub)
            if value is not _NONE:
                out[key] = value
        return out
    return copy.deepcopy(node["default"]) if "default" in node else _NONE


_NONE = object()


def defaults() -> dict:
    """The schema's defaults as a complete config (before scene defaults; ``base_dir`` null)."""
    return _defaults_of(_schema())


# --------------------------------------------------------------------------- messages


_BARE_KEY = re.compile(r"^[A-Za-z0-9_\-]+$")


def _key(key) -> str:
    return key if isinstance(key, str) and _BARE_KEY.match(key) else repr(key)


def _join(path: Iterable, key=None) -> str:
    """Key path ``time.limits.residual`` / ``active.rings[0].position``; empty: ``config``."""
    parts = list(path) + ([] if key is None else [key])
    out = ""
    for part in parts:
        if isinstance(part, int) and not isinstance(part, bool):
            out += f"[{part}]"
        else:
            out += ("." if out else "") + _key(part)
    return out or "config"


def _one_line(text: str) -> str:
    return "; ".join(line.strip() for line in str(text).splitlines() if line.strip())


def _show(value, limit: int = 80) -> str:
    """A value as the user would write it, on one line."""
    if value is None:
        text = "null"
    elif isinstance(value, bool):
        text = "true" if value else "false"
    elif isinstance(value, (int, float)):
        text = repr(value)
    elif isinstance(value, str):
        text = repr(value)
    elif isinstance(value, (dict, list)):
        try:
            text = json.dumps(value, default=repr, ensure_ascii=False, allow_nan=True)
        except (TypeError, ValueError, RecursionError):
            text = repr(value)
    else:
        text = repr(value)
    text = _one_line(text) if "\n" in text else text
    return text if len(text) <= limit else text[: limit - 3] + "..."


_TYPE_NAMES = {"number": "a number", "integer": "an integer", "string": "a string", "boolean": "true or false",
               "array": "a list", "object": "a mapping", "null": "null"}


def _message(error) -> str:
    """One line for a jsonschema error: the key path, the rule, the value."""
    path = list(error.absolute_path)
    where = _join(path)
    rule, limit, value, node = error.validator, error.validator_value, error.instance, error.schema
    if rule == "additionalProperties":
        allowed = list(node.get("properties", {}))
        extra = [k for k in value if k not in allowed]
        key = _key(extra[0])
        return f"{_join(path) + '.' + key if path else key}: unknown key (allowed: {', '.join(allowed)})"
    if rule == "type":
        names = [_TYPE_NAMES.get(t, t) for t in (limit if isinstance(limit, list) else [limit])]
        return f"{where}: must be {' or '.join(names)}, got {_show(value)}"
    if rule == "enum":
        choices = ", ".join(_show(c) if not isinstance(c, str) else c for c in limit if c is not None)
        if where == "scene":
            return f"scene: unknown scene {_show(value)} (choose from {choices})"
        if where == "time.integrator":
            return f"time.integrator: unknown integrator {_show(value)} (choose from {choices})"
        return f"{where}: must be one of {choices}, got {_show(value)}"
    ops = {"minimum": ">=", "exclusiveMinimum": ">", "maximum": "<=", "exclusiveMaximum": "<"}
    if rule in ops:
        return f"{where}: must be {ops[rule]} {_show(limit)}, got {_show(value)}"
    if rule in ("minItems", "maxItems"):
        if node.get("minItems") == node.get("maxItems"):
            return f"{where}: must be a list of {limit} items, got {_show(value)}"
        bound = "at least" if rule == "minItems" else "at most"
        return f"{where}: must have {bound} {limit} item{'s' if limit != 1 else ''}, got {_show(value)}"
    if rule == "uniqueItems":
        return f"{where}: must not repeat an item, got {_show(value)}"
    if rule == "required":
        missing = [k for k in limit if k not in value]
        return f"{_join(path, missing[0] if missing else '?')}: required key missing"
    if rule == "minLength":
        return f"{where}: must not be empty, got {_show(value)}"
    return f"{where}: {_one_line(error.message)}"


def _check_schema(instance) -> None:
    """The first schema violation as a ConfigError (first in schema order)."""
    for error in _validator().iter_errors(instance):
        raise ConfigError(_message(error))


# --------------------------------------------------------------------------- normalisation


def _plain(value):
    """numpy scalars/arrays -> Python numbers/lists, tuples -> lists (jsonschema types)."""
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if type(value).__module__ == "numpy":
        if hasattr(value, "tolist"):
            return _plain(value.tolist())
    return value


def _normalise(node: dict, value, path: list):
    """Integer keys as int, other numbers as float (finite) in a schema-valid instance."""
    types = node.get("type", [])
    types = types if isinstance(types, list) else [types]
    if isinstance(value, bool) or value is None or isinstance(value, str):
        return value
    if isinstance(value, (int, float)):
        if "integer" in types:
            if isinstance(value, float):
                if not math.isfinite(value):
                    raise ConfigError(f"{_join(path)}: must be an integer, got {_show(value)}")
                return int(value)
            return value
        try:
            x = float(value)
        except OverflowError:
            x = math.inf
        if not math.isfinite(x):
            raise ConfigError(f"{_join(path)}: must be a finite number, got {_show(value)}")
        return x
    if isinstance(value, dict):
        props = node.get("properties", {})
        return {k: _normalise(props.get(k, {}), v, path + [k]) for k, v in value.items()}
    if isinstance(value, list):
        prefix = node.get("prefixItems", [])
        items = node.get("items", {})
        return [_normalise(prefix[i] if i < len(prefix) else items, v, path + [i]) for i, v in enumerate(value)]
    return value


def _merge(base: dict, extra: Mapping) -> dict:
    """Deep merge: mappings merged key by key, anything else (lists too) replaced."""
    out = dict(base)
    for key, value in extra.items():
        if isinstance(value, Mapping) and isinstance(out.get(key), dict):
            out[key] = _merge(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


# --------------------------------------------------------------------------- overrides


def _parse_value(text: str, key: str):
    try:
        return yaml.load(text, Loader=Loader)
    except yaml.YAMLError as exc:
        problem = _one_line(getattr(exc, "problem", None) or str(exc))
        raise ConfigError(f"{key}: cannot read the value {text!r} as YAML ({problem})") from None


def apply_overrides(config: Mapping, overrides: Iterable[str] | None) -> dict:
    """A copy of ``config`` with ``section.key=value`` items applied in order.

    The key path must exist in the schema (``time.limits.residual`` included); the value is
    read as YAML (``5e-4`` a float, ``[1, 0, 0]`` a list, ``null``, ``true``); its type and
    range are checked by :func:`resolve`.

    >>> apply_overrides({"time": {"dt": 1e-3}}, ["time.dt=5e-4", "active.axis=[1, 0, 0]"])
    {'time': {'dt': 0.0005}, 'active': {'axis': [1, 0, 0]}}
    """
    if not isinstance(config, Mapping):
        raise ConfigError(f"config: must be a mapping, got {_show(config)}")
    out = copy.deepcopy(dict(config))
    if overrides is None:
        return out
    if isinstance(overrides, str):
        overrides = [overrides]
    root = _schema()
    for item in overrides:
        if not isinstance(item, str) or "=" not in item:
            raise ConfigError(f"--set {_show(item)}: expected section.key=value, e.g. time.dt=5e-4")
        key, _, text = item.partition("=")
        parts = key.strip().split(".")
        if not all(parts):
            raise ConfigError(f"--set {_show(item)}: expected section.key=value, e.g. time.dt=5e-4")
        node = root
        for i, part in enumerate(parts):
            props = node.get("properties")
            if props is None:
                where = ".".join(parts[:i])
                raise ConfigError(f"{key.strip()}: {where} is a value, not a section (set it whole, e.g. {where}=...)")
            if part not in props:
                raise ConfigError(f"{_join(parts[:i], part)}: unknown key (allowed: {', '.join(props)})")
            node = props[part]
        value = _parse_value(text, key.strip())
        target = out
        for i, part in enumerate(parts[:-1]):
            sub = target.get(part)
            if sub is None:
                sub = target[part] = {}
            elif not isinstance(sub, dict):
                raise ConfigError(f"{_join(parts[:i + 1])}: must be a mapping, got {_show(sub)}")
            target = sub
        last = parts[-1]
        if isinstance(value, dict) and isinstance(target.get(last), dict):
            target[last] = _merge(target[last], value)
        else:
            target[last] = value
    return out


# --------------------------------------------------------------------------- registries


def _registry(module: str, name: str):
    """``cortex.<module>.<name>`` or None while that module does not exist."""
    full = f"cortex.{module}"
    if full not in sys.modules and importlib.util.find_spec(full) is None:
        return None
    return getattr(importlib.import_module(full), name)


def _scene_defaults(scene: str) -> dict:
    scenes = _registry("scenes", "SCENES")
    if scenes is None:
        return {}
    if scene not in scenes:
        raise ConfigError(f"scene: scene {scene!r} is not available yet (available: {', '.join(scenes)})")
    entry = scenes[scene]
    out = entry.get("defaults", {}) if isinstance(entry, Mapping) else getattr(entry, "defaults", {})
    return _plain(copy.deepcopy(dict(out or {})))


def _scene_models(scene: str):
    scenes = _registry("scenes", "SCENES")
    if scenes is None or scene not in scenes:
        return None
    entry = scenes[scene]
    return entry.get("models") if isinstance(entry, Mapping) else getattr(entry, "models", None)


# --------------------------------------------------------------------------- resolve


def resolve(config, overrides: Iterable[str] | None = None) -> dict:
    """The complete, checked run config (see the module docstring for the order of defaults).

    Parameters
    ----------
    config : str, path-like or mapping
        A YAML file or a (partial) config; a resolved config resolves to itself.
    overrides : list of ``"section.key=value"`` strings, optional

    Returns
    -------
    dict in schema order, every key present, ``base_dir`` an absolute folder.

    Raises
    ------
    ConfigError (ValueError), one line naming the key path and the value.
    """
    is_file = not isinstance(config, Mapping)
    user = load(config)
    folder = Path(os.fspath(config)).resolve().parent if is_file else Path.cwd()
    user = apply_overrides(user, overrides)
    _check_schema(user)  # the user's own values first: messages about what they wrote

    mesh = user.get("mesh") or {}
    if mesh.get("file") is not None and mesh.get("n_nodes") is not None:
        raise ConfigError(f"mesh: give n_nodes or file, not both (got n_nodes {_show(mesh['n_nodes'])}, "
                          f"file {_show(mesh['file'])})")

    scene = user.get("scene", _schema()["properties"]["scene"]["default"])
    resolved = _merge(_merge(defaults(), _scene_defaults(scene)), user)
    _check_schema(resolved)  # the scene's defaults too
    resolved = _normalise(_schema(), resolved, [])
    if "dt" not in (user.get("time") or {}) and resolved["time"]["dt"] > resolved["time"]["t_end"]:
        resolved["time"]["dt"] = resolved["time"]["t_end"]  # a default step longer than the whole run
    if resolved["model"] == "auto":
        resolved["model"], resolved["model_reason"] = choose_model(resolved, user)
    else:
        if user.get("model_reason") is None:
            resolved["model_reason"] = "given"
        # the model was asked for: a key of the other model is ignored, with a warning (sweeps share
        # one base config between the models); a resolved config holds every key, so only a value
        # other than the default is worth one
        ignored = _other_model_keys(user, resolved["model"],
                                    _normalise(_schema(), _merge(defaults(), _scene_defaults(scene)), []))
        if ignored:
            import warnings

            warnings.warn(f"model is {resolved['model']}: {', '.join(ignored)} ignored (read only by the "
                          f"{_other(resolved['model'])} model)", UserWarning, stacklevel=2)
    if resolved["solver"]["fit_degree"] == "auto":
        resolved["solver"]["fit_degree"], resolved["solver"]["fit_rings"] = choose_fit(resolved, user)
    if resolved["time"]["integrator"] == "auto":
        from cortex.integrators import default_for

        resolved["time"]["integrator"] = default_for(resolved["model"], bool(resolved["physics"]["fixed_shape"]))

    base = resolved.get("base_dir")
    resolved["base_dir"] = str((folder / base).resolve() if base is not None else folder)
    if resolved["mesh"]["file"] is not None:
        resolved["mesh"]["n_nodes"] = None
    _check_combinations(resolved)
    return resolved


# --------------------------------------------------------------------------- model: auto


@functools.lru_cache(maxsize=1)
def _model_keys() -> dict:
    out: dict = {}

    def walk(node, path):
        for key, sub in (node.get("properties") or {}).items():
            if "x-model" in sub:
                out.setdefault(sub["x-model"], []).append(".".join(path + [key]))
            walk(sub, path + [key])

    walk(_schema(), [])
    return {model: tuple(keys) for model, keys in out.items()}


def model_keys() -> dict:
    """{model: key paths only that model reads} (the schema's ``x-model`` marks).

    >>> model_keys()["axisymmetric"][:2]
    ('mesh.n_intervals', 'solver.rtol')
    """
    return dict(_model_keys())


def _given(user: Mapping, dotted: str) -> bool:
    node = user
    for part in dotted.split("."):
        if not isinstance(node, Mapping) or part not in node:
            return False
        node = node[part]
    return node is not None and node != "auto"  # auto asks for a choice, not for this model


def _mirror_symmetric(rings: list) -> bool:
    """Whether a set of rings (position in degrees, zeta_hat, sigma, p) equals its mirror image
    about the equator (position -> 180 - position)."""
    def key(ring, mirror):
        pos = 180.0 - ring["position"] if mirror else ring["position"]
        return (round(pos, 9), ring["zeta_hat"], ring["sigma"], ring["p"])

    return sorted(key(r, False) for r in rings) == sorted(key(r, True) for r in rings)


def choose_model(resolved: Mapping, user: Mapping) -> tuple[str, str]:
    """``model: auto``: the model that answers the run's question, and why.

    ``resolved``: the config with the scene's and the schema's defaults merged in (rings filled
    or not); ``user``: what the user gave (file/dict plus overrides), which decides the
    questions "was this key asked for". The rules, in order, are the schema's (``model``):
    fixed shape -> 3d; a non-axisymmetric scene -> 3d; a config breaking the symmetry of the
    1D model -> 3d; a 3D-only key given -> 3d; a one-model integrator -> that model;
    otherwise axisymmetric. A key only the other model reads, given, is a ConfigError.

    Returns (model, reason); the reason starts with ``auto:``.

    >>> resolve({})["model"], resolve({"scene": "folds"})["model"]
    ('axisymmetric', '3d')
    >>> resolve({"mesh": {"n_nodes": 2562}})["model_reason"]
    'auto: mesh.n_nodes given (a key only the 3d model reads): the 3D surface model'
    """
    scene = resolved["scene"]
    physics, active = resolved["physics"], resolved["active"]
    given_3d = [k for k in _model_keys().get("3d", ()) if _given(user, k)]  # (the other way: _refuse_other_model_keys)
    integrator = resolved["time"]["integrator"]
    supported = None
    if integrator != "auto":
        integrators = _registry("integrators", "INTEGRATORS")
        if integrators is not None and integrator in integrators:
            supported = tuple(getattr(integrators[integrator], "models", ()) or ())

    choice, reason = None, None
    entry = (_registry("scenes", "SCENES") or {}).get(scene)
    scene_axisymmetric = entry is None or (bool(entry.get("axisymmetric", True))
                                           and "axisymmetric" in (entry.get("models") or ("axisymmetric",)))
    rings = active.get("rings")
    if rings is not None:
        rings = [{"position": r["position"], "zeta_hat": r.get("zeta_hat", active["zeta_hat"]),
                  "sigma": r.get("sigma", active["sigma"]), "p": r.get("p", active["p"])} for r in rings]
    if physics["fixed_shape"]:
        choice, reason = "3d", ("physics.fixed_shape: the shape cannot move: the fixed-shape flow of the 3D "
                                "model (the axisymmetric model has no fixed-shape runs)")
    elif not scene_axisymmetric:
        choice, reason = "3d", f"scene {scene} is not axisymmetric: the 3D surface model"
    elif physics["friction"] != 0 or physics["shear_rate"] != 0:
        key = "physics.friction" if physics["friction"] != 0 else "physics.shear_rate"
        value = physics[key.split(".")[1]]
        choice, reason = "3d", f"{key} = {_show(value)} (the axisymmetric model has none): the 3D surface model"
    elif active.get("modes") or active.get("degrees"):
        key = "active.modes" if active.get("modes") else "active.degrees"
        choice, reason = "3d", f"{key}: a spherical-harmonic pattern is not axisymmetric: the 3D surface model"
    elif rings is not None and not _mirror_symmetric(rings):
        choice, reason = "3d", ("active.rings are not mirror-symmetric about the equator (the axisymmetric "
                                "model is up-down symmetric): the 3D surface model")
    elif given_3d:
        choice, reason = "3d", f"{given_3d[0]} given (a key only the 3d model reads): the 3D surface model"
    elif supported is not None and len(supported) == 1:
        choice = supported[0]
        reason = f"time.integrator {integrator} exists only in the {choice} model"
    else:
        choice = "axisymmetric"
        reason = (f"scene {scene} is axisymmetric (an up-down symmetric ring pattern, no friction, shear or "
                  f"harmonic modes) and so are its observables (furrow radius, pole distance, volume, area, pressure, meridian): the 1D "
                  f"meridian model, mesh.n_intervals = {resolved['mesh']['n_intervals']}")
    _refuse_other_model_keys(user, choice, f"model: auto chose {choice} ({reason})", "or set model explicitly")
    return choice, "auto: " + reason


def _other(model: str) -> str:
    return "axisymmetric" if model == "3d" else "3d"


def _other_model_keys(user: Mapping, model: str, default: Mapping | None = None) -> list[str]:
    """The keys (``path = value``) the user gave that only the other model reads (schema
    ``x-model``); with ``default`` (the defaults the user's config was merged into), not those
    given at their default value."""
    return [f"{k} = {_show(_lookup(user, k))}" for k in _model_keys().get(_other(model), ()) if _given(user, k)
            and (default is None or not _given(default, k) or _lookup(user, k) != _lookup(default, k))]


def _refuse_other_model_keys(user: Mapping, model: str, why: str, hint: str = "") -> None:
    """A ConfigError when the user gave a key only the other model reads: it would be ignored."""
    given = _other_model_keys(user, model)
    if given:
        raise ConfigError(f"{why}, but {given[0]} is read only by the {_other(model)} model; remove it"
                          f"{' ' + hint if hint else ''}")


def _lookup(node: Mapping, dotted: str):
    for part in dotted.split("."):
        node = node[part]
    return node


#: The fit ``solver.fit_degree: auto`` stands for (degree, rings), measured (run schema,
#: solver.fit_degree): the quartic 2-ring reaches the quadratic's furrow error with 4x fewer
#: nodes in 0.5-0.7x the time at N = 162, 642, 2562; the 42-node icosphere is not measured.
AUTO_FIT = (4, 2)
AUTO_FIT_SMALL = {42: (2, 1)}


def choose_fit(resolved: Mapping, user: Mapping) -> tuple[int, int]:
    """(fit_degree, fit_rings) of ``solver.fit_degree: auto`` (a 1D run keeps the schema's
    defaults: it has no surface fit). A user-given fit_rings 1 with a quartic is refused by
    the usual cross-check.

    >>> choose_fit(resolve({"model": "3d"}), {}), choose_fit(resolve({"model": "3d", "mesh": {"n_nodes": 42}}), {})
    ((4, 2), (2, 1))
    """
    props = _schema()["properties"]["solver"]["properties"]
    if resolved["model"] != "3d":
        return props["fit_degree"]["default"], props["fit_rings"]["default"]
    degree, rings = AUTO_FIT_SMALL.get(resolved["mesh"]["n_nodes"], AUTO_FIT)
    if _given(user, "solver.fit_rings"):
        rings = resolved["solver"]["fit_rings"]
    return degree, rings


def _check_combinations(cfg: dict) -> None:
    """Cross-field rules the schema cannot express; fills ring defaults from the active section."""
    models = _scene_models(cfg["scene"])
    if models is not None and cfg["model"] not in models:
        raise ConfigError(f"model: scene {cfg['scene']} has no {cfg['model']!r} model (choose from {', '.join(models)})")
    integrators = _registry("integrators", "INTEGRATORS")
    name = cfg["time"]["integrator"]
    if integrators is not None:
        if name not in integrators:
            raise ConfigError(f"time.integrator: integrator {name!r} is not available yet "
                              f"(available: {', '.join(integrators)})")
        supported = getattr(integrators[name], "models", None)
        if supported is not None and cfg["model"] not in supported:
            raise ConfigError(f"time.integrator: {name!r} is not available for the {cfg['model']} model "
                              f"(it supports {', '.join(supported)})")
        if cfg["time"].get("adaptive") and cfg["model"] not in getattr(integrators[name], "adaptive_models", ()):
            from cortex.simulation import adaptive_refusal

            raise ConfigError(adaptive_refusal(name, cfg["model"]))

    mesh = cfg["mesh"]
    if mesh["file"] is None and mesh["n_nodes"] is None:
        raise ConfigError("mesh.n_nodes: must be an icosphere size 10*4**k+2 (or give mesh.file), got null")
    if mesh["file"] is not None:
        path = mesh_path(cfg)
        try:
            found = path.is_file()
        except (OSError, ValueError):
            found = False
        if not found:
            raise ConfigError(f"mesh.file: no such file {str(path)!r}")

    active = cfg["active"]
    if not any(active["axis"]):
        raise ConfigError(f"active.axis: must not be the zero vector, got {_show(active['axis'])}")
    for i, (degree, order, _) in enumerate(active["modes"] or []):
        if abs(order) > degree:
            raise ConfigError(f"active.modes[{i}]: |m| must be <= l, got {_show(active['modes'][i])}")
    if active["rings"] is not None:
        active["rings"] = [{"position": ring["position"], "zeta_hat": ring.get("zeta_hat", active["zeta_hat"]),
                            "sigma": ring.get("sigma", active["sigma"]), "p": ring.get("p", active["p"])}
                           for ring in active["rings"]]

    time = cfg["time"]
    if time["dt"] > time["t_end"]:
        raise ConfigError(f"time.dt: must be <= time.t_end ({_show(time['t_end'])}), got {_show(time['dt'])}")
    if mesh["file"] is None and time["furrow_stop"] >= 1.0:
        raise ConfigError(f"time.furrow_stop: must be below the initial furrow radius 1 (0 disables it), "
                          f"got {_show(time['furrow_stop'])}")

    solver = cfg["solver"]
    if solver["fit_degree"] > 2 and solver["fit_rings"] != 2:
        raise ConfigError(f"solver.fit_rings: a degree-{solver['fit_degree']} fit (solver.fit_degree) needs "
                          f"fit_rings 2, got {solver['fit_rings']}")
    if solver["max_nodes"] <= mesh["n_intervals"]:
        raise ConfigError(f"solver.max_nodes: must be > mesh.n_intervals ({mesh['n_intervals']}), "
                          f"got {solver['max_nodes']}")
    if cfg["output"]["n_shape_samples"] % 2 == 0:
        raise ConfigError(f"output.n_shape_samples: must be odd (the equator is a sample), "
                          f"got {cfg['output']['n_shape_samples']}")


def mesh_path(resolved: Mapping) -> Path | None:
    """Absolute path of ``mesh.file`` (relative to ``base_dir``), or None for the icosphere."""
    name = resolved["mesh"]["file"]
    if name is None:
        return None
    return Path(resolved.get("base_dir") or os.getcwd()) / name


# --------------------------------------------------------------------------- output


def config_hash(resolved: Mapping) -> str:
    """sha256 (hex) of the canonical JSON of a resolved config: sorted keys, compact
    separators, without ``base_dir`` and ``model_reason`` (:data:`UNHASHED`). Equal configs (1 == 1.0 for a float key) hash equal."""
    body = {k: v for k, v in resolved.items() if k not in UNHASHED}
    text = json.dumps(body, sort_keys=True, separators=(",", ":"), ensure_ascii=True, allow_nan=False)
    return hashlib.sha256(text.encode("ascii")).hexdigest()


def to_yaml(resolved: Mapping, *, base_dir: bool = True) -> str:
    """The config as YAML text (schema order; ``load`` reads it back equal)."""
    body = {k: v for k, v in resolved.items() if base_dir or k != "base_dir"}
    return yaml.safe_dump(body, sort_keys=False, default_flow_style=None, allow_unicode=True, width=120)
