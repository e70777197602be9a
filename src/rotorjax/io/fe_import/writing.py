"""Writing an FE model, atomically: every file to a temporary name, then all renamed.

The model is validated first; a failure while writing removes the temporaries and
leaves no target file touched (no partial model behind).
"""

import os
import tempfile
from pathlib import Path

from rotorjax.io.fe_import.model import FEModel, validate_fe_model
from rotorjax.io.fe_import.reading import FORMATS


def write_fe_model(model: FEModel, path) -> list[Path]:
    """Write ``model`` to ``path`` (``.npz``, ``.mat`` or a ``.mtx`` stem), atomically.

    The model is validated first; all files are written to temporary names in the
    target folder and renamed only after every one was written (on failure the
    temporaries are removed and no target file is touched). Returns the paths written.
    """
    validate_fe_model(model)
    path = Path(path)
    for name in model.node_sets:
        if not name.isidentifier():
            raise ValueError(f"node set {name!r}: names must be identifiers (letters, digits, _)")
    if path.suffix not in FORMATS:
        raise ValueError(f"path: unknown model format {path.suffix!r} (.npz, .mat, .mtx)")
    jobs = FORMATS[path.suffix].write_jobs(model, path)
    path.parent.mkdir(parents=True, exist_ok=True)
    written = []
    try:
        for target, write in jobs:
            handle, temp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.",
                                            suffix=target.suffix)
            os.close(handle)
            written.append((Path(temp), target))
            write(temp)
    except BaseException:
        for temp, _ in written:
            temp.unlink(missing_ok=True)
        raise
    for temp, target in written:
        os.replace(temp, target)
    return [target for _, target in written]
