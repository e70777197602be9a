"""Reading an FE model: a container file (by its suffix) or separate matrix and node files.

The formats are :mod:`~rotorjax.io.fe_import.npz_format`,
:mod:`~rotorjax.io.fe_import.mat_format` and :mod:`~rotorjax.io.fe_import.mtx_format`;
the node DOFs and node sets read from files are shifted by their ``index_base``.
"""

import os
from pathlib import Path

import numpy as np
import scipy.io

from rotorjax.io.fe_import import mat_format, mtx_format, npz_format
from rotorjax.io.fe_import.model import FEModel, as_csr, fe_model

FORMATS = {".npz": npz_format, ".mat": mat_format, ".mtx": mtx_format}
"""Model file suffix -> the module that reads and writes it."""


def read_matrix(source, name):
    """A sparse matrix from memory or a ``.mtx`` / ``.mat`` / ``save_npz`` file."""
    if not isinstance(source, str | os.PathLike):
        return as_csr(name, source)
    path = Path(source)
    if not path.exists():
        raise ValueError(f"{name}: no file {path}")
    if path.suffix in (".mtx", ".npz", ".mat"):
        return FORMATS[path.suffix].read_matrix(path, name)
    raise ValueError(f"{name}: unknown matrix format {path.suffix!r} (.mtx, .mat, .npz)")


def read_container(path):
    """``(M, K, nodes, node_dofs, sets, index_base)`` of a ``.npz``, ``.mat`` or ``.mtx`` model."""
    path = Path(path)
    if path.suffix not in FORMATS:
        raise ValueError(f"path: unknown model format {path.suffix!r} (.npz, .mat, .mtx)")
    M, K, data = FORMATS[path.suffix].read(path)
    sets = {k[4:]: np.asarray(v).ravel() for k, v in data.items() if k.startswith("set_")}
    index_base = int(np.asarray(data.get("index_base", 0)).ravel()[0])
    return M, K, data.get("nodes"), data.get("node_dofs"), sets, index_base


def read_array(source):
    """An array from memory or a ``.mtx``, ``.npy``, ``.csv`` or whitespace text file."""
    if isinstance(source, str | os.PathLike):
        path = Path(source)
        if path.suffix == ".mtx":
            return np.asarray(scipy.io.mmread(path))
        if path.suffix == ".npy":
            return np.load(path)
        return np.loadtxt(path, delimiter="," if path.suffix == ".csv" else None)
    return np.asarray(source)


def read_fe_model(path=None, *, mass=None, stiffness=None, nodes=None, node_dofs=None,
                  node_sets=None, index_base=None) -> FEModel:
    """Read an FE model; see :mod:`rotorjax.io.fe_import` for the formats.

    ``path``: a ``.npz`` / ``.mat`` container or a ``.mtx`` stem; or ``mass`` and
    ``stiffness`` (files or matrices). ``nodes``, ``node_dofs`` (arrays or ``.mtx``,
    ``.npy``, ``.csv``, ``.txt`` files) and ``node_sets`` (name -> node list) add to or
    replace what the container holds. ``index_base`` (default: the container's, else 0)
    is subtracted from node_dofs and node sets read here.
    """
    file_nodes = file_dofs = None
    sets, base = {}, 0
    if path is not None:
        M, K, file_nodes, file_dofs, sets, base = read_container(path)
    elif mass is None or stiffness is None:
        raise ValueError("read_fe_model: give path, or both mass and stiffness")
    else:
        M, K = read_matrix(mass, "mass"), read_matrix(stiffness, "stiffness")
    base = base if index_base is None else int(index_base)
    nodes = file_nodes if nodes is None else read_array(nodes)
    node_dofs = file_dofs if node_dofs is None else read_array(node_dofs)
    if node_dofs is not None:
        node_dofs = np.rint(np.asarray(node_dofs)).astype(int) - base
    sets = {k: np.rint(np.asarray(v)).astype(int).ravel() - base for k, v in sets.items()}
    sets.update({k: np.asarray(v, dtype=int).ravel() for k, v in (node_sets or {}).items()})
    return fe_model(M, K, nodes, node_dofs, sets)
