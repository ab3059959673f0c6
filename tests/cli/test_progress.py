"""Progress helpers: `phase` for steps without counts, and `quiet_lerobot` scoping LeRobot's bars off."""

from __future__ import annotations

import os

import pytest
from rich.console import Console
from travdata.cli.line_progress import phase
from travdata.cli.output import jsonable, quiet_lerobot


def test_phase_prints_a_start_and_a_done_line_when_not_a_terminal() -> None:
    console = Console(record=True, width=200, force_terminal=False)
    with phase(console, "fitting run[1]"):
        pass
    lines = console.export_text().splitlines()
    assert lines[0] == "fitting run[1] ..." and lines[1].startswith("fitting run[1]: done (")
    assert len(lines) == 2


def test_phase_on_a_terminal_ends_with_done_and_the_elapsed_time() -> None:
    console = Console(record=True, width=200, force_terminal=True)
    with phase(console, "recording 2 s"):
        pass
    assert "done recording 2 s 0:00:00" in console.export_text().splitlines()[-1]


def test_phase_prints_no_done_line_when_the_step_fails() -> None:
    console = Console(record=True, width=200, force_terminal=False)
    with pytest.raises(RuntimeError), phase(console, "fitting"):
        raise RuntimeError("boom")
    assert console.export_text().splitlines() == ["fitting ..."]


@pytest.mark.parametrize("before", [None, "0"])
def test_quiet_lerobot_turns_the_bars_off_and_back(monkeypatch: pytest.MonkeyPatch, before: str | None) -> None:
    import datasets
    from huggingface_hub.utils import are_progress_bars_disabled

    if before is None:
        monkeypatch.delenv("TQDM_DISABLE", raising=False)
    else:
        monkeypatch.setenv("TQDM_DISABLE", before)
    datasets.enable_progress_bars()
    with quiet_lerobot():
        assert os.environ["TQDM_DISABLE"] == "1"
        assert not datasets.is_progress_bar_enabled() and are_progress_bars_disabled()
    assert os.environ.get("TQDM_DISABLE") == before
    assert datasets.is_progress_bar_enabled()


def test_jsonable_makes_strict_json() -> None:
    from pathlib import Path

    import numpy as np

    value = {"p": Path("a/b"), "x": np.float32(0.5), "n": float("nan"), "a": np.arange(3), 1: (np.int64(2),)}
    assert jsonable(value) == {"p": "a/b", "x": 0.5, "n": None, "a": [0, 1, 2], "1": [2]}
