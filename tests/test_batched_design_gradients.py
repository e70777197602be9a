"""vmap(grad) of housing eigenfrequencies at the preset's size (162 DOFs) returns and
matches per-variant grad and central differences (issue 12, part 5)."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

CHILD = Path(__file__).parent / "_vmap_grad_child.py"
TIMEOUT_S = 300  # the child needs ~30 s on a loaded 2-core machine; a deadlock never returns


@pytest.mark.slow
def test_vmap_grad_of_housing_eigenfrequencies_matches_grad_and_differences(tmp_path):
    out = tmp_path / "gradients.npz"
    try:
        subprocess.run([sys.executable, str(CHILD), str(out)], check=True, timeout=TIMEOUT_S,
                       capture_output=True, text=True)
    except subprocess.TimeoutExpired:
        pytest.fail(f"vmap(grad) of the housing eigenproblem did not return in {TIMEOUT_S} s")
    result = np.load(out)
    batched = result["batched"]
    assert batched.shape == (3, 2)
    # batched LAPACK kernels round differently from single ones: 1e-9 relative seen
    np.testing.assert_allclose(batched, result["single"], rtol=1e-7)
    # central differences: O(h^2) truncation and the eigen round-off of the 162-DOF problem
    np.testing.assert_allclose(batched, result["central"], rtol=1e-4)
    assert np.all(np.abs(batched) > 1e-3)  # both parameters move the followed modes
    assert not np.allclose(batched[0], batched[1], rtol=1e-3)  # the variants differ
