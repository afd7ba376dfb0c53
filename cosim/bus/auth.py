"""Bus authentication: one fresh secret per run, every message sealed with a MAC and a per-sender counter.

The master makes the secret (:func:`new_secret`) and writes it to ``bus.secret``
(mode 0600) in the run folder; its child nodes get it in their own environment
(``COSIM_BUS_SECRET``, never on the command line); a hand-started node reads it
from that file (``--secret-file``) or the same variable. Whoever cannot read
the file cannot take part in the run: the attacker of this design is another
local user or another machine, not a process of the same user (nor root).

A sealed frame is ``MAGIC | sender (8 B) | counter (8 B) | body | tag (16 B)``:
the tag is keyed BLAKE2b (128 bits; a MAC by design) over everything before it,
keyed with a key derived from the secret for one direction (requests
master -> node, replies node -> master), so a request reflected back as a reply
does not verify (the tag comes last: it covers one contiguous slice). Each
sender numbers its frames; a receiver keeps a 64-frame window per sender and
drops a counter it has seen or one older than the window: a replay. Zenoh's
own user/password authentication (derived from the same secret,
:func:`zenoh_credentials`) keeps strangers off the link on top.
"""

from __future__ import annotations

import hashlib
import hmac
import itertools
import os
import stat
import struct
from dataclasses import dataclass
from pathlib import Path

from cosim.errors import CosimError

#: the environment variable a node reads its run's secret from (hex)
SECRET_ENV = "COSIM_BUS_SECRET"
#: the secret's file in the run folder
SECRET_FILE_NAME = "bus.secret"
SECRET_BYTES = 32

MAGIC = b"CSA2"
_SENDER_BYTES = 8
_COUNTER_BYTES = 8
TAG_BYTES = 16
_KEY_BYTES = 32
HEADER_BYTES = len(MAGIC) + _SENDER_BYTES + _COUNTER_BYTES
#: a frame's sender and counter, read in one call
_SENDER_COUNTER = struct.Struct(f">{len(MAGIC)}x{_SENDER_BYTES}sQ")
FRAME_OVERHEAD = HEADER_BYTES + TAG_BYTES
REPLAY_WINDOW = 64
_WINDOW_MASK = (1 << REPLAY_WINDOW) - 1
_NEW_WINDOW = (0, 0)
_same_tag = hmac.compare_digest  # constant time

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


def _direction_mac(secret: bytes, direction: bytes):
    """Keyed BLAKE2b (128-bit tags) with the direction's own key: each frame's tag starts from a copy of it.

    Keyed BLAKE2b is a MAC by design (BLAKE2, RFC 7693: the key is part of the state; no HMAC construction
    needed, no length extension). The direction's key is itself keyed BLAKE2b of the direction's name under
    the run's secret. Why not HMAC-SHA256: inside a node's lock step (the process has just woken, its caches
    are cold, every step costs several times what it costs in a loop) OpenSSL's HMAC behind the hmac module's
    Python layers took 26-45 us to open a frame and 7-17 us to seal one; the standard library's BLAKE2b is one
    small C object whose copy is a memcpy, and with fewer steps around it a node opens a frame in 15-23 us
    and seals one in 3-6 us (benchmarks/realtime.py, on a loaded machine).
    """
    key = hashlib.blake2b(direction, key=secret, digest_size=_KEY_BYTES).digest()
    return hashlib.blake2b(key=key, digest_size=TAG_BYTES)


class Sealer:
    """Seals the frames one sender sends in one direction (thread-safe: a counter is never used twice).

    ``prepare()`` builds the next frame's head (a fresh counter) and its MAC state up to the body ahead of
    time: a sender calls it once a frame has gone out, while it waits anyway, so that sealing the next one
    is only the body and the tag (in a process that has just woken, every step costs several times more than
    in a loop). A prepared head not used is a skipped counter, which receivers accept.
    """

    def __init__(self, secret: bytes, direction: bytes) -> None:
        self._mac = _direction_mac(secret, direction)
        self.sender = os.urandom(_SENDER_BYTES)
        self._prefix = MAGIC + self.sender
        self._counter = itertools.count(1)  # next() is one C call: atomic under the GIL, no lock needed
        self._prepared: list = []  # (head, MAC state with the head in it); list.pop is atomic too
        self._last_frame = b""  # the last frame sealed (tests look at what went on the wire)

    def _fresh(self) -> tuple:
        head = self._prefix + next(self._counter).to_bytes(_COUNTER_BYTES, "big")
        mac = self._mac.copy()
        mac.update(head)
        return head, mac

    def prepare(self) -> None:
        """Get the next frame's head and MAC state ready (off the critical path: nothing is waiting on it)."""
        if not self._prepared:
            self._prepared.append(self._fresh())

    def seal(self, body: bytes) -> bytes:
        try:
            head, mac = self._prepared.pop()
        except IndexError:
            head, mac = self._fresh()
        mac.update(body)
        frame = self._last_frame = b"".join((head, body, mac.digest()))
        return frame


