"""Reading robot logs (ROS1, ROS2, MCAP), decoding messages, and writing LeRobot datasets; nothing of travdata above.

Subpackages, by concern, each importing only those before it:
  * `logs/`: raw access to ROS logs (readers behind one protocol, typestores, travdata's message types, the writer);
  * `decode/`: message objects to arrays and records, and the role table;
  * `dataset/`: the dataset facade (open, check, read in one row order) and travdata's use of LeRobot's writer;
  * `convert/`: logs to datasets (mappings, clocks, frame plans, resampling, features, one log or many, the
    sample log).

What the subpackages and the layers above share stays here: `features` (every feature name), `timefmt` (times
in messages), `output_dir` (the output rule), `worker_pool` (the one executor), `provenance`. So do
`planner_reward` and `critic_obs`: the simulator and relabelling must compute them alike, and `sim` and `label`
may not import each other, so they live in the layer both use, beside the feature names they read.
"""

__all__: list[str] = []
