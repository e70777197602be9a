"""Mass and stiffness matrices of a housing from any FE program, and back to a Housing.

Formats (read and written, DOF and node indices 0-based unless ``index_base`` says
otherwise):

- **NumPy** ``.npz``: one file with ``M_row, M_col, M_val``, ``K_row, K_col, K_val``
  (coordinate lists), ``shape`` (n, n), and optionally ``nodes`` (n_nodes, 3),
  ``node_dofs`` (n_nodes, 3), ``set_<name>`` (node lists), ``index_base``;
- **MATLAB** ``.mat``: the variables ``M``, ``K`` (sparse), and optionally ``nodes``,
  ``node_dofs``, ``set_<name>``, ``index_base`` (1 for MATLAB-style indices);
- **Matrix Market** ``.mtx``: one matrix per file, so a model ``stem.mtx`` is the
  set of files ``stem_M.mtx``, ``stem_K.mtx`` and, optionally, ``stem_nodes.mtx``,
  ``stem_node_dofs.mtx``, ``stem_set_<name>.mtx`` (dense array files).

Each matrix may also come from its own file (``mass=``, ``stiffness=``: ``.mtx``,
``.mat`` with one sparse variable, or a ``scipy.sparse.save_npz`` file) or from memory.
``node_dofs[k]`` are the global DOF indices of node ``k``'s translations ``(u_x, u_y,
u_z)``; the default is the usual solid-element layout ``3 k + (0, 1, 2)``.

Validation (a ``ValueError`` naming the field, before anything is returned or
written): square matrices of one size, finite, symmetric to ``SYMMETRY_RTOL``, ``M``
positive definite and ``K`` positive semi-definite (inertia of a sparse LDL^T-type
factorisation, see
:func:`rotorjax.reduction.sparse_craig_bampton.require_positive_definite`), node and DOF
indices in range. Writing is atomic: every file goes to a temporary name in the target
folder first and is renamed only when all were written, so a failure leaves no partial
model behind.

A bearing-shell interface may be the *average motion of the bore-surface nodes*
(RBE3-style, NASTRAN's interpolation element with the reference point at the nodes'
centroid): the shell's ``(x, y)`` is ``sum w_k u_k / sum w_k`` over the bore nodes,
equal weights by default. It enters the sparse Craig-Bampton reduction as a
constraint row (:mod:`rotorjax.reduction.sparse_craig_bampton`): the structure is not
stiffened, and a shell force spreads over the bore nodes with the same weights.

One idea per module: ``model`` (:class:`FEModel`, its validation), one module per
format (``npz_format``, ``mat_format``, ``mtx_format``: reading, writing, single
matrices), ``reading`` (:func:`read_fe_model`: container by suffix or separate files),
``writing`` (:func:`write_fe_model`, atomic) and ``housing_builder``
(:func:`housing_from_fe`). Every name is importable from ``rotorjax.io.fe_import``.
"""

from rotorjax.io.fe_import.housing_builder import averaged_interface as averaged_interface
from rotorjax.io.fe_import.housing_builder import housing_from_fe as housing_from_fe
from rotorjax.io.fe_import.model import PSD_SHIFT as PSD_SHIFT
from rotorjax.io.fe_import.model import SYMMETRY_RTOL as SYMMETRY_RTOL
from rotorjax.io.fe_import.model import FEModel as FEModel
from rotorjax.io.fe_import.model import fe_model as fe_model
from rotorjax.io.fe_import.model import validate_fe_model as validate_fe_model
from rotorjax.io.fe_import.reading import read_fe_model as read_fe_model
from rotorjax.io.fe_import.writing import write_fe_model as write_fe_model
