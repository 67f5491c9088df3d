"""Basis functions of the forcing term ``f(s) = sum_i w_i phi_i(s) s``.

Both bases are functions of the phase ``s`` evaluated through the *phase time*
``xi = -ln(s) / alpha``, which is the normalised time ``t / tau`` and is clipped to
``[0, 1]`` after the nominal duration. This is how Niekum's ``dmp`` package (used in the
paper) evaluates its Fourier basis. Evaluating ``cos(i pi s)`` directly over ``s`` would
squeeze the end of the motion into a sliver of ``s`` near 0 (see ``docs/dmp.md``).

* ``"fourier"`` (default): ``phi_i = cos(i pi y)``, ``i = 0 .. n-1``, over the widened
  coordinate ``y = (xi + m) / (1 + 2 m)`` with margin ``m = DOMAIN_MARGIN``. A plain cosine
  series over ``[0, 1]`` forces ``f / s`` to have zero slope at both ends and converges
  like ``1/n^2``; leaving a margin on both sides (a "Fourier extension") removes that
  constraint and makes 50 terms about 30x more accurate (measured in ``docs/dmp.md``).
* ``"rbf"``: normalised Gaussians with centres evenly spaced over the same widened
  coordinate, wide enough that neighbours cross at 84 % of their peak.
"""

from __future__ import annotations

from functools import lru_cache
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from tooluse._validate import check_n_basis, seen
from tooluse.errors import ValidationError

FloatArray = NDArray[np.float64]
BasisKind = Literal["fourier", "rbf"]
BASIS_KINDS: tuple[str, ...] = ("fourier", "rbf")

#: Margin (in units of the duration) by which the basis domain extends past [0, 1].
DOMAIN_MARGIN = 0.25


def check_basis(kind: object, n_basis: object) -> tuple[BasisKind, int]:
    """Validate a basis name and size."""
    if not isinstance(kind, str) or kind not in BASIS_KINDS:
        raise ValidationError(f"basis must be one of {BASIS_KINDS}, got {seen(kind)}")
    return kind, check_n_basis("n_basis", n_basis)  # type: ignore[return-value]


def evaluate(kind: BasisKind, n_basis: int, xi: FloatArray) -> FloatArray:
    """Basis values ``(len(xi), n_basis)`` at phase times ``xi`` (clipped to [0, 1])."""
    x = (np.clip(np.asarray(xi, dtype=np.float64), 0.0, 1.0) + DOMAIN_MARGIN) / (
        1.0 + 2.0 * DOMAIN_MARGIN
    )
    if kind == "fourier":
        return np.cos(np.multiply.outer(x, np.pi * np.arange(n_basis)))
    if n_basis == 1:
        return np.ones((x.shape[0], 1))
    centres = np.linspace(0.0, 1.0, n_basis)
    # neighbours cross at 2^(-1/4) = 84 % of the peak: wide, overlapping bumps fit the
    # smooth forcing ~10x better than the usual half-height overlap (docs/dmp.md)
    width = np.log(2.0) * (n_basis - 1) ** 2
    psi = np.exp(-width * (x[:, None] - centres[None, :]) ** 2)
    return np.asarray(psi / psi.sum(axis=1, keepdims=True))


def evaluate_one(kind: BasisKind, n_basis: int, xi: float) -> FloatArray:
    """Basis values ``(n_basis,)`` at one phase time (the hot path of ``step``)."""
    x = (min(max(xi, 0.0), 1.0) + DOMAIN_MARGIN) / (1.0 + 2.0 * DOMAIN_MARGIN)
    if kind == "fourier":
        return np.cos(_fourier_freqs(n_basis) * x)
    return evaluate(kind, n_basis, np.array([min(max(xi, 0.0), 1.0)]))[0]


def step_vector(kind: BasisKind, n_basis: int, xi: float, s: float, lead: float) -> FloatArray:
    """``[s * phi(xi), 1, lead, s]`` (length ``n_basis + 3``) for one step of ``step()``.

    Dotted with ``[W; g; gd; x0 - g]`` it gives the transformation-system input ``u``.
    """
    x = (min(max(xi, 0.0), 1.0) + DOMAIN_MARGIN) / (1.0 + 2.0 * DOMAIN_MARGIN)
    if kind == "fourier":
        v = np.cos(_fourier_freqs_padded(n_basis) * x)  # the 3 padded entries are cos(0) = 1
        v *= s
    else:
        v = np.empty(n_basis + 3)
        v[:n_basis] = evaluate(kind, n_basis, np.array([min(max(xi, 0.0), 1.0)]))[0] * s
        v[n_basis + 2] = s
    v[n_basis] = 1.0
    v[n_basis + 1] = lead
    return v


@lru_cache(maxsize=64)
def _fourier_freqs_padded(n_basis: int) -> FloatArray:
    f = np.concatenate([np.pi * np.arange(n_basis, dtype=np.float64), np.zeros(3)])
    f.setflags(write=False)
    return f


@lru_cache(maxsize=64)
def _fourier_freqs(n_basis: int) -> FloatArray:
    f = np.pi * np.arange(n_basis, dtype=np.float64)
    f.setflags(write=False)
    return f


@lru_cache(maxsize=64)
def grid_matrix(kind: BasisKind, n_basis: int, n_points: int) -> FloatArray:
    """Read-only basis values on the uniform grid ``xi = linspace(0, 1, n_points)`` (cached).

    Every rollout and every uniformly sampled fit uses such a grid, whatever its duration,
    so the basis is computed once per grid size.
    """
    m = evaluate(kind, n_basis, np.linspace(0.0, 1.0, n_points))
    m.setflags(write=False)
    return m


__all__ = [
    "BASIS_KINDS",
    "DOMAIN_MARGIN",
    "BasisKind",
    "check_basis",
    "evaluate",
    "evaluate_one",
    "grid_matrix",
    "step_vector",
]
