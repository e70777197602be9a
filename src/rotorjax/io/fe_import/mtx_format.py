"""Matrix Market ``.mtx`` FE models: one matrix per file, a model is a set of files.

A model ``stem.mtx`` is ``stem_M.mtx``, ``stem_K.mtx`` and, optionally,
``stem_nodes.mtx``, ``stem_node_dofs.mtx``, ``stem_set_<name>.mtx`` (dense array
files). A single matrix may also be one ``.mtx`` file.
"""

from pathlib import Path

import scipy.io
import scipy.sparse

from rotorjax.io.fe_import.model import as_csr


def parts(path):
    """``({"M", "K", "nodes", "node_dofs"} -> file, stem)`` of the model ``path``."""
    path = Path(path)
    stem = path.with_suffix("")
    return {"M": Path(f"{stem}_M.mtx"), "K": Path(f"{stem}_K.mtx"),
            "nodes": Path(f"{stem}_nodes.mtx"), "node_dofs": Path(f"{stem}_node_dofs.mtx")}, stem


def read_matrix(path, name):
    """The matrix of one ``.mtx`` file."""
    return as_csr(name, scipy.io.mmread(path))


def _existing_matrix(path, name):
    if not path.exists():
        raise ValueError(f"{name}: no file {path}")
    return read_matrix(path, name)


def read(path):
    """``(M, K, arrays)`` of the model ``stem.mtx``: its matrices, nodes and node sets."""
    files, stem = parts(path)
    M, K = (_existing_matrix(files[m], m) for m in ("M", "K"))
    data = {k: scipy.io.mmread(files[k]) for k in ("nodes", "node_dofs") if files[k].exists()}
    for file in stem.parent.glob(f"{stem.name}_set_*.mtx"):
        data["set_" + file.stem[len(stem.name) + 5:]] = scipy.io.mmread(file)
    return M, K, data


def write_jobs(model, path):
    """``[(target, write(file))]``: one job per matrix, node array and node set."""
    files, stem = parts(path)
    items = {"M": scipy.sparse.coo_matrix(model.M), "K": scipy.sparse.coo_matrix(model.K),
             "nodes": model.nodes, "node_dofs": model.node_dofs}
    items.update({f"set_{k}": v[:, None] for k, v in model.node_sets.items()})
    return [(files.get(k, Path(f"{stem}_{k}.mtx")),
             lambda f, v=v: scipy.io.mmwrite(f, v, symmetry="general"))
            for k, v in items.items()]
