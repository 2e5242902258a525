"""cortex: the active viscous cortex of a cell, simulated in 3D and in 1D (axisymmetric).

Units throughout: lengths in the initial cell radius R, viscosities in eta_s,
times in t_a = eta_s / zeta_0 (see ../shared/design/MODEL.md, section 1).
"""

__version__ = "0.1.0"

_LAZY = {
    "Mesh": "cortex.mesh",
    "icosphere": "cortex.mesh",
    "irregular_sphere": "cortex.mesh",
    "ellipsoid": "cortex.mesh",
    "read_mesh": "cortex.mesh",
    "Geometry": "cortex.fit",
    "solve_flow": "cortex.flow",
    "Flow": "cortex.flow",
    "simulate": "cortex.simulation",
}
_SUBMODULES = ("exact", "axisym", "io", "mesh", "fit", "forces", "assembly", "solve", "flow", "validation", "plotting", "bench", "checks",
               "simulation", "dynamics", "integrators", "implicit", "scenes", "trajectory", "config",
               "summary", "render", "export", "compare", "stability")


def __getattr__(name):
    """Import the public API lazily, so that `import cortex` stays cheap."""
    import importlib

    if name in _SUBMODULES:
        return importlib.import_module(f"cortex.{name}")
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'cortex' has no attribute {name!r}")
    return getattr(importlib.import_module(module), name)


__all__ = sorted(_LAZY) + list(_SUBMODULES)
