"""Open a LeRobot dataset with LeRobot's own reader and print what it sees as JSON.

Run by the interpreter of the reader venv (``make lerobot-venv``: lerobot-dataset + torch,
pinned in constraints-lerobot.txt), never by the project's venv; test_lerobot.py calls it:

    .venv-lerobot/bin/python tests/io/lerobot_reader.py DIR REPO_ID [FRAME ...]

Prints one JSON object on stdout: the versions used, ``len(ds)``, ``num_frames``,
``num_episodes``, ``fps``, every feature's ``dtype``/``shape``/``names`` as LeRobot's
metadata gives them, and for each FRAME (global index) every value of ``ds[FRAME]``
(tensors as nested lists, with their torch dtype and shape). Offline only.

torchvision: LeRobot 0.4.4 imports it at module level but, for a dataset without image or
video features, never calls it. Where it is not importable (PyPI's build does not load beside
the CPU torch) a stand-in module is registered, after Hugging Face ``datasets`` has seen that
torchvision is absent, whose every attribute access raises, so any use of torchvision on the
reading path fails loudly instead of being faked.
"""

from __future__ import annotations

import importlib.metadata
import json
import os
import sys
import types
from typing import Any

os.environ["HF_HUB_OFFLINE"] = "1"
os.environ["HF_DATASETS_OFFLINE"] = "1"


class _Refused(types.ModuleType):
    def __getattr__(self, name: str) -> Any:
        if name.startswith("__"):
            raise AttributeError(name)
        raise RuntimeError(
            f"{self.__name__}.{name} used while reading the dataset, but torchvision is not "
            "installed in the reader venv; this dataset needs a working torchvision")


def _torchvision() -> str:
    try:
        import torchvision

        return str(torchvision.__version__)
    except (ImportError, RuntimeError):
        # `datasets` records at import whether torchvision exists (and then hands
        # torchvision.io objects through); let it see the truth before the stand-in goes in.
        import datasets  # noqa: F401

        for name in ("torchvision.transforms", "torchvision"):
            sys.modules.pop(name, None)
        stub = _Refused("torchvision")
        stub.transforms = _Refused("torchvision.transforms")  # type: ignore[attr-defined]
        sys.modules["torchvision"] = stub
        sys.modules["torchvision.transforms"] = stub.transforms  # type: ignore[attr-defined]
        return "absent (stand-in that refuses every use)"


def _value(v: Any) -> Any:
    import torch

    if isinstance(v, torch.Tensor):
        return {"torch_dtype": str(v.dtype).removeprefix("torch."), "shape": list(v.shape),
                "value": v.tolist()}
    if isinstance(v, (str, int, float, bool)) or v is None:
        return v
    return {"python_type": type(v).__name__, "repr": repr(v)[:200]}


def main(argv: list[str]) -> int:
    if len(argv) < 2:
        print(__doc__, file=sys.stderr)
        return 2
    root, repo_id, frames = argv[0], argv[1], [int(a) for a in argv[2:]]
    torchvision = _torchvision()
    try:
        from lerobot.datasets.lerobot_dataset import LeRobotDataset
        reader = "lerobot"
    except ImportError:
        from ledataset.datasets.lerobot_dataset import LeRobotDataset
        reader = "lerobot-dataset"
    import torch

    ds = LeRobotDataset(repo_id, root=root)
    out = {
        "versions": {"reader": f"{reader} {importlib.metadata.version(reader)}",
                     "torch": torch.__version__, "torchvision": torchvision},
        "len": len(ds),
        "num_frames": ds.num_frames,
        "num_episodes": ds.num_episodes,
        "fps": ds.fps,
        "codebase_version": ds.meta.info["codebase_version"],
        "features": {k: {"dtype": f["dtype"], "shape": list(f["shape"]),
                         "names": f.get("names")} for k, f in ds.features.items()},
        "tasks": list(ds.meta.tasks.index),
        "frames": {str(i): {k: _value(v) for k, v in ds[i].items()} for i in frames},
    }
    json.dump(out, sys.stdout)
    sys.stdout.write("\n")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
