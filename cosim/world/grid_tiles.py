"""Tiled storage of a grid layer on disk, read through ``numpy.memmap``: memory does not grow with the map.

A layer (the occupancy codes, uint8, or the zone index, uint16) of H x W cells is cut into square
tiles of ``tile_px`` cells. A tile whose cells all hold one value is not stored: the index
(``<stem>.index.npy``, one int64 per tile, tile rows x tile columns) holds ``-(value + 1)`` for it;
every other tile is one slot of the raw file ``<stem>.tiles`` (slots of tile_px x tile_px cells,
C order) and the index holds its slot number. A read of a window touches only the pages of the
tiles it covers, so a process reading windows around a car holds kilobytes of a map of gigabytes.

:class:`TiledArray` reads a layer with numpy's indexing (``a[r, c]``, ``a[r0:r1, c0:c1]``, integer
arrays ``a[rows, cols]``); :class:`TileWriter` writes one band of tile rows at a time, so an
import never holds the whole layer either. Pure storage: no transform, no codes (grid.py has them).
"""

from __future__ import annotations

import mmap
from pathlib import Path

import numpy as np

from cosim.errors import CosimError

#: Side of a tile in cells (64 KiB of codes): a sensor window of a few hundred cells touches a few tiles.
TILE_PX = 256
#: The largest layer ``np.asarray`` reads whole (cells): a campus-sized map; above it, read windows.
WHOLE_READ_LIMIT_CELLS = 64_000_000


def tiles_file(stem: str) -> str:
    return f"{stem}.tiles"


def index_file(stem: str) -> str:
    return f"{stem}.index.npy"


class WholeGridError(CosimError):
    """Something asked for the whole of a grid too large to hold; it should read a window."""

    exit_code = 2


