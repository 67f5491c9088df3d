"""Run Debian's ``python3-rosbag`` (the real ROS 1 bag library) on a bag, when installed."""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path
from typing import Any

import pytest

SYSTEM_PYTHON = "/usr/bin/python3"

_SCRIPT = r"""
import json, sys
import rosbag
out = {"connections": {}, "messages": []}
with rosbag.Bag(sys.argv[1]) as bag:
    for topic, msg, t in bag.read_messages():
        cls = type(msg)
        out["connections"][topic] = [cls._type, cls._md5sum]
        def conv(m):
            if hasattr(m, "__slots__"):
                return {k: conv(getattr(m, k)) for k in m.__slots__}
            if isinstance(m, (list, tuple)):
                return [conv(x) for x in m]
            if hasattr(m, "to_nsec"):
                return m.to_nsec()
            if isinstance(m, bytes):
                return list(m)
            return m
        out["messages"].append([topic, t.to_nsec(), conv(msg)])
print(json.dumps(out))
"""


def ros1_available() -> bool:
    if not Path(SYSTEM_PYTHON).exists() or shutil.which(SYSTEM_PYTHON) is None:
        return False
    res = subprocess.run([SYSTEM_PYTHON, "-c", "import rosbag, genpy"], capture_output=True,
                         check=False)
    return res.returncode == 0


needs_ros1 = pytest.mark.skipif(
    not ros1_available(),
    reason="Debian's python3-rosbag is not installed for /usr/bin/python3 "
    "(apt-get install -y python3-rosbag)",
)


def read_with_rosbag(path: Path) -> dict[str, Any]:
    """All messages of a ROS 1 bag as read by the ROS ``rosbag`` package."""
    res = subprocess.run([SYSTEM_PYTHON, "-c", _SCRIPT, str(path)], capture_output=True,
                         text=True, check=False, timeout=120)
    assert res.returncode == 0, res.stderr
    data: dict[str, Any] = json.loads(res.stdout)
    return data
