"""rosbags typestores: the standard ROS messages plus travdata's own types, and a log's own definitions.

`default_typestore` holds the types travdata writes with and falls back to. `register_definitions` builds the
typestore a reader deserialises with from the definitions a log stores per connection. One empty, missing or
broken definition (rosbag2 stores an empty one when a custom type was not available at record time) does not
fail the log: the other definitions are registered and that connection is reported with the reason.
"""

from __future__ import annotations

from collections.abc import Hashable, Iterable, Mapping
from dataclasses import dataclass, field
from functools import cache
from typing import Any, Literal

from rosbags.typesys import Stores, get_types_from_idl, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

from travdata.io.logs.log_types import normalize_msgtype
from travdata.io.logs.msgs import CUSTOM_MSG_DEFINITIONS, ROS1_STANDARD_GAPS

_IDL_SEPARATOR = "=" * 80 + "\n"


@cache
def default_typestore(ros1: bool) -> Typestore:
    """ROS1 Noetic or ROS2 Humble types plus travdata_msgs, for logs that embed no definitions and for writing."""
    store = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE)
    # rosbags' Noetic store lacks some standard types (tf2_msgs/TFMessage) that ROS1 logs use
    extra = {**CUSTOM_MSG_DEFINITIONS, **(ROS1_STANDARD_GAPS if ros1 else {})}
    for name, text in extra.items():
        store.register(get_types_from_msg(text, name))
    return store


@dataclass(frozen=True)
class Definition:
    """The message definition a log stores for one connection (channel)."""

    msgtype: str
    """Type name in any spelling ('pkg/Type' or 'pkg/msg/Type')."""
    fmt: Literal["msg", "idl", "none"]
    """'msg' (.msg text, ROS1 or ROS2, dependencies appended), 'idl' (ROS2 IDL) or 'none' (nothing stored)."""
    text: str = ""
    digest: str = ""
    """The type hash stored beside it: ROS1 md5sum, ROS2 'RIHS01_...', or '' (or '*') when none is stored."""


@dataclass
class RegisteredTypes:
    """A typestore holding every definition that registered, and why the others did not."""

    store: Typestore
    unreadable: dict[Hashable, str] = field(default_factory=dict)
    """Connection key -> why its messages cannot be deserialised (plain text)."""
    builtin: set[Hashable] = field(default_factory=set)
    """Keys whose log stored no definition, registered from travdata's built-in (standard ROS) types instead."""


def register_definitions(definitions: Mapping[Hashable, Definition], ros1: bool) -> RegisteredTypes:
    """A fresh typestore with the definitions of `definitions` (connection key -> Definition) registered.

    A connection whose log stores no definition, or an empty one, gets the built-in definition of its type when
    travdata knows the type (standard ROS messages, travdata_msgs) and the stored hash, if any, agrees.
    Otherwise, and when a definition does not parse, refers to types it does not define, conflicts with an
    earlier definition of the same type, or does not match its stored hash, the key is listed in
    `unreadable` with the reason and the others are still registered.
    """
    result = RegisteredTypes(get_typestore(Stores.EMPTY))
    parsed: dict[Hashable, tuple[str, dict[str, Any], bool]] = {}
    for key, definition in definitions.items():
        msgtype = normalize_msgtype(definition.msgtype)
        try:
            typs, builtin = _parse(definition, msgtype, ros1)
        except _Unreadable as exc:
            result.unreadable[key] = str(exc)
            continue
        except Exception as exc:  # rosbags' parsers raise several types on malformed text; keep the reason
            result.unreadable[key] = f"the message definition of {msgtype} does not parse ({_one_line(exc)})"
            continue
        parsed[key] = (msgtype, typs, builtin)
    if not _register_all(result.store, [typs for _m, typs, _b in parsed.values()]):
        _register_each(result, parsed)
    for key, (msgtype, _typs, builtin) in parsed.items():
        if key in result.unreadable:
            continue
        why = _digest_mismatch(result.store, msgtype, definitions[key].digest, ros1)
        if why:
            result.unreadable[key] = (
                f"no message definition of {msgtype} is stored and travdata's built-in one {why}" if builtin
                else f"the message definition of {msgtype} {why}"
            )
        elif builtin:
            result.builtin.add(key)
    return result


