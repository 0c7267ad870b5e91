"""Optional dependencies: imported where needed, with an error that names the extra to install."""

from __future__ import annotations

import importlib

__all__ = ["require"]

EXTRA_OF = {
    "pyvista": "io",
    "meshio": "io",
    "nibabel": "io",
    "trimesh": "io",
    "matplotlib": "plot",
    "imageio_ffmpeg": "plot",
    "plotly": "view",
    "tqdm": "cli",
    "dask": "batch",
    "distributed": "batch",
    "ipctk": "repair",
}


def require(module: str, purpose: str):
    """Import ``module`` or raise ImportError saying which extra provides it and what needed it."""
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        top = module.split(".")[0]
        extra = EXTRA_OF.get(top, "all")
        raise ImportError(
            f"{purpose} needs the Python package '{top}', which is not installed: pip install 'rotflow[{extra}]'"
        ) from exc
