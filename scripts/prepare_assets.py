"""Copy and decimate the Baxter and Rethink-gripper assets from a robosuite 1.5.2 wheel.

A dev-time tool (not needed at run time). It reproduces ``src/tooluse/sim/assets/``::

    pip download --no-deps robosuite==1.5.2 -d /tmp/robosuite
    cd /tmp/robosuite && unzip -q robosuite-1.5.2-py3-none-any.whl -d x
    .venv/bin/python scripts/prepare_assets.py /tmp/robosuite/x

What it does, and nothing else:

* copies ``robots/baxter/robot.xml`` and ``grippers/rethink_gripper.xml``;
* reads every OBJ/STL mesh they name, merges duplicate vertices, decimates the mesh with
  ``fast-simplification`` (quadric edge collapse) to at most ``--max-faces`` triangles
  (and at least ``--keep`` of the original) and writes it as a binary STL;
* rewrites the ``file`` attributes to the new STL files;
* drops the torso's collision mesh (its convex hull is far bigger than the torso and makes
  collision checks slow); ``tooluse.sim.robot`` gives the torso primitive collision geoms;
* copies the wheel's MIT licence beside the assets.

The result is deterministic for a given input (the decimation is deterministic).
"""

from __future__ import annotations

import argparse
import shutil
import struct
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

OUT = Path(__file__).resolve().parents[1] / "src" / "tooluse" / "sim" / "assets"
DROPPED_MESHES = {"base_link_collision"}


