"""The single-threaded BLAS block restores the thread count and is a no-op without OpenBLAS."""

from __future__ import annotations

import numpy as np
import pytest

from tooluse.dmp import _blas


def test_single_threaded_sets_and_restores_the_count() -> None:
    funcs = _blas._openblas()
    if funcs is None:
        pytest.skip("numpy here is not built with a bundled OpenBLAS whose threads we can set")
    getter, setter = funcs
    before = int(getter())
    setter(2)
    try:
        with _blas.single_threaded():
            assert int(getter()) == 1
            a = np.random.default_rng(0).normal(size=(200, 20))
            np.testing.assert_allclose(np.linalg.pinv(a) @ a, np.eye(20), atol=1e-10)
        assert int(getter()) == 2
        with pytest.raises(RuntimeError), _blas.single_threaded():
            raise RuntimeError("restored on errors too")
        assert int(getter()) == 2
    finally:
        setter(before)


def test_single_threaded_is_a_no_op_without_openblas(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(_blas, "_openblas", lambda: None)
    with _blas.single_threaded():
        assert np.linalg.matrix_rank(np.eye(3)) == 3
