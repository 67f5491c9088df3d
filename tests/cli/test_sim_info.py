from typer.testing import CliRunner

from tooluse.cli import app
from tooluse.sim import native

runner = CliRunner()


def test_sim_info_tells_the_versions_and_the_compiled_queries() -> None:
    r = runner.invoke(app, ["sim", "info"], env={"COLUMNS": "200"})
    assert r.exit_code == 0, r.output
    for word in ("mujoco", "mink", "daqp", "compiled pair queries", native.status()):
        assert word in r.output
