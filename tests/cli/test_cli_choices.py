"""Every option with a fixed set of values is an enum: --help lists the values, and they are the library's.

The CLI writes the values out (so `travdata --help` imports no numpy, torch or MuJoCo); these tests keep them
equal to the library's tuples, in the library's order.
"""

from __future__ import annotations

import re
import subprocess
import sys

import pytest
from travdata.cli import estimator as cli_estimator
from travdata.cli import relabel as cli_relabel
from travdata.cli import sim as cli_sim
from travdata.cli.app import app
from typer.testing import CliRunner

from travdata.label import estimator_file, network
from travdata.sim import camera, demonstrators, record, scene

runner = CliRunner()


@pytest.mark.parametrize(
    ("choices", "library"),
    [
        (cli_sim.Scene, scene.SCENE_NAMES),
        (cli_sim.Demonstrator, demonstrators.DEMONSTRATORS),
        (cli_sim.RecordFormat, record.RECORD_FORMATS),
        (cli_sim.CameraBackend, camera.BACKENDS),
        (cli_estimator.Method, estimator_file.METHODS),
        (cli_estimator.Activation, network.ACTIVATIONS),
        (cli_relabel.Inference, estimator_file.INFERENCE_MODES),
    ],
)
def test_option_choices_are_the_library_values(choices, library: tuple[str, ...]) -> None:
    assert [c.value for c in choices] == list(library)


def _help(*command: str) -> str:
    result = runner.invoke(app, [*command, "--help"], env={"COLUMNS": "250", "TERMINAL_WIDTH": "250"})
    assert result.exit_code == 0, result.output
    return result.output


@pytest.mark.parametrize(
    ("command", "option", "choices"),
    [
        (("sim", "record"), "--scene", cli_sim.Scene),
        (("sim", "record"), "--demonstrator", cli_sim.Demonstrator),
        (("sim", "record"), "--format", cli_sim.RecordFormat),
        (("sim", "record"), "--camera-backend", cli_sim.CameraBackend),
        (("sim", "view"), "--scene", cli_sim.Scene),
        (("estimator", "fit"), "--method", cli_estimator.Method),
        (("estimator", "import"), "--activation", cli_estimator.Activation),
        (("relabel", "rewards"), "--inference", cli_relabel.Inference),
    ],
)
def test_help_lists_every_choice_beside_its_option(command: tuple[str, ...], option: str, choices) -> None:
    line = next(line for line in _help(*command).splitlines() if re.search(rf"{option}\b", line))
    listed = re.search(r"\[([^\]]*)\]", line.replace("<", "[").replace(">", "]"))
    assert listed is not None, line
    assert listed.group(1).split("|") == [c.value for c in choices], line


@pytest.mark.parametrize(
    ("args", "option"),
    [
        (["sim", "record", "-o", "x.mcap", "--scene", "moon"], "--scene"),
        (["sim", "record", "-o", "x.mcap", "--demonstrator", "robot"], "--demonstrator"),
        (["sim", "view", "--scene", "moon"], "--scene"),
        (["estimator", "fit", "-o", "e.safetensors", "--method", "magic"], "--method"),
        (["relabel", "rewards", "ds", "-e", "builtin", "-o", "out", "--inference", "fast"], "--inference"),
    ],
)
def test_a_value_outside_the_choices_is_refused_before_any_work(tmp_path, monkeypatch, args: list[str],
                                                                 option: str) -> None:
    monkeypatch.chdir(tmp_path)  # the outputs named above are relative: nothing may appear here
    result = runner.invoke(app, args, env={"COLUMNS": "250"})
    assert result.exit_code == 2 and option in result.output, result.output
    assert list(tmp_path.iterdir()) == []


def test_help_imports_no_heavy_module() -> None:
    """`travdata --help` and every group's help load the CLI without numpy, torch, MuJoCo or LeRobot."""
    code = (
        "import sys\n"
        "from travdata.cli.app import app\n"
        "heavy = [m for m in ('numpy', 'torch', 'mujoco', 'lerobot', 'datasets') if m in sys.modules]\n"
        "assert not heavy, heavy\n"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
