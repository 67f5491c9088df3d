"""The replay methods: the paper's DMP model and the two Sequential-MPs baselines."""

from __future__ import annotations

from typing import Literal

from tooluse._validate import seen
from tooluse.errors import ValidationError

Method = Literal["dmp", "sequential-cartesian", "sequential-joint"]
METHODS: tuple[str, ...] = ("dmp", "sequential-cartesian", "sequential-joint")


def check_method(method: object) -> str:
    if not isinstance(method, str) or method not in METHODS:
        raise ValidationError(f"method must be one of {list(METHODS)}, got {seen(method)}")
    return str(method)
