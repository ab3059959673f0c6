"""Copy an MCAP file message by message with one edit: channels left out, or one extra channel added.

Several tests need a real log that differs from a sample log in one way (an undecodable protobuf channel, a
schemaless JSON channel, no frame topics). They copy it with mcap's own reader and writer: same log and
publish times, same bytes, same channel metadata, and the file's metadata records.
"""

from __future__ import annotations

from collections.abc import Collection
from dataclasses import dataclass
from pathlib import Path

from mcap.reader import make_reader
from mcap.writer import Writer


@dataclass(frozen=True)
class ExtraChannel:
    """A channel to add to the copy, with the same payload in every message."""

    topic: str
    message_encoding: str
    payload: bytes
    schema: tuple[str, str, bytes] | None = None
    """(name, encoding, data) of its schema; None for a schemaless channel (schema id 0)."""
    after_topic: str | None = None
    """Write one message right after each message of this topic (at its log time) ..."""
    times_ns: tuple[int, ...] = ()
    """... and/or one at each of these log times, after the copied messages."""


def copy_mcap(
    src: Path,
    dst: Path,
    *,
    drop: Collection[str] = (),
    extra: ExtraChannel | None = None,
    log_time_order: bool = True,
) -> Path:
    """Write `src` to `dst` without the channels on the topics `drop`, with `extra` added; returns `dst`."""
    with Path(src).open("rb") as stream, Path(dst).open("wb") as out:
        reader = make_reader(stream)
        writer = Writer(out)
        writer.start(profile=reader.get_header().profile, library="travdata tests")
        extra_id = None
        if extra is not None:
            schema_id = writer.register_schema(*extra.schema) if extra.schema is not None else 0
            extra_id = writer.register_channel(extra.topic, extra.message_encoding, schema_id)
        schemas: dict[int, int] = {}
        channels: dict[int, int] = {}
        for schema, channel, message in reader.iter_messages(log_time_order=log_time_order):
            if channel.topic in drop:
                continue
            if channel.id not in channels:
                if schema is not None and schema.id not in schemas:
                    schemas[schema.id] = writer.register_schema(schema.name, schema.encoding, schema.data)
                schema_id = schemas[schema.id] if schema is not None else 0
                channels[channel.id] = writer.register_channel(
                    channel.topic, channel.message_encoding, schema_id, channel.metadata
                )
            writer.add_message(channels[channel.id], message.log_time, message.data, message.publish_time)
            if extra is not None and channel.topic == extra.after_topic:
                writer.add_message(extra_id, message.log_time, extra.payload, message.log_time)
        if extra is not None:
            for t_ns in extra.times_ns:
                writer.add_message(extra_id, t_ns, extra.payload, t_ns)
        for record in reader.iter_metadata():
            writer.add_metadata(record.name, record.metadata)
        writer.finish()
    return Path(dst)


__all__ = ["ExtraChannel", "copy_mcap"]
