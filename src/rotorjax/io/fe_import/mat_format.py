"""MATLAB ``.mat`` FE models: the variables ``M``, ``K`` (sparse) and the node data.

Optional variables: ``nodes``, ``node_dofs``, ``set_<name>``, ``index_base`` (1 for
MATLAB-style indices). A single matrix may also be a ``.mat`` file with one sparse
variable.
"""

import scipy.io
import scipy.sparse

from rotorjax.io.fe_import.model import as_csr


def _variables(path):
    return {k: v for k, v in scipy.io.loadmat(path).items() if not k.startswith("__")}


def read(path):
    """``(M, K, variables)`` of a ``.mat`` model."""
    if not path.exists():
        raise ValueError(f"path: no file {path}")
    data = _variables(path)
    if "M" not in data or "K" not in data:
        raise ValueError(f"path: {path} needs the variables M and K")
    return data["M"], data["K"], data


def read_matrix(path, name):
    """The one sparse variable of a ``.mat`` file."""
    matrices = [v for v in _variables(path).values() if scipy.sparse.issparse(v)]
    if len(matrices) != 1:
        raise ValueError(f"{name}: {path} must hold exactly one sparse matrix")
    return as_csr(name, matrices[0])


def write(file, model):
    """``model`` as one compressed ``.mat`` file (indices 0-based, ``index_base = 0``)."""
    variables = {"M": scipy.sparse.csc_matrix(model.M), "K": scipy.sparse.csc_matrix(model.K),
                 "nodes": model.nodes, "node_dofs": model.node_dofs.astype(float),
                 "index_base": 0.0}
    variables.update({f"set_{k}": v.astype(float) for k, v in model.node_sets.items()})
    scipy.io.savemat(file, variables, do_compression=True)


def write_jobs(model, path):
    """``[(target, write(file))]``: the one file of the model."""
    return [(path, lambda f: write(f, model))]
