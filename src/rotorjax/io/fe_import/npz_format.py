"""NumPy ``.npz`` FE models: one zip archive of ``.npy`` arrays.

The layout (:mod:`rotorjax.io.fe_import`): ``M_row, M_col, M_val``, ``K_row, K_col,
K_val`` (coordinate lists), ``shape``, and optionally ``nodes``, ``node_dofs``,
``set_<name>``, ``index_base``. A single matrix may also be a ``scipy.sparse.save_npz``
file.
"""

import zipfile

import numpy as np
import scipy.sparse

from rotorjax.io.fe_import.model import as_csr


def read(path):
    """``(M, K, arrays)`` of a ``.npz`` model: the matrices and every array by its name."""
    if not path.exists():
        raise ValueError(f"path: no file {path}")
    try:
        with open(path, "rb") as stream:
            if stream.read(4) != b"PK\x03\x04":  # .npz files are zip archives
                raise ValueError(f"path: {path} is not an .npz archive (a .npz file is a "
                                 "zip of .npy arrays, e.g. from numpy.savez)")
        with np.load(path, allow_pickle=False) as f:
            data = {k: f[k] for k in f.files}
    except (EOFError, zipfile.BadZipFile, OSError) as error:
        raise ValueError(f"path: {path} is a damaged or truncated .npz archive "
                         f"({type(error).__name__}: {error})") from None
    missing = [k for k in ("M_row", "K_row", "shape") if k not in data]
    if missing:
        raise ValueError(f"path: {path} lacks {missing} (layout in rotorjax.io.fe_import)")
    shape = tuple(int(s) for s in data["shape"])
    M, K = (scipy.sparse.coo_array((data[f"{m}_val"], (data[f"{m}_row"], data[f"{m}_col"])),
                                   shape=shape) for m in ("M", "K"))
    return M, K, data


def read_matrix(path, name):
    """The sparse matrix of a ``scipy.sparse.save_npz`` file."""
    return as_csr(name, scipy.sparse.load_npz(path))


def _coo(A):
    A = scipy.sparse.coo_array(A)
    return A.row.astype(np.int64), A.col.astype(np.int64), A.data


def write(file, model):
    """``model`` as one compressed ``.npz`` archive (indices 0-based)."""
    arrays = {"shape": np.asarray(model.M.shape), "nodes": model.nodes,
              "node_dofs": model.node_dofs, "index_base": np.asarray(0)}
    for name in ("M", "K"):
        arrays[f"{name}_row"], arrays[f"{name}_col"], arrays[f"{name}_val"] = _coo(
            getattr(model, name))
    arrays.update({f"set_{k}": v for k, v in model.node_sets.items()})
    np.savez_compressed(file, **arrays)


def write_jobs(model, path):
    """``[(target, write(file))]``: the one file of the model."""
    return [(path, lambda f: write(f, model))]