class Opener:
    """Verifies the frames of one direction and drops replays.

    Not thread-safe, by choice: its callers already serialise (a node opens under its handle lock, the master
    under its transport lock), so a lock of its own would only add work to every frame. The tag is checked
    first and alone (a frame without it is not read further); then the sender's replay window, kept per sender
    as (highest counter, bit i: counter highest - i was seen).
    """

    def __init__(self, secret: bytes, direction: bytes) -> None:
        self._mac = _direction_mac(secret, direction)
        self._windows: dict[bytes, tuple[int, int]] = {}

    def open(self, frame: bytes) -> bytes:
        """The body of a frame sealed with this key and not seen before; else Unauthenticated or Replayed."""
        mac = self._mac.copy()
        mac.update(frame[:-TAG_BYTES])
        # a tag that verifies was made by a Sealer: the frame has its magic, sender and counter
        if len(frame) < FRAME_OVERHEAD or not _same_tag(mac.digest(), frame[-TAG_BYTES:]):
            raise Unauthenticated("not a frame sealed with this run's key")
        sender, counter = _SENDER_COUNTER.unpack_from(frame)
        highest, seen = self._windows.get(sender, _NEW_WINDOW)
        if counter > highest:
            shift = counter - highest
            self._windows[sender] = (counter, (seen << shift | 1) & _WINDOW_MASK if shift < REPLAY_WINDOW else 1)
        else:
            age = highest - counter
            if age >= REPLAY_WINDOW or seen >> age & 1:
                raise Replayed(f"counter {counter} already seen")
            self._windows[sender] = (highest, seen | 1 << age)
        return frame[HEADER_BYTES:-TAG_BYTES]


@dataclass
class AuthClock:
    """What sealing and opening cost in the lock step (frames of tick >= 0), timed where it happens.

    The master and every node keep one; a node logs it when a run closes, the master's summary holds its own
    (``transport_detail.auth``), and benchmarks/realtime.py adds them up per tick. Set-up and discovery
    frames are left out: they are not part of a tick (a set-up frame can be large).
    """

    opened: int = 0
    open_ns: int = 0
    sealed: int = 0
    seal_ns: int = 0

    def add(self, open_ns: int = -1, seal_ns: int = -1) -> None:
        if open_ns >= 0:
            self.opened += 1
            self.open_ns += open_ns
        if seal_ns >= 0:
            self.sealed += 1
            self.seal_ns += seal_ns

    def to_json(self) -> dict[str, float]:
        return {"opened": self.opened, "open_us_each": round(self.open_ns / 1e3 / max(1, self.opened), 2),
                "sealed": self.sealed, "seal_us_each": round(self.seal_ns / 1e3 / max(1, self.sealed), 2),
                "total_us": round((self.open_ns + self.seal_ns) / 1e3, 1)}

    def describe(self) -> str:
        """One line for a node's log (benchmarks/realtime.py reads it back: keep the wording)."""
        j = self.to_json()
        return (f"authentication in the ticks: {j['opened']} frames opened, {j['open_us_each']:.2f} us each; "
                f"{j['sealed']} sealed, {j['seal_us_each']:.2f} us each; {j['total_us']:.1f} us in all")


def unverified_body(frame: bytes) -> bytes:
    """The body of a frame without checking it: only to read a hint (which secret file to try), never to act on."""
    return frame[HEADER_BYTES:-TAG_BYTES] if len(frame) >= FRAME_OVERHEAD and frame[:len(MAGIC)] == MAGIC else b""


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