def read_obj(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (N, 3) and triangles (F, 3) of a Wavefront OBJ (polygons fan-triangulated)."""
    verts: list[list[float]] = []
    faces: list[list[int]] = []
    for line in path.read_text(encoding="utf-8", errors="replace").splitlines():
        parts = line.split()
        if not parts:
            continue
        if parts[0] == "v":
            verts.append([float(x) for x in parts[1:4]])
        elif parts[0] == "f":
            idx = []
            for token in parts[1:]:
                i = int(token.split("/")[0])
                idx.append(i - 1 if i > 0 else len(verts) + i)
            for k in range(1, len(idx) - 1):
                faces.append([idx[0], idx[k], idx[k + 1]])
    return np.asarray(verts, dtype=np.float64), np.asarray(faces, dtype=np.int64)


def read_stl(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """Vertices and triangles of a binary or ASCII STL (one vertex per corner)."""
    data = path.read_bytes()
    if len(data) >= 84:
        (count,) = struct.unpack_from("<I", data, 80)
        if 84 + 50 * count == len(data):
            rec = np.frombuffer(data, dtype=np.uint8, offset=84).reshape(count, 50)
            tri = rec[:, 12:48].copy().view("<f4").reshape(count, 3, 3).astype(np.float64)
            return tri.reshape(-1, 3), np.arange(3 * count, dtype=np.int64).reshape(-1, 3)
    pts = [
        [float(x) for x in line.split()[1:4]]
        for line in data.decode("ascii", errors="replace").splitlines()
        if line.strip().startswith("vertex")
    ]
    arr = np.asarray(pts, dtype=np.float64)
    return arr, np.arange(len(arr), dtype=np.int64).reshape(-1, 3)


def weld_vertices(verts: np.ndarray, faces: np.ndarray, tol: float = 1e-7) -> tuple:
    """Merge vertices closer than ``tol`` and drop degenerate triangles."""
    keys = np.round(verts / tol).astype(np.int64)
    _, first, inverse = np.unique(keys, axis=0, return_index=True, return_inverse=True)
    new_faces = inverse.reshape(-1)[faces]
    ok = (
        (new_faces[:, 0] != new_faces[:, 1])
        & (new_faces[:, 1] != new_faces[:, 2])
        & (new_faces[:, 0] != new_faces[:, 2])
    )
    return verts[first], new_faces[ok]


def write_stl(path: Path, verts: np.ndarray, faces: np.ndarray) -> None:
    tri = verts[faces].astype(np.float32)  # (F, 3, 3)
    normals = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    norm = np.linalg.norm(normals, axis=1, keepdims=True)
    normals = (normals / np.where(norm > 0, norm, 1)).astype(np.float32)
    rec = np.zeros(len(faces), dtype=[("n", "<f4", 3), ("v", "<f4", 9), ("a", "<u2")])
    rec["n"] = normals
    rec["v"] = tri.reshape(-1, 9)
    header = b"tooluse: decimated from robosuite 1.5.2 (MIT)".ljust(80, b" ")
    path.write_bytes(header + struct.pack("<I", len(faces)) + rec.tobytes())


def decimate(src: Path, dst: Path, max_faces: int, keep: float) -> tuple[int, int]:
    import fast_simplification

    verts, faces = read_obj(src) if src.suffix.lower() == ".obj" else read_stl(src)
    verts, faces = weld_vertices(verts, faces)
    n = len(faces)
    target = int(min(n, max(keep * n, min(max_faces, n))))
    target = min(target, max_faces) if n > max_faces else n
    if target < n:
        verts, faces = fast_simplification.simplify(verts, faces, target_count=target)
        verts, faces = weld_vertices(np.asarray(verts), np.asarray(faces, dtype=np.int64))
    dst.parent.mkdir(parents=True, exist_ok=True)
    write_stl(dst, verts, faces)
    return n, len(faces)


def convert(xml_in: Path, xml_out: Path, mesh_dir: str, max_faces: int, keep: float) -> None:
    tree = ET.parse(xml_in)
    root = tree.getroot()
    asset = root.find("asset")
    assert asset is not None
    for mesh in list(asset.findall("mesh")):
        name = mesh.get("name", "")
        if name in DROPPED_MESHES:
            asset.remove(mesh)
            continue
        src = xml_in.parent / mesh.get("file", "")
        dst_rel = f"{mesh_dir}/{name}.stl"
        before, after = decimate(src, xml_out.parent / dst_rel, max_faces, keep)
        mesh.set("file", dst_rel)
        print(f"  {name:28s} {before:6d} -> {after:5d} faces")
    for parent in root.iter():
        for geom in list(parent.findall("geom")):
            if geom.get("mesh") in DROPPED_MESHES:
                parent.remove(geom)
    comment = ET.Comment(
        " Copied from robosuite 1.5.2 (MIT, see ../LICENSE.robosuite.txt) by "
        "scripts/prepare_assets.py: meshes decimated to binary STL, torso collision mesh "
        "removed. "
    )
    root.insert(0, comment)
    xml_out.parent.mkdir(parents=True, exist_ok=True)
    tree.write(xml_out, encoding="unicode")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("source", type=Path, help="unzipped robosuite 1.5.2 wheel directory")
    parser.add_argument("--out", type=Path, default=OUT)
    parser.add_argument("--max-faces", type=int, default=1800)
    parser.add_argument("--keep", type=float, default=0.0)
    args = parser.parse_args(argv)
    pkg = args.source / "robosuite"
    robot_xml = pkg / "models" / "assets" / "robots" / "baxter" / "robot.xml"
    gripper_xml = pkg / "models" / "assets" / "grippers" / "rethink_gripper.xml"
    licences = sorted(args.source.glob("robosuite-*.dist-info/licenses/LICENSE"))
    if not robot_xml.is_file() or not gripper_xml.is_file() or not licences:
        print(f"{args.source} does not look like an unzipped robosuite wheel", file=sys.stderr)
        return 2
    for sub in ("baxter", "rethink_gripper"):
        shutil.rmtree(args.out / sub, ignore_errors=True)
    print("baxter:")
    convert(robot_xml, args.out / "baxter" / "robot.xml", "meshes", args.max_faces, args.keep)
    print("rethink gripper:")
    convert(
        gripper_xml,
        args.out / "rethink_gripper" / "gripper.xml",
        "meshes",
        args.max_faces,
        args.keep,
    )
    shutil.copyfile(licences[0], args.out / "LICENSE.robosuite.txt")
    total = sum(p.stat().st_size for p in args.out.rglob("*") if p.is_file())
    print(f"assets: {total / 1e6:.2f} MB in {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
