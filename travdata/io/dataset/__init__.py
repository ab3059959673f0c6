"""The dataset facade: open a local LeRobot dataset (checked, offline) and read it in one row order; write one.

Rows come by episode_index, then frame_index (`LocalDataset`); `travdata.io.dataset.writer` and
`travdata.io.dataset.edit` hold travdata's adjustments of LeRobot's writer and dataset tools.
"""

from travdata.io.dataset.check import (
    REPO_ID,
    check_local_dataset,
    depth_keys,
    hub_offline,
    read_info,
    stored_depth_unit,
)
from travdata.io.dataset.errors import DatasetFileError
from travdata.io.dataset.reader import (
    TRAVDATA_META_FILE,
    Episode,
    LocalDataset,
    open_local_dataset,
)

__all__ = [
    "REPO_ID",
    "TRAVDATA_META_FILE",
    "DatasetFileError",
    "Episode",
    "LocalDataset",
    "check_local_dataset",
    "depth_keys",
    "hub_offline",
    "open_local_dataset",
    "read_info",
    "stored_depth_unit",
]
