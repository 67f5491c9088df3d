"""The tool-use model (paper Sec. III.C): one pose DMP per motion segment, in temporal order.

One home per concept:

* :mod:`~tooluse.model.core` -- :class:`ToolUseModel`, the learned attributes;
* :mod:`~tooluse.model.frames` -- the frame policy (which frame each segment lives in, why);
* :mod:`~tooluse.model.learn` -- fitting the DMPs (``n_basis="auto"``);
* :mod:`~tooluse.model.replay` -- plan assembly for a new action point P';
* :mod:`~tooluse.model.return_rule` -- how retreats after an interaction are replayed
  (``"follow-tool"`` / ``"base"``, the release clearance);
* :mod:`~tooluse.model.joints` and :mod:`~tooluse.model.phase` -- the demonstrated joints
  (posture reference) on the fixed phase grid;
* :mod:`~tooluse.model.multi` -- learning from several demonstrations (structure check,
  joint fit); :mod:`~tooluse.model.frame_choice` -- frames chosen by the data;
  :mod:`~tooluse.model.confidence` -- how far a new P' lies outside the demonstrated ones;
* :mod:`~tooluse.model.io` -- JSON files (schema 3; schemas 1 and 2 still read);
* :mod:`~tooluse.model._kernels` -- array helpers of the hot path.

The learning core imports only numpy and scipy.
"""

from __future__ import annotations

# private helpers importable as before the split (tests and benchmarks use some of them)
from tooluse.model._kernels import _compose as _compose
from tooluse.model._kernels import _compose_rows as _compose_rows
from tooluse.model._kernels import _continuous as _continuous
from tooluse.model._kernels import _distance as _distance
from tooluse.model._kernels import _grid as _grid
from tooluse.model._kernels import _left_product as _left_product
from tooluse.model._kernels import _qmul as _qmul
from tooluse.model._kernels import _rotation_matrix as _rotation_matrix
from tooluse.model.core import ToolUseModel, learn, load_model
from tooluse.model.frames import FRAMES, FrameName
from tooluse.model.io import MODEL_SCHEMA_VERSION, READABLE_MODEL_SCHEMA_VERSIONS
from tooluse.model.joints import NO_REFERENCE
from tooluse.model.learn import _MIN_FIT_SAMPLES as _MIN_FIT_SAMPLES
from tooluse.model.learn import (
    AUTO_N_BASIS,
    DEFAULT_FIT_TOLERANCE,
    DEFAULT_RETURN_TOLERANCE,
    reproduction_error,
)
from tooluse.model.learn import _fit_pose_dmp as _fit_pose_dmp
from tooluse.model.learn import _resample as _resample
from tooluse.model.methods import METHODS, Method, check_method
from tooluse.model.phase import PHASE_SAMPLES
from tooluse.model.replay import DEFAULT_DT
from tooluse.model.return_rule import (
    DEFAULT_RELEASE_CLEARANCE,
    FORCED_RELEASE_FRACTION,
    RETURN_RULES,
    ReturnRule,
)
from tooluse.model.segments import LearnedSegment, ReturnFollow

__all__ = [
    "AUTO_N_BASIS",
    "DEFAULT_DT",
    "DEFAULT_FIT_TOLERANCE",
    "DEFAULT_RELEASE_CLEARANCE",
    "DEFAULT_RETURN_TOLERANCE",
    "FORCED_RELEASE_FRACTION",
    "FRAMES",
    "METHODS",
    "MODEL_SCHEMA_VERSION",
    "NO_REFERENCE",
    "PHASE_SAMPLES",
    "READABLE_MODEL_SCHEMA_VERSIONS",
    "RETURN_RULES",
    "FrameName",
    "LearnedSegment",
    "Method",
    "ReturnFollow",
    "ReturnRule",
    "ToolUseModel",
    "check_method",
    "learn",
    "load_model",
    "reproduction_error",
]
