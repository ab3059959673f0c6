"""LeRobot's streaming encoder drops frames when it falls behind; travdata's writer must wait instead, and report
an encoder failure as a travdata error."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import av
import numpy as np
import pytest
from convert_helpers import convert, sample_log

from travdata.errors import TravdataError
from travdata.io.convert import convert_log as convert_log_module
from travdata.io.convert.sample_log import SampleLogSpec
from travdata.io.dataset.writer import create_lossless_writer, depth_encoder_config


def test_no_frame_is_dropped_when_the_encoder_falls_behind(tmp_path: Path) -> None:
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    h, w, n = 240, 320, 16
    features = {
        "observation.images.depth": {"dtype": "video", "shape": (h, w, 1), "names": ["height", "width", "channels"],
                                     "info": {"is_depth_map": True}},
    }
    # A one-frame queue and a deliberately slow encoder with almost no lookahead buffer: frames arrive far
    # faster than they are encoded, and LeRobot's own streaming writer drops about a third of them here.
    slow = dataclasses.replace(
        depth_encoder_config(8.19), preset="slower",
        extra_options={"x265-params": "lossless=1:log-level=error:rc-lookahead=2:bframes=0"},
    )
    dataset = create_lossless_writer(LeRobotDataset, "local/drop", fps=5, features=features, root=tmp_path / "ds",
                                     depth_encoder=slow, encoder_queue_maxsize=1)
    rng = np.random.default_rng(0)
    for _ in range(n):
        depth = rng.uniform(0.5, 5.0, size=(h, w, 1)).astype(np.float32)
        dataset.add_frame({"observation.images.depth": depth, "task": "t"})
    dataset.save_episode()
    dataset.finalize()
    video = next((tmp_path / "ds" / "videos").rglob("*.mp4"))
    with av.open(str(video)) as container:
        frames = sum(1 for _ in container.decode(video=0))
    assert frames == n


def test_an_encoder_failure_is_a_travdata_error_naming_the_log(tmp_path: Path,
                                                                monkeypatch: pytest.MonkeyPatch) -> None:
    # SVT-AV1 refuses more than 240 fps; lift travdata's own check to reach the encoder's failure path.
    monkeypatch.setattr(convert_log_module, "MAX_FPS", 1000)
    log = sample_log(tmp_path, "mcap", SampleLogSpec(duration_s=0.5))
    with pytest.raises(TravdataError) as err:
        convert([log], tmp_path / "out", fps=300.0)
    assert str(log) in str(err.value) and "video encoder failed" in str(err.value)
    assert not (tmp_path / "out").exists()
