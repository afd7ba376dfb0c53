"""Bus authentication: one fresh secret per run, every message sealed with an HMAC and a per-sender counter.

The master makes the secret (:func:`new_secret`) and writes it to ``bus.secret``
(mode 0600) in the run folder; its child nodes get it in their own environment
(``COSIM_BUS_SECRET``, never on the command line); a hand-started node reads it
from that file (``--secret-file``) or the same variable. Whoever cannot read
the file cannot take part in the run: the attacker of this design is another
local user or another machine, not a process of the same user (nor root).

A sealed frame is ``MAGIC | sender (8 B) | counter (8 B) | tag (16 B) | body``:
the tag is HMAC-SHA256 (truncated to 128 bits) over everything before it and
the body, keyed with a key derived from the secret for one direction (requests
master -> node, replies node -> master), so a request reflected back as a reply
does not verify. Each sender numbers its frames; a receiver keeps a 64-frame
window per sender and drops a counter it has seen or one older than the
window: a replay. Zenoh's own user/password authentication (derived from the
same secret, :func:`zenoh_credentials`) keeps strangers off the link on top.
"""

from __future__ import annotations

import hashlib
import hmac
import os
import stat
import threading
from dataclasses import dataclass, field
from pathlib import Path

from cosim.errors import CosimError

#: the environment variable a node reads its run's secret from (hex)
SECRET_ENV = "COSIM_BUS_SECRET"
#: the secret's file in the run folder
SECRET_FILE_NAME = "bus.secret"
SECRET_BYTES = 32

MAGIC = b"CSA1"
_SENDER_BYTES = 8
_COUNTER_BYTES = 8
TAG_BYTES = 16
HEADER_BYTES = len(MAGIC) + _SENDER_BYTES + _COUNTER_BYTES
FRAME_OVERHEAD = HEADER_BYTES + TAG_BYTES
REPLAY_WINDOW = 64

#: the two directions of the bus: each has its own key
REQUESTS = b"requests master->node"
REPLIES = b"replies node->master"


class SecretError(CosimError):
    """A bus secret that is missing, malformed or not private (exit 2: the message says the fix)."""


class Unauthenticated(Exception):
    """A frame that is not sealed with this run's key (a stranger, another run, or corrupt bytes)."""


class Replayed(Exception):
    """A correctly sealed frame whose counter this receiver has already seen (or is older than its window)."""


def new_secret() -> bytes:
    """A fresh random secret for one run."""
    return os.urandom(SECRET_BYTES)


def parse_secret(text: str, where: str) -> bytes:
    """The secret from its hex text; ``where`` names the source in the error."""
    text = text.strip()
    try:
        secret = bytes.fromhex(text)
    except ValueError:
        secret = b""
    if len(secret) != SECRET_BYTES:
        raise SecretError(f"{where}: not a bus secret ({2 * SECRET_BYTES} hex digits expected): use the "
                          f"{SECRET_FILE_NAME} file the master wrote for its run, or its content")
    return secret


def write_secret_file(folder: Path, secret: bytes) -> Path:
    """Write ``folder/bus.secret`` readable by this user only (created 0600, never through a symlink)."""
    path = Path(folder) / SECRET_FILE_NAME
    try:
        path.unlink()
    except FileNotFoundError:
        pass
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_NOFOLLOW", 0), 0o600)
    with os.fdopen(fd, "w") as f:
        f.write(secret.hex() + "\n")
    return path


def read_secret_file(path: Path) -> bytes:
    """A secret file's secret; refused when others than its owner may read it, or another user owns it."""
    path = Path(path)
    try:
        st = path.stat()
        text = path.read_text()
    except OSError as e:
        raise SecretError(f"bus secret file {path}: {e.strerror or e}: give the path the master printed "
                          f"(its run folder's {SECRET_FILE_NAME})") from None
    if st.st_uid != os.getuid():
        raise SecretError(f"bus secret file {path} belongs to another user (uid {st.st_uid}): refused")
    if st.st_mode & (stat.S_IRWXG | stat.S_IRWXO):
        raise SecretError(f"bus secret file {path} can be read by others (mode {stat.S_IMODE(st.st_mode):o}): "
                          f"`chmod 600 {path}`, and make a new run: its secret may be known")
    return parse_secret(text, f"bus secret file {path}")


def zenoh_credentials(secret: bytes) -> tuple[str, str]:
    """Zenoh user/password of a run, derived from its secret (every holder of the secret knows them)."""
    return "cosim", hmac.digest(secret, b"zenoh usrpwd", "sha256").hex()[:32]


def _keyed_mac(secret: bytes, direction: bytes):
    """HMAC-SHA256 keyed once with the direction's key: each frame's tag starts from a copy of it.

    ``hmac.digest`` keys a new OpenSSL context for every frame. Inside a node's lock step (the process just
    woke, its caches are cold) opening a frame took ~47 us that way and ~35 us from the copy; sealing ~12 us
    and ~8 us. The tag is the same HMAC-SHA256.
    """
    return hmac.new(hmac.digest(secret, direction, "sha256"), digestmod=hashlib.sha256)


def _tag(mac, head: bytes, body: bytes) -> bytes:
    """The frame's tag: HMAC-SHA256 of head + body (without joining them), truncated to TAG_BYTES."""
    frame_mac = mac.copy()
    frame_mac.update(head)
    frame_mac.update(body)
    return frame_mac.digest()[:TAG_BYTES]


