"""Converting logs into LeRobot datasets: topic mappings, clocks, frame plans, resampling, features, the conversion.

One log: `mapping` says which topics feed which roles (a preset or a YAML file), `convert_plan` reads every
non-image sample and plans the frame grid (per-role clocks from `clock`, resampling from `resample`),
`dataset_features` declares the LeRobot features and `observation.state` from the roles present, and `convert_log`
decodes the kept images and writes the episodes through `travdata.io.dataset.writer`. Many logs: `convert_many`
converts each in a worker and merges them into one dataset, written only when every log succeeded. `sample_log`
writes the synthetic log (every signal a known function of time) that the quick start, the converter's tests and
bench/convert.py convert; it sits here, not in `logs/`, because it encodes depth with `travdata.io.decode`, which
imports `logs/`.

Above `travdata.io.logs`, `travdata.io.decode` and `travdata.io.dataset`; none of them imports this package.
Nothing is re-exported here: whoever imports one module of a package runs its `__init__` first, so exports would
make the pure-numpy `resample` or the `sample_log` of `travdata convert sample-log` load the whole converter
(rosbags, the dataset writer, the worker pool). Import from the modules: `convert_many.convert_logs`,
`convert_log.ConvertOptions`, `mapping.load_mapping`, `dataset_features.DepthStorage`.
"""

__all__: list[str] = []