def _register_all(store: Typestore, parsed: list[dict[str, Any]]) -> bool:
    """Register every parsed definition at once (one code generation, the common case); False when they
    conflict, leave a type undefined or do not register, and nothing was registered."""
    merged: dict[str, Any] = {}
    for typs in parsed:
        for name, tree in typs.items():
            if merged.setdefault(name, tree) != tree:
                return False
    if _referenced(merged) - set(merged) - set(store.fielddefs):
        return False
    try:
        store.register(merged)
    except Exception:  # any failure is found, with its reason, by registering one definition at a time
        return False
    return True


def _register_each(result: RegisteredTypes, parsed: Mapping[Hashable, tuple[str, dict[str, Any], bool]]) -> None:
    """Register definitions one at a time, listing each that cannot be registered with the reason."""
    known = set(result.store.fielddefs)
    for key, (msgtype, typs, _builtin) in parsed.items():
        undefined = sorted(_referenced(typs) - set(typs) - known)
        if undefined:
            result.unreadable[key] = (
                f"the message definition of {msgtype} uses types it does not define: {', '.join(undefined)}"
            )
            continue
        try:
            result.store.register(typs)
        except Exception as exc:  # TypesysError on a conflicting definition, code generation errors otherwise
            result.unreadable[key] = f"the message definition of {msgtype} does not register ({_one_line(exc)})"
            continue
        known |= set(typs)


def _one_line(exc: BaseException, limit: int = 160) -> str:
    """An exception's text on one line, shortened: reasons are shown in one-line summaries and errors."""
    text = " ".join(str(exc).split()) or type(exc).__name__
    return text if len(text) <= limit else text[: limit - 3] + "..."


class _Unreadable(Exception):
    """Internal: a definition that cannot be used, with the reason as its message."""


def _parse(definition: Definition, msgtype: str, ros1: bool) -> tuple[dict[str, Any], bool]:
    """(types parsed from the definition, whether they came from the built-in store)."""
    if definition.fmt == "none" or not definition.text.strip():
        default = default_typestore(ros1)
        if msgtype not in default.fielddefs:
            what = (f"no message definition of {msgtype} is stored" if definition.fmt == "none"
                    else f"the stored message definition of {msgtype} is empty")
            raise _Unreadable(
                f"{what} (the type was probably not available when the log was recorded) and "
                "travdata does not know the type"
            )
        text, _digest = default.generate_msgdef(msgtype, ros_version=1 if ros1 else 2)
        return dict(get_types_from_msg(text, msgtype)), True
    if definition.fmt == "msg":
        return dict(get_types_from_msg(definition.text, msgtype)), False
    typs: dict[str, Any] = {}
    if definition.text.startswith(f"{_IDL_SEPARATOR}IDL: "):
        for part in definition.text.split(_IDL_SEPARATOR)[1:]:
            _header, _newline, idl = part.partition("\n")
            typs.update(get_types_from_idl(idl))
    else:
        typs.update(get_types_from_idl(definition.text))
    if msgtype not in typs:
        raise _Unreadable(f"its IDL message definition does not define {msgtype}")
    return typs, False


def _referenced(typs: Mapping[str, Any]) -> set[str]:
    """Every message type the fields of `typs` refer to."""
    names: set[str] = set()
    for _consts, fields in typs.values():
        for _name, desc in fields:
            names.update(_names_in(desc))
    return names


def _names_in(desc: Any) -> Iterable[str]:
    kind, detail = desc
    if getattr(kind, "name", "") == "NAME":
        yield detail
    elif getattr(kind, "name", "") in ("ARRAY", "SEQUENCE"):
        yield from _names_in(detail[0])


def _digest_mismatch(store: Typestore, msgtype: str, digest: str, ros1: bool) -> str | None:
    """Why the registered type does not match the stored hash, or None when it does or none is stored."""
    if not digest or digest == "*" or (not ros1 and not digest.startswith("RIHS01_")):
        return None
    try:
        have = store.generate_msgdef(msgtype)[1] if ros1 else store.hash_rihs01(msgtype)
    except Exception as exc:  # a type that registered but cannot be hashed cannot be deserialised either
        return f"cannot be resolved ({_one_line(exc)})"
    if have != digest:
        return f"does not match the type hash stored with it ({digest} recorded, {have} from the definition)"
    return None


__all__ = ["Definition", "RegisteredTypes", "default_typestore", "register_definitions"]