class Sealer:
    """Seals the frames one sender sends in one direction (thread-safe: the counter never repeats)."""

    def __init__(self, secret: bytes, direction: bytes) -> None:
        self._mac = _keyed_mac(secret, direction)
        self.sender = os.urandom(_SENDER_BYTES)
        self._counter = 0
        self._lock = threading.Lock()
        self._last_frame = b""  # the last frame sealed (tests look at what went on the wire)

    def seal(self, body: bytes) -> bytes:
        with self._lock:
            self._counter += 1
            counter = self._counter
        head = MAGIC + self.sender + counter.to_bytes(_COUNTER_BYTES, "big")
        frame = self._last_frame = head + _tag(self._mac, head, body) + body
        return frame


@dataclass
class _Window:
    """The highest counter seen from one sender and which of the REPLAY_WINDOW before it were seen."""

    highest: int = 0
    seen: int = 0  # bit i: counter highest - i was seen

    def accept(self, counter: int) -> bool:
        if counter > self.highest:
            shift = counter - self.highest
            self.seen = ((self.seen << shift) | 1) & ((1 << REPLAY_WINDOW) - 1) if shift < REPLAY_WINDOW else 1
            self.highest = counter
            return True
        age = self.highest - counter
        if age >= REPLAY_WINDOW or self.seen >> age & 1:
            return False
        self.seen |= 1 << age
        return True


@dataclass
class Opener:
    """Verifies the frames of one direction and drops replays (thread-safe)."""

    secret: bytes
    direction: bytes
    _windows: dict[bytes, _Window] = field(default_factory=dict, repr=False)
    _lock: threading.Lock = field(default_factory=threading.Lock, repr=False)

    def __post_init__(self) -> None:
        self._mac = _keyed_mac(self.secret, self.direction)

    def open(self, frame: bytes) -> bytes:
        """The body of a frame sealed with this key and not seen before; else Unauthenticated or Replayed."""
        if len(frame) < FRAME_OVERHEAD or frame[:len(MAGIC)] != MAGIC:
            raise Unauthenticated("not a sealed frame")
        head, tag = frame[:HEADER_BYTES], frame[HEADER_BYTES:FRAME_OVERHEAD]
        body = frame[FRAME_OVERHEAD:]
        if not hmac.compare_digest(_tag(self._mac, head, body), tag):
            raise Unauthenticated("bad tag")
        sender = head[len(MAGIC):len(MAGIC) + _SENDER_BYTES]
        counter = int.from_bytes(head[len(MAGIC) + _SENDER_BYTES:], "big")
        with self._lock:
            window = self._windows.get(sender)
            if window is None:  # a new sender (not a new window object per frame: this runs in the lock step)
                window = self._windows[sender] = _Window()
            if not window.accept(counter):
                raise Replayed(f"counter {counter} already seen")
        return body


def unverified_body(frame: bytes) -> bytes:
    """The body of a frame without checking it: only to read a hint (which secret file to try), never to act on."""
    return frame[FRAME_OVERHEAD:] if frame[:len(MAGIC)] == MAGIC else b""


class SecretSource:
    """Where a hand-started node gets each run's secret.

    - ``path`` a file: read at start and again whenever a run's messages do not verify with the secret it
      holds (a master that made a new run folder with the same ``--out`` name, or rewrote the file);
    - ``path`` a folder (e.g. ``runs/``): the secret file a master names in its discovery call, if it lies
      inside that folder, belongs to this user and is private (so a stranger cannot name one it wrote);
    - ``env_value`` (``COSIM_BUS_SECRET``): one fixed secret, for one run.
    """

    def __init__(self, path: Path | str | None = None, env_value: str | None = None) -> None:
        self.path = Path(path).resolve() if path else None
        self.env_value = env_value
        self._stamp: tuple | None = None
        if self.path is None and not env_value:
            raise SecretError("no bus secret: give --secret-file (the file the master prints, or the folder of "
                              f"its runs), or set {SECRET_ENV}; a node serves only runs whose secret it was given")
        if self.path is not None and not self.path.exists():
            raise SecretError(f"--secret-file {self.path}: no such file or folder; give the {SECRET_FILE_NAME} "
                              "the master prints (or the folder its runs are written to)")

    def describe(self) -> str:
        if self.path is None:
            return f"the secret in {SECRET_ENV}"
        if self.path.is_dir():
            return f"the {SECRET_FILE_NAME} of each run under {self.path}"
        return f"the secret in {self.path} (re-read for each run)"

    def initial(self) -> bytes | None:
        """The secret to start with (None: a folder, whose secrets come with the runs)."""
        if self.path is None:
            return parse_secret(self.env_value or "", SECRET_ENV)
        if self.path.is_dir():
            return None
        return self._read(self.path)

    def refreshed(self, named: str = "") -> bytes | None:
        """A secret that may be newer than the one held (a changed file, or the file a master named); None when
        there is nothing new to try."""
        if self.path is None:
            return None
        target = self.path
        if self.path.is_dir():
            if not named:
                return None
            target = Path(named).resolve()
            if target.name != SECRET_FILE_NAME or self.path not in target.parents:
                return None
        try:
            st = target.stat()
        except OSError:
            return None
        stamp = (str(target), st.st_ino, st.st_mtime_ns, st.st_size)
        if stamp == self._stamp:
            return None
        try:
            return self._read(target)
        except SecretError:
            return None

    def _read(self, target: Path) -> bytes:
        secret = read_secret_file(target)
        st = target.stat()
        self._stamp = (str(target), st.st_ino, st.st_mtime_ns, st.st_size)
        return secret
