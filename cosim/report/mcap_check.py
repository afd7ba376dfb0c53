"""Read an MCAP file back with the mcap reader and check every message against the schema of its channel:
protobuf schemas (Foxglove's) by decoding with the schema's own descriptors and refusing unknown fields,
JSON schemas by validating each decoded message. Used by the tests of `cosim export --mcap` and by
``cosim export --check``."""

from __future__ import annotations

import json
from collections import Counter
from pathlib import Path

from cosim.errors import CosimError


class McapCheckError(CosimError, ValueError):
    """A message that does not match its channel's schema; the message names the topic and the message."""


def _protobuf_class(schema):
    from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

    fds = descriptor_pb2.FileDescriptorSet.FromString(schema.data)
    pool = descriptor_pool.DescriptorPool()
    for fd in fds.file:
        pool.Add(fd)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(schema.name))


def read_messages(path: Path):
    """(schema, channel, message, decoded) for every message of the file, in log-time order."""
    from mcap.reader import make_reader

    classes: dict[int, object] = {}
    validators: dict[int, object] = {}
    with open(path, "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages(log_time_order=True):
            if schema is None:
                raise McapCheckError(f"{path}: topic {channel.topic} has no schema")
            if schema.encoding == "protobuf" and channel.message_encoding == "protobuf":
                cls = classes.get(schema.id) or classes.setdefault(schema.id, _protobuf_class(schema))
                decoded = _decode_protobuf(cls, message.data, channel.topic, message.sequence)
            elif schema.encoding == "jsonschema" and channel.message_encoding == "json":
                import jsonschema

                if schema.id not in validators:
                    validators[schema.id] = jsonschema.Draft202012Validator(json.loads(schema.data))
                decoded = json.loads(message.data)
                errors = list(validators[schema.id].iter_errors(decoded))
                if errors:
                    raise McapCheckError(f"{path}: topic {channel.topic}, message {message.sequence}: "
                                         f"{errors[0].message}")
            else:
                raise McapCheckError(f"{path}: topic {channel.topic}: schema encoding {schema.encoding!r} with "
                                     f"message encoding {channel.message_encoding!r} is not one this check reads")
            yield schema, channel, message, decoded


def _decode_protobuf(cls, data: bytes, topic: str, seq: int):
    from google.protobuf.message import DecodeError
    from google.protobuf.unknown_fields import UnknownFieldSet

    msg = cls()
    try:
        msg.ParseFromString(data)
    except DecodeError as e:
        raise McapCheckError(f"topic {topic}, message {seq}: does not decode as {cls.DESCRIPTOR.full_name}: {e}") from None
    if len(UnknownFieldSet(msg)):
        raise McapCheckError(f"topic {topic}, message {seq}: fields unknown to {cls.DESCRIPTOR.full_name}")
    return msg


def check_mcap(path: Path) -> dict[str, tuple[str, int]]:
    """topic -> (schema name, messages) after checking every message; raises McapCheckError at the first bad one."""
    counts: Counter = Counter()
    names: dict[str, str] = {}
    for schema, channel, _, _ in read_messages(Path(path)):
        counts[channel.topic] += 1
        names[channel.topic] = schema.name
    return {t: (names[t], counts[t]) for t in sorted(counts)}