class TiledArray:
    """A 2-D layer stored as tiles (see the module doc), indexed like a numpy array; read-only."""

    ndim = 2

    def __init__(self, folder: str | Path, stem: str, shape: tuple[int, int], dtype, tile_px: int = TILE_PX):
        self.folder = Path(folder)
        self.stem = stem
        self.shape = (int(shape[0]), int(shape[1]))
        self.dtype = np.dtype(dtype)
        self.tile_px = int(tile_px)
        index_path = self.folder / index_file(stem)
        try:
            self.index = np.load(index_path)
        except (OSError, ValueError) as e:
            raise ValueError(f"{index_path}: not a tile index ({e}); re-import the map") from None
        t = self.tile_px
        want = (-(-self.shape[0] // t), -(-self.shape[1] // t))
        if self.index.shape != want:
            raise ValueError(f"{index_path}: {self.index.shape} tiles, the grid needs {want}; re-import the map")
        n_slots = int(self.index.max(initial=-1)) + 1
        data_path = self.folder / tiles_file(stem)
        need = n_slots * t * t * self.dtype.itemsize
        size = data_path.stat().st_size if data_path.is_file() else 0
        if size < need:
            raise ValueError(f"{data_path}: {size} bytes, its index needs {need}; re-import the map")
        mapped = np.memmap(data_path, dtype=self.dtype, mode="r", shape=(n_slots, t, t)) if n_slots else None
        self._mapping = mapped._mmap if mapped is not None else None  # the mmap.mmap, for release_pages
        # a plain ndarray over the mapping (a memmap subclass costs per slice, and reads are many and small)
        self._data = mapped.view(np.ndarray) if mapped is not None else np.zeros((0, t, t), self.dtype)
        #: cells handed out by reads so far (what tests check: windows, never the whole layer)
        self.cells_read = 0

    @property
    def size(self) -> int:
        return self.shape[0] * self.shape[1]

    @property
    def nbytes_on_disk(self) -> int:
        return int(self._data.size * self.dtype.itemsize)

    def __len__(self) -> int:
        return self.shape[0]

    def release_pages(self) -> None:
        """Unmap the file pages read so far from this process (they stay in the system's page cache and map
        again when read): a pass over the whole layer, such as an overview, then holds a band of it."""
        if self._mapping is not None and hasattr(mmap, "MADV_DONTNEED"):
            self._mapping.madvise(mmap.MADV_DONTNEED)

    # -- reads -----------------------------------------------------------------
    def read(self, r0: int, r1: int, c0: int, c1: int) -> np.ndarray:
        """Cells [r0:r1, c0:c1] (a fresh array; the range must lie on the layer)."""
        h, w = self.shape
        if not (0 <= r0 <= r1 <= h and 0 <= c0 <= c1 <= w):
            raise IndexError(f"window rows {r0}:{r1}, cols {c0}:{c1} is not inside the {h} x {w} layer")
        out = np.empty((r1 - r0, c1 - c0), self.dtype)
        if r1 == r0 or c1 == c0:
            return out
        t = self.tile_px
        for tr in range(r0 // t, (r1 - 1) // t + 1):
            ra, rb = max(r0, tr * t), min(r1, (tr + 1) * t)
            for tc in range(c0 // t, (c1 - 1) // t + 1):
                ca, cb = max(c0, tc * t), min(c1, (tc + 1) * t)
                slot = int(self.index[tr, tc])
                dst = out[ra - r0:rb - r0, ca - c0:cb - c0]
                if slot < 0:
                    dst.fill(-slot - 1)
                else:
                    dst[...] = self._data[slot, ra - tr * t:rb - tr * t, ca - tc * t:cb - tc * t]
        self.cells_read += out.size
        return out

    def gather(self, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
        """Cells at integer arrays (rows, cols) of one shape (every one on the layer)."""
        rows, cols = np.broadcast_arrays(np.asarray(rows, np.int64), np.asarray(cols, np.int64))
        h, w = self.shape
        if rows.size and (rows.min() < 0 or rows.max() >= h or cols.min() < 0 or cols.max() >= w):
            raise IndexError(f"cells outside the {h} x {w} layer")
        t = self.tile_px
        slot = self.index[rows // t, cols // t]
        out = np.empty(rows.shape, self.dtype)
        const = slot < 0
        out[const] = (-slot[const] - 1).astype(self.dtype)
        stored = ~const
        if stored.any():
            out[stored] = self._data[slot[stored], rows[stored] % t, cols[stored] % t]
        self.cells_read += out.size
        return out

    def __getitem__(self, key):
        if not (isinstance(key, tuple) and len(key) == 2):
            raise TypeError("a tiled layer is indexed with [row, col], [r0:r1, c0:c1] or [rows, cols]")
        a, b = key
        if isinstance(a, slice) and isinstance(b, slice):
            if a.step not in (None, 1) or b.step not in (None, 1):
                raise TypeError("a tiled layer reads windows with step 1 only")
            r0, r1, _ = a.indices(self.shape[0])
            c0, c1, _ = b.indices(self.shape[1])
            return self.read(r0, max(r0, r1), c0, max(c0, c1))
        if isinstance(a, (int, np.integer)) and isinstance(b, (int, np.integer)):
            r, c = int(a), int(b)
            r += self.shape[0] if r < 0 else 0
            c += self.shape[1] if c < 0 else 0
            t = self.tile_px
            if not (0 <= r < self.shape[0] and 0 <= c < self.shape[1]):
                raise IndexError(f"cell ({a}, {b}) is not on the {self.shape[0]} x {self.shape[1]} layer")
            slot = int(self.index[r // t, c // t])
            self.cells_read += 1
            return self.dtype.type(-slot - 1) if slot < 0 else self._data[slot, r % t, c % t]
        return self.gather(np.asarray(a), np.asarray(b))

    def whole(self) -> np.ndarray:
        """The whole layer as one array, for maps small enough (:data:`WHOLE_READ_LIMIT_CELLS`)."""
        if self.size > WHOLE_READ_LIMIT_CELLS:
            raise WholeGridError(
                f"the grid in {self.folder} is {self.shape[1]} x {self.shape[0]} cells: too large to read whole "
                f"(limit {WHOLE_READ_LIMIT_CELLS:,} cells); read a window (grid.window(xmin, ymin, xmax, ymax)), "
                "e.g. `cosim show` with --around X,Y --radius R")
        return self.read(0, self.shape[0], 0, self.shape[1])

    def __array__(self, dtype=None, copy=None):
        out = self.whole()
        return out if dtype is None else out.astype(dtype)

    def value_counts(self, minlength: int = 0) -> np.ndarray:
        """How many cells hold each value (``np.bincount`` of the layer), read tile by tile."""
        counts = np.zeros(max(minlength, 1), np.int64)
        t = self.tile_px
        h, w = self.shape
        for tr in range(self.index.shape[0]):
            rows = min(t, h - tr * t)
            for tc in range(self.index.shape[1]):
                cols = min(t, w - tc * t)
                slot = int(self.index[tr, tc])
                if slot < 0:
                    part = np.zeros(-slot, np.int64)
                    part[-slot - 1] = rows * cols
                else:
                    part = np.bincount(self._data[slot, :rows, :cols].ravel())
                if len(part) > len(counts):
                    counts = np.pad(counts, (0, len(part) - len(counts)))
                counts[:len(part)] += part
        return counts


class TileWriter:
    """Writes a layer band by band (``tile_px`` rows at a time) into ``<stem>.tiles`` + ``<stem>.index.npy``."""

    def __init__(self, folder: str | Path, stem: str, shape: tuple[int, int], dtype, tile_px: int = TILE_PX):
        self.folder = Path(folder)
        self.folder.mkdir(parents=True, exist_ok=True)
        self.stem = stem
        self.shape = (int(shape[0]), int(shape[1]))
        self.dtype = np.dtype(dtype)
        self.tile_px = int(tile_px)
        t = self.tile_px
        self.index = np.zeros((-(-self.shape[0] // t), -(-self.shape[1] // t)), np.int64)
        self._file = open(self.folder / tiles_file(stem), "wb")
        self._slots = 0
        self._next_band = 0

    def band_shape(self) -> tuple[int, int]:
        """Shape of the array :meth:`write_band` takes (whole tiles: the last band and column are padded)."""
        return self.tile_px, self.index.shape[1] * self.tile_px

    def write_band(self, band: np.ndarray) -> None:
        """The next band of tile rows (shape :meth:`band_shape`); cells past the layer's edge are ignored."""
        t = self.tile_px
        if band.shape != self.band_shape():
            raise ValueError(f"a band is {self.band_shape()}, got {band.shape}")
        tr = self._next_band
        if tr >= self.index.shape[0]:
            raise ValueError(f"{self.stem}: all {self.index.shape[0]} bands are written")
        rows = min(t, self.shape[0] - tr * t)
        for tc in range(self.index.shape[1]):
            cols = min(t, self.shape[1] - tc * t)
            tile = band[:, tc * t:(tc + 1) * t]
            first = tile[0, 0]
            if tile[:rows, :cols].min() == tile[:rows, :cols].max():
                self.index[tr, tc] = -int(first) - 1
                continue
            out = np.zeros((t, t), self.dtype)
            out[:rows, :cols] = tile[:rows, :cols]
            self._file.write(out.tobytes())
            self.index[tr, tc] = self._slots
            self._slots += 1
        self._next_band += 1

    def close(self) -> None:
        """Finish the files (every band must have been written)."""
        self._file.close()
        if self._next_band != self.index.shape[0]:
            raise ValueError(f"{self.stem}: {self._next_band} of {self.index.shape[0]} bands written")
        np.save(self.folder / index_file(self.stem), self.index)


def remap_tiles(folder: str | Path, stem: str, dtype, lut: np.ndarray, tile_px: int = TILE_PX) -> None:
    """Replace every value v of a written layer by ``lut[v]`` (stored tiles in place, one tile at a time)."""
    folder = Path(folder)
    index = np.load(folder / index_file(stem))
    const = index < 0
    index[const] = -lut[-index[const] - 1].astype(np.int64) - 1
    n_slots = int(index.max(initial=-1)) + 1
    if n_slots:
        data = np.memmap(folder / tiles_file(stem), dtype=np.dtype(dtype), mode="r+",
                         shape=(n_slots, tile_px, tile_px))
        for s in range(n_slots):
            data[s] = lut[data[s]]
        data.flush()
        del data
    np.save(folder / index_file(stem), index)


def copy_layer(src_folder: str | Path, dst_folder: str | Path, stem: str) -> None:
    """Copy a layer's two files to another folder."""
    import shutil

    dst = Path(dst_folder)
    dst.mkdir(parents=True, exist_ok=True)
    for f in (tiles_file(stem), index_file(stem)):
        shutil.copyfile(Path(src_folder) / f, dst / f)
