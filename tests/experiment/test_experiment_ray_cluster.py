"""``--backend ray`` on a real cluster: a Ray head started with ``ray start`` on the
loopback address, a small protocol sent to it with ``ray_address``, and the rows compared
with the local pool's, computed in the same test (the small protocol of
test_experiment_identity.py).

Skipped when ray (the optional ``ray`` extra) is not installed. The head runs in a session
of its own and the teardown ends exactly that session's processes.
"""

from __future__ import annotations

import os
import secrets
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from tooluse.experiment.trial import sim_available

HAVE_SIM, MISSING = sim_available()
SRC = Path(__file__).resolve().parents[2] / "src"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _session_pids(sid: int) -> list[int]:
    """Processes of session ``sid`` (the head and every process it started)."""
    out = subprocess.run(["ps", "-e", "-o", "pid=,sid="], capture_output=True, text=True)
    pids = []
    for line in out.stdout.splitlines():
        parts = line.split()
        if len(parts) == 2 and int(parts[1]) == sid:
            pids.append(int(parts[0]))
    return pids


def _stop(head: subprocess.Popen[bytes]) -> None:
    sid = head.pid  # start_new_session: the head leads its own session
    for sig in (signal.SIGTERM, signal.SIGKILL):
        for pid in _session_pids(sid):
            try:
                os.kill(pid, sig)
            except ProcessLookupError:
                pass
        deadline = time.monotonic() + 15
        while _session_pids(sid) and time.monotonic() < deadline:
            time.sleep(0.2)
        if not _session_pids(sid):
            break
    head.wait(timeout=10)


#: The driver, in a process of its own: Ray keeps a process's authentication token once it
#: has read it, so a driver in this process would leave a token behind for the tests after
#: it (a local ``ray.init`` then fails with ``InvalidAuthToken``).
DRIVER = """
import sys
from tooluse.experiment import run_protocol
run_protocol("paper", sys.argv[1], tools=["glue-pen"], configs=["c00", "c01"],
             execution="aware-noreplan", backend="ray", ray_address=sys.argv[2],
             progress=False, video=False, timelines=False)
"""
PROBE = "import ray, sys; ray.init(address=sys.argv[1], log_to_driver=False); ray.shutdown()"


@pytest.fixture(scope="module")
def ray_head() -> Iterator[tuple[str, dict[str, str]]]:
    pytest.importorskip("ray", reason="ray is an optional extra (pip install 'tooluse[ray]')")
    ray_bin = shutil.which("ray", path=str(Path(sys.executable).parent)) or shutil.which("ray")
    if ray_bin is None:
        pytest.skip("the ray command is not installed beside this Python")
    port = _free_port()
    temp = tempfile.mkdtemp(prefix="ray-")  # short: Ray's socket paths must stay < 108 chars
    # Ray 2.61 starts clusters with token authentication: the head and the driver share a
    # token made for this test (a real cluster copies one to every node)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(
        [str(SRC), *filter(None, [os.environ.get("PYTHONPATH")])]), "RAY_USAGE_STATS_ENABLED": "0",
        "RAY_AUTH_TOKEN": os.environ.get("RAY_AUTH_TOKEN") or secrets.token_hex(32)}
    head = subprocess.Popen(
        [ray_bin, "start", "--head", f"--port={port}", "--node-ip-address=127.0.0.1",
         "--num-cpus=2", "--include-dashboard=false", "--disable-usage-stats",
         f"--temp-dir={temp}", "--block"],
        env=env, start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
    )
    address = f"127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + 120
        while True:  # the head is up once a driver can connect
            if head.poll() is not None:
                err = head.stderr.read().decode(errors="replace") if head.stderr else ""
                pytest.skip(f"ray start --head failed: {err[-500:]}")
            probe = subprocess.run([sys.executable, "-c", PROBE, address], env=env,
                                   capture_output=True, text=True, timeout=120)
            if probe.returncode == 0:
                break
            if time.monotonic() > deadline:
                raise AssertionError(f"no driver could connect to {address}: "
                                     f"{probe.stderr[-1000:]}")
            time.sleep(1.0)
        yield address, env
    finally:
        _stop(head)
        shutil.rmtree(temp, ignore_errors=True)


def _drive(out: Path, address: str, env: dict[str, str]) -> list[dict[str, object]]:
    from tooluse.experiment.runner import load_results

    done = subprocess.run([sys.executable, "-c", DRIVER, str(out), address], env=env,
                          capture_output=True, text=True, timeout=1200)
    assert done.returncode == 0, done.stderr[-3000:]
    return load_results(out / "paper-aware-noreplan-execution")


@pytest.mark.skipif(not HAVE_SIM, reason=f"the simulator pieces are not all built: {MISSING}")
def test_a_protocol_on_a_ray_cluster_gives_the_local_pools_rows(
        ray_head: tuple[str, dict[str, str]], tmp_path: Path) -> None:
    from test_experiment_identity import COLUMNS, small_protocol  # this folder is on sys.path

    address, env = ray_head
    want = small_protocol(tmp_path / "local", workers=2)  # the local pool's rows
    rows = _drive(tmp_path / "cluster", address, env)
    assert len(rows) == 4
    for row in rows:
        assert {c: row[c] for c in COLUMNS} == want[row["key"]], row["key"]
    # a resume against the cluster finds every run stored and runs nothing
    again = _drive(tmp_path / "cluster", address, env)
    assert [r["key"] for r in again] == [r["key"] for r in rows]
    assert [r["wall_time_s"] for r in again] == [r["wall_time_s"] for r in rows]


def test_a_worker_without_the_demonstrations_stops_instead_of_teaching_anew(
        tmp_path: Path) -> None:
    """A node that cannot see the results directory must not teach a demonstration of its
    own (another seed: other rows); the run raises instead and nothing is stored."""
    from tooluse.experiment.scenarios import paper_protocol
    from tooluse.experiment.trial import TrialSetup, load_demonstration_for

    spec = paper_protocol(("glue-pen",), ("dmp",), configs=["c00"])[0]
    with pytest.raises(FileNotFoundError, match="every node mounts"):
        load_demonstration_for(spec, TrialSetup(demo_dir=str(tmp_path / "elsewhere")))
