"""Opening a Zenoh session for the bus: the config (peer mode, explicit endpoints, optional user/password),
errors in one sentence (no Rust source paths), and the addresses a hand-started node can connect to."""

from __future__ import annotations

import json
import re
import socket
from pathlib import Path
from typing import Iterable

from cosim.errors import CosimError, MissingPartError, missing_package

#: the system's words for a port another process holds ("os error 98" on Linux, 48 on macOS)
_IN_USE = re.compile(r"address already in use|os error (98|48)\b|addrinuse", re.IGNORECASE)
#: "at /path/to/file.rs:61" and similar trailers of Zenoh's errors
_RUST_WHERE = re.compile(r"\s*at \S+\.rs:\d+(:\d+)?\.?")
_BIND_ALL = ("0.0.0.0", "[::]", "::")


class EndpointInUseError(MissingPartError):
    """The port the master must listen on is held by another process (exit 3: a part of the run is missing)."""


def zenoh_module():
    try:
        import zenoh
    except ImportError:
        raise missing_package("eclipse-zenoh", "the Zenoh transport (or run with --transport inprocess)") from None
    return zenoh


def node_key(name: str) -> str:
    """The key-expression segment of a node name (module:Class specs lose their ':')."""
    return name.replace(":", ".").replace("/", ".")


def make_zenoh_config(listen: Iterable[str] = (), connect: Iterable[str] = (), config_file: str | Path | None = None,
                      usrpwd: tuple[str, str, str | None] | None = None):
    """Peer mode, no multicast scouting, explicit endpoints; a config file adds TLS/auth settings.

    ``usrpwd`` = (user, password, dictionary file or None): Zenoh's user/password authentication, unless the
    config file sets its own.
    """
    zenoh = zenoh_module()
    if config_file:
        path = Path(config_file)
        if not path.is_file():
            raise CosimError(f"Zenoh config file {path} not found (transport.zenoh_config / --zenoh-config)")
        try:
            cfg = zenoh.Config.from_file(str(path))
        except Exception as e:
            raise CosimError(f"Zenoh config file {path}: {clean_zenoh_message(e)}") from None
    else:
        cfg = zenoh.Config()
    cfg.insert_json5("mode", '"peer"')
    cfg.insert_json5("scouting/multicast/enabled", "false")
    cfg.insert_json5("scouting/gossip/enabled", "false")
    cfg.insert_json5("listen/endpoints", json.dumps(list(listen)))
    cfg.insert_json5("connect/endpoints", json.dumps(list(connect)))
    if usrpwd is not None and json.loads(cfg.get_json("transport/auth/usrpwd/user") or "null") is None:
        user, password, dictionary = usrpwd
        auth = {"user": user, "password": password}
        if dictionary:
            auth["dictionary_file"] = str(dictionary)
        cfg.insert_json5("transport/auth/usrpwd", json.dumps(auth))
    return cfg


def clean_zenoh_message(e: BaseException) -> str:
    """Zenoh's error text without its Rust source locations and brackets."""
    text = _RUST_WHERE.sub("", str(e))
    return re.sub(r"\s+", " ", text.replace("[", "").replace("]", "")).strip(" .")


def open_session(listen: Iterable[str] = (), connect: Iterable[str] = (), config_file: str | Path | None = None,
                 usrpwd: tuple[str, str, str | None] | None = None):
    """A Zenoh session; a port in use is an :class:`EndpointInUseError`, any other failure one clear CosimError."""
    zenoh = zenoh_module()
    listen, connect = list(listen), list(connect)
    try:
        return zenoh.open(make_zenoh_config(listen, connect, config_file, usrpwd))
    except CosimError:
        raise  # already says what is wrong (a config file not found or not valid)
    except Exception as e:
        if listen and _IN_USE.search(str(e)):
            raise EndpointInUseError(
                f"cannot listen on {', '.join(listen)}: the port is in use (another run or program holds it); "
                "choose another transport.endpoint, or stop what holds the port") from None
        where = f"listen on {', '.join(listen)}" if listen else f"connect to {', '.join(connect)}"
        raise CosimError(f"Zenoh: cannot {where}: {clean_zenoh_message(e)} (endpoints read like "
                         "tcp/127.0.0.1:7447; is the address one of this machine's?)") from None


def free_loopback_endpoint() -> str:
    """A tcp endpoint on 127.0.0.1 with a port that is free right now (for tests and child runs)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return f"tcp/127.0.0.1:{s.getsockname()[1]}"


def is_own_loopback(endpoint: str) -> bool:
    """A tcp endpoint on this machine's loopback (a port the master may choose again when it is taken)."""
    proto, _, addr = endpoint.partition("/")
    host, _, port = addr.rpartition(":")
    return proto == "tcp" and host in ("127.0.0.1", "localhost") and port.isdigit()


def connect_endpoints(endpoint: str) -> list[str]:
    """Endpoints a node can connect to for a master listening on ``endpoint``.

    A bind-all address (0.0.0.0, [::]) is no address to connect to: it becomes this machine's host name and
    its addresses (loopback last: it only works on this machine).
    """
    proto, _, addr = endpoint.partition("/")
    host, _, port = addr.rpartition(":")
    if host not in _BIND_ALL:
        return [endpoint]
    hostname = socket.gethostname()
    addresses: list[str] = []
    try:
        for info in socket.getaddrinfo(hostname, None, socket.AF_INET, socket.SOCK_STREAM):
            ip = info[4][0]
            if ip not in addresses and not ip.startswith("127."):
                addresses.append(ip)
    except OSError:
        pass
    out = [f"{proto}/{hostname}:{port}"] + [f"{proto}/{ip}:{port}" for ip in addresses]
    return out + [f"{proto}/127.0.0.1:{port}"]
