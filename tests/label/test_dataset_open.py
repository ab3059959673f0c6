"""Opening a local dataset (`LocalDataset`, `open_local_dataset`): a damaged one is one error naming it and the
file, and nothing goes online."""

from __future__ import annotations

import json
import shutil
import socket
from pathlib import Path

import pytest

from travdata.io.dataset import DatasetFileError, LocalDataset, hub_offline, open_local_dataset

DATA = Path("data/chunk-000/file-000.parquet")
EPISODES = Path("meta/episodes/chunk-000/file-000.parquet")
VIDEO = Path("videos/observation.images.rgb/chunk-000/file-000.mp4")


@pytest.fixture
def no_network(monkeypatch) -> list[tuple]:
    """Every attempt to resolve a host or open a connection, recorded and refused."""
    attempts: list[tuple] = []

    def refuse(*args, **kwargs):
        attempts.append(args[1:] if args and isinstance(args[0], socket.socket) else args)
        raise OSError("network access attempted in a test")

    monkeypatch.setattr(socket.socket, "connect", refuse)
    monkeypatch.setattr(socket.socket, "connect_ex", refuse)
    monkeypatch.setattr(socket, "getaddrinfo", refuse)
    monkeypatch.setattr(socket, "create_connection", refuse)
    return attempts


def _truncate(path: Path) -> None:
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])


def _set_info(root: Path, **changes) -> None:
    info = json.loads((root / "meta/info.json").read_text())
    info.update(changes)
    (root / "meta/info.json").write_text(json.dumps(info))


DAMAGE = {
    "no info.json": (lambda r: (r / "meta/info.json").unlink(), "no meta/info.json"),
    "info.json not JSON": (lambda r: (r / "meta/info.json").write_text("{"), "meta/info.json cannot be read"),
    "info.json a list": (lambda r: (r / "meta/info.json").write_text("[]"), "not a JSON object"),
    "old format": (lambda r: _set_info(r, codebase_version="v2.1"), "LeRobot format v2.1"),
    "frame count": (lambda r: _set_info(r, total_frames=7), "says 7"),
    "fps text": (lambda r: _set_info(r, fps="ten"), "fps is 'ten'"),
    "truncated data": (lambda r: _truncate(r / DATA), f"{DATA} is not a readable parquet file"),
    "no data": (lambda r: (r / DATA).unlink(), "data/ holds no parquet file"),
    "truncated episodes": (lambda r: _truncate(r / EPISODES), f"{EPISODES} is not a readable parquet file"),
    "no tasks": (lambda r: (r / "meta/tasks.parquet").unlink(), "meta/tasks.parquet is missing"),
    "no video": (lambda r: (r / VIDEO).unlink(), f"{VIDEO} (the observation.images.rgb video) is missing"),
    "empty video": (lambda r: (r / VIDEO).write_bytes(b""), f"{VIDEO} (the observation.images.rgb video) is empty"),
    "truncated video": (lambda r: _truncate(r / VIDEO), "ends at 2.40 s but its episodes need 4.80 s"),
    "not a video": (lambda r: (r / VIDEO).write_text("hello"), "is not a readable video"),
}


@pytest.mark.parametrize("case", sorted(DAMAGE))
def test_damaged_dataset_is_one_line_naming_it_and_what_is_wrong(dataset_root, tmp_path, no_network, case):
    root = tmp_path / "damaged"
    shutil.copytree(dataset_root, root)
    damage, fragment = DAMAGE[case]
    damage(root)
    before = sorted(p.relative_to(root) for p in root.rglob("*"))
    with pytest.raises(DatasetFileError) as info:
        LocalDataset(root)
    message = str(info.value)
    assert str(root) in message and fragment in message, message
    assert "\n" not in message
    assert no_network == []
    assert sorted(p.relative_to(root) for p in root.rglob("*")) == before


@pytest.mark.parametrize("given", ["missing", "file"])
def test_a_path_that_is_no_folder_is_named(tmp_path, no_network, given):
    path = tmp_path / "x"
    if given == "file":
        path.write_text("not a dataset")
    with pytest.raises(DatasetFileError, match="does not exist" if given == "missing" else "is a file"):
        open_local_dataset(path)
    assert no_network == []


def test_what_the_checks_miss_still_fails_offline(dataset_root, tmp_path, monkeypatch, no_network):
    """With travdata's checks skipped, LeRobot would ask the Hub for the missing data: offline it cannot."""
    import travdata.io.dataset.check as check
    import travdata.io.dataset.reader as reader

    root = tmp_path / "damaged"
    shutil.copytree(dataset_root, root)
    (root / DATA).unlink()
    monkeypatch.setattr(reader, "check_local_dataset", lambda r, v=True: check.read_info(r))
    with pytest.raises(DatasetFileError, match="cannot be opened"):
        open_local_dataset(root)
    assert no_network == []
    assert not (root / ".cache").exists()  # nothing downloaded into the user's folder


def test_hub_offline_refuses_hub_requests_before_any_connection_and_restores_settings(monkeypatch, no_network):
    import huggingface_hub
    import huggingface_hub.constants as hub_constants
    from huggingface_hub.errors import OfflineModeIsEnabled

    monkeypatch.delenv("HF_HUB_OFFLINE", raising=False)
    monkeypatch.setattr(hub_constants, "HF_HUB_OFFLINE", False)
    with hub_offline():
        import os

        assert os.environ["HF_HUB_OFFLINE"] == "1" and os.environ["HF_DATASETS_OFFLINE"] == "1"
        with pytest.raises(OfflineModeIsEnabled):
            huggingface_hub.HfApi().list_repo_refs("local/dataset", repo_type="dataset")
    assert no_network == []
    assert hub_constants.HF_HUB_OFFLINE is False
    assert "HF_HUB_OFFLINE" not in __import__("os").environ


def test_an_intact_dataset_opens_with_depth_stats_in_the_stored_unit(dataset_root, no_network):
    ds = open_local_dataset(dataset_root)
    stored = json.loads((dataset_root / "meta/stats.json").read_text())
    assert ds.meta.total_frames == 48
    assert ds.meta.stats["action"]["max"].tolist() == stored["action"]["max"]
    assert no_network == []


def test_numeric_readers_do_not_read_videos_but_need_them_present(dataset_root, tmp_path, no_network):
    root = tmp_path / "ds"
    shutil.copytree(dataset_root, root)
    _truncate(root / VIDEO)
    assert len(LocalDataset(root, check_videos=False).episodes) == 2
    (root / VIDEO).unlink()
    with pytest.raises(DatasetFileError, match="is missing"):
        LocalDataset(root, check_videos=False)
    assert no_network == []
