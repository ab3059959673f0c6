"""Reading and writing ROS logs: ROS1 bags, rosbag2 folders and plain MCAP files, raw access only (nothing decoded).

`open_log` picks the backend for a log (`rosbags_reader`: ROS1 and rosbag2; `mcap_reader`: plain MCAP) and groups
the user's paths into logs; every backend streams the records of `log_types` (`TopicInfo`, `LogMessage`) behind the
small `LogReader` protocol. `typestores` builds the rosbags typestores (standard messages, travdata's own types from
`msgs`, a log's own definitions); `log_writer` writes every format travdata reads; `log_inventory` is what
`travdata convert inspect` reports. Decoding messages is `travdata.io.decode`'s, a plug-in on top of this.

Only the records and the reader protocol are exported here: `travdata.io.decode` imports them, so this package's
import must stay as light as `log_types` (importing the readers here would load rosbags and mcap with every
decoder, and undo `open_log`'s lazy mcap import that keeps `convert inspect` of a bag quick). Import a reader or
the writer from its module.
"""

from travdata.io.logs.log_types import LogMessage, LogReader, TopicInfo, normalize_msgtype

__all__ = ["LogMessage", "LogReader", "TopicInfo", "normalize_msgtype"]
