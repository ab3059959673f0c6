"""The output rule: no output is, contains or lies inside an input; --overwrite replaces only datasets."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from travdata.errors import ConfigError
from travdata.io.output_dir import check_output_dir, check_output_file, check_output_log, is_dataset_dir


def _dataset(path: Path) -> Path:
    (path / "meta").mkdir(parents=True)
    (path / "meta" / "info.json").write_text("{}")
    return path


@pytest.fixture
def logs(tmp_path: Path) -> Path:
    """A log folder with one log file in it."""
    folder = tmp_path / "logs"
    folder.mkdir()
    (folder / "run.mcap").write_bytes(b"log")
    return folder


def test_is_dataset_dir_needs_meta_info(tmp_path: Path) -> None:
    assert is_dataset_dir(_dataset(tmp_path / "ds"))
    (tmp_path / "plain" / "meta").mkdir(parents=True)
    assert not is_dataset_dir(tmp_path / "plain")
    assert not is_dataset_dir(tmp_path / "missing")
    (tmp_path / "file").write_text("x")
    assert not is_dataset_dir(tmp_path / "file")


def test_new_folder_outside_inputs_is_allowed(tmp_path: Path, logs: Path) -> None:
    check_output_dir(tmp_path / "new" / "ds", [logs / "run.mcap"], overwrite=False)


def test_subfolder_of_log_folder_is_allowed_when_inputs_are_files(logs: Path) -> None:
    check_output_dir(logs / "ds", [logs / "run.mcap"], overwrite=False)


@pytest.mark.parametrize("overwrite", [False, True])
@pytest.mark.parametrize(
    ("out", "inputs", "why"),
    [
        ("logs", ["logs"], "is the input"),
        ("logs/run.mcap", ["logs/run.mcap"], "is the input"),
        ("logs", ["logs/run.mcap"], "contains the input"),
        (".", ["logs/run.mcap"], "contains the input"),
        ("logs/ds", ["logs"], "is inside the input"),
    ],
)
def test_output_overlapping_an_input_is_refused(tmp_path: Path, logs: Path, monkeypatch: pytest.MonkeyPatch,
                                                out: str, inputs: list[str], why: str, overwrite: bool) -> None:
    monkeypatch.chdir(tmp_path)
    with pytest.raises(ConfigError, match=why) as info:
        check_output_dir(Path(out), [Path(p) for p in inputs], overwrite=overwrite)
    assert str(info.value).startswith(f"--out {out}")
    assert "\n" not in str(info.value)


def test_output_that_is_a_dataset_containing_an_input_is_refused(tmp_path: Path) -> None:
    ds = _dataset(tmp_path / "ds")
    (ds / "run.mcap").write_bytes(b"log")
    with pytest.raises(ConfigError, match="contains the input"):
        check_output_dir(ds, [ds / "run.mcap"], overwrite=True)


def test_symlink_to_an_input_folder_is_followed(tmp_path: Path, logs: Path) -> None:
    link = tmp_path / "alias"
    link.symlink_to(logs, target_is_directory=True)
    with pytest.raises(ConfigError, match=f"contains the input .*which is {re.escape(str(logs))}"):
        check_output_dir(tmp_path, [link / "run.mcap"], overwrite=True)
    with pytest.raises(ConfigError, match=f"which is {re.escape(str(logs.resolve()))}.*is the input"):
        check_output_dir(tmp_path / "x" / ".." / "logs", [logs], overwrite=True)


def test_output_that_is_a_symlink_is_refused(tmp_path: Path) -> None:
    ds = _dataset(tmp_path / "ds")
    link = tmp_path / "link"
    link.symlink_to(ds, target_is_directory=True)
    with pytest.raises(ConfigError, match="symbolic link"):
        check_output_dir(link, [], overwrite=True)


def test_existing_output_without_overwrite_is_refused(tmp_path: Path) -> None:
    ds = _dataset(tmp_path / "ds")
    with pytest.raises(ConfigError, match=r"already exists.*--overwrite"):
        check_output_dir(ds, [], overwrite=False)


@pytest.mark.parametrize("content", ["empty", "files", "meta-without-info"])
def test_existing_non_dataset_folder_is_refused_even_with_overwrite(tmp_path: Path, content: str) -> None:
    folder = tmp_path / "photos"
    folder.mkdir()
    if content == "files":
        (folder / "holiday.jpg").write_bytes(b"jpg")
    elif content == "meta-without-info":
        (folder / "meta").mkdir()
    with pytest.raises(ConfigError, match="not a dataset"):
        check_output_dir(folder, [], overwrite=True)


def test_existing_file_is_refused_as_output_folder_even_with_overwrite(tmp_path: Path) -> None:
    (tmp_path / "notes.txt").write_text("keep me")
    with pytest.raises(ConfigError, match="is a file"):
        check_output_dir(tmp_path / "notes.txt", [], overwrite=True)


def test_existing_dataset_with_overwrite_is_allowed(tmp_path: Path, logs: Path) -> None:
    check_output_dir(_dataset(tmp_path / "ds"), [logs / "run.mcap"], overwrite=True)


def test_what_names_the_option(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match=r"^--dataset-out "):
        check_output_dir(_dataset(tmp_path / "ds"), [], overwrite=False, what="--dataset-out")


def test_new_output_file_is_allowed(tmp_path: Path, logs: Path) -> None:
    check_output_file(tmp_path / "est.json", [logs / "run.mcap"], overwrite=False)


@pytest.mark.parametrize("overwrite", [False, True])
def test_output_file_that_is_an_input_is_refused(logs: Path, overwrite: bool) -> None:
    with pytest.raises(ConfigError, match="is the input"):
        check_output_file(logs / "run.mcap", [logs / "run.mcap"], overwrite=overwrite)


def test_output_file_through_a_symlink_to_an_input_is_refused(tmp_path: Path, logs: Path) -> None:
    link = tmp_path / "alias.mcap"
    link.symlink_to(logs / "run.mcap")
    with pytest.raises(ConfigError, match="is the input"):
        check_output_file(link, [logs / "run.mcap"], overwrite=True)


def test_output_file_inside_an_input_folder_is_refused(logs: Path) -> None:
    with pytest.raises(ConfigError, match="is inside the input"):
        check_output_file(logs / "est.json", [logs], overwrite=False)


@pytest.mark.parametrize("overwrite", [False, True])
def test_output_file_that_is_a_folder_is_refused(tmp_path: Path, overwrite: bool) -> None:
    with pytest.raises(ConfigError, match="is a folder"):
        check_output_file(tmp_path, [], overwrite=overwrite)


def test_existing_output_file_needs_overwrite(tmp_path: Path) -> None:
    (tmp_path / "est.json").write_text("{}")
    with pytest.raises(ConfigError, match="already exists"):
        check_output_file(tmp_path / "est.json", [], overwrite=False)
    check_output_file(tmp_path / "est.json", [], overwrite=True)


def _rosbag2(path: Path) -> Path:
    path.mkdir()
    (path / "metadata.yaml").write_text("rosbag2_bagfile_information: {}\n")
    return path


def test_existing_rosbag2_folder_may_be_replaced_with_overwrite(tmp_path: Path) -> None:
    check_output_log(_rosbag2(tmp_path / "run"), [], overwrite=True, folder=True)


def test_existing_rosbag2_folder_needs_overwrite(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="already exists"):
        check_output_log(_rosbag2(tmp_path / "run"), [], overwrite=False, folder=True)


@pytest.mark.parametrize("dataset", [False, True])
def test_folder_that_is_not_a_rosbag2_log_is_never_replaced(tmp_path: Path, dataset: bool) -> None:
    folder = _dataset(tmp_path / "run") if dataset else tmp_path / "run"
    folder.mkdir(exist_ok=True)
    with pytest.raises(ConfigError, match="not a rosbag2 log"):
        check_output_log(folder, [], overwrite=True, folder=True)


def test_file_log_follows_the_file_rule(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="is a folder"):
        check_output_log(tmp_path, [], overwrite=True, folder=False)
    check_output_log(tmp_path / "run.mcap", [], overwrite=False, folder=False)
