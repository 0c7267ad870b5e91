"""The discrete medial model: hubs with up, down and crest spokes, on a lattice or radial layout.

Layouts
-------
``"lattice"`` (m-reps, legacy s-reps, Pablo): ``grid = (rows, cols)``; atom ``(r, c)`` is index
``r * cols + c``; the edge atoms (the lattice's perimeter, ``2 rows + 2 (cols - 2)`` of them) carry
a crest spoke. The paper's ``u`` runs along a row (increasing c), ``v`` along a column.

``"radial"`` (``.srep.json``, current Slicer): ``grid = (lines, steps + 1)``; atom ``(l, s)`` is
index ``l * (steps + 1) + s``; ``s = 0`` lies on the spine, ``s = steps`` on the crest, which carries
the crest spoke. Lines ``l`` and ``lines - l`` share their spine point. Here ``u`` runs along a line
(increasing s, from the spine to the crest) and ``v`` across lines (cyclic).

Spokes are stored as unit directions and lengths (the paper's single radius r is the case of equal
up and down lengths; its elongation eta is ``crest_length / r``). Crest spokes have their own tail
point (legacy files shift it outward from the hub by ``crestShift``).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

#: As pipeline.COORD_MAX: beyond it float64 keeps too few decimals and covariances overflow.
_COORD_MAX = 1e12

__all__ = ["MedialModel", "LAYOUTS"]

LAYOUTS = ("lattice", "radial")


def _unit_rows(name: str, v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v, axis=-1)
    bad = ~(n > 0) | ~np.isfinite(n)
    if bad.any():
        raise ValueError(f"{name}: spoke {int(np.argmax(bad))} has zero or non-finite direction")
    # Directions already unit to rounding are kept bit for bit, so files round-trip exactly.
    return np.where(np.abs(n - 1.0)[:, None] <= 1e-12, v, v / n[:, None])


@dataclass
class MedialModel:
    """A discrete medial model (m-rep / s-rep).

    Attributes
    ----------
    layout : {"lattice", "radial"}
    grid : (int, int)
        ``(rows, cols)`` or ``(lines, steps + 1)``; atoms are numbered row-major.
    hubs : ndarray (n, 3)
        Skeletal points x (the spokes' tails for up and down spokes).
    up_dirs, down_dirs : ndarray (n, 3)
        Unit spoke directions U+1 (up) and U-1 (down).
    up_lengths, down_lengths : ndarray (n,)
        Spoke lengths (r for an m-rep atom).
    crest_atoms : ndarray of int (m,)
        The atom each crest spoke belongs to (edge atoms), in the file's order.
    crest_dirs : ndarray (m, 3)
        Unit crest directions (the paper's U0).
    crest_lengths : ndarray (m,)
        Crest spoke lengths (r * eta for an m-rep).
    crest_bases : ndarray (m, 3)
        Crest spoke tails (the hub, or the hub shifted outward).
    meta : dict
        Whatever the file held besides the geometry (header fields, colours, display settings,
        coordinate system), kept for writing it back.
    """

    layout: str
    grid: tuple
    hubs: np.ndarray
    up_dirs: np.ndarray
    up_lengths: np.ndarray
    down_dirs: np.ndarray
    down_lengths: np.ndarray
    crest_atoms: np.ndarray
    crest_dirs: np.ndarray
    crest_lengths: np.ndarray
    crest_bases: np.ndarray
    meta: dict = field(default_factory=dict)

    def __post_init__(self):
        if self.layout not in LAYOUTS:
            raise ValueError(f"layout: expected one of {LAYOUTS}, got {self.layout!r}")
        self.grid = tuple(int(g) for g in self.grid)
        if len(self.grid) != 2 or min(self.grid) < 1:
            raise ValueError(f"grid: expected two positive sizes, got {self.grid}")
        n = self.grid[0] * self.grid[1]
        f = lambda a, shape: np.asarray(a, dtype=np.float64).reshape(shape)  # noqa: E731
        self.hubs = f(self.hubs, (n, 3))
        self.up_dirs = _unit_rows("up_dirs", f(self.up_dirs, (n, 3)))
        self.down_dirs = _unit_rows("down_dirs", f(self.down_dirs, (n, 3)))
        self.up_lengths = f(self.up_lengths, (n,))
        self.down_lengths = f(self.down_lengths, (n,))
        self.crest_atoms = np.asarray(self.crest_atoms, dtype=np.int64).reshape(-1)
        m = len(self.crest_atoms)
        self.crest_dirs = _unit_rows("crest_dirs", f(self.crest_dirs, (m, 3)))
        self.crest_lengths = f(self.crest_lengths, (m,))
        self.crest_bases = f(self.crest_bases, (m, 3))
        for name in ("hubs", "up_lengths", "down_lengths", "crest_lengths", "crest_bases"):
            arr = getattr(self, name)
            if not np.all(np.isfinite(arr)):
                raise ValueError(f"{name}: non-finite values")
            if arr.size and np.abs(arr).max() > _COORD_MAX:
                raise ValueError(f"{name}: values up to {np.abs(arr).max():.3g}, beyond +-{_COORD_MAX:.0e}; rescale the model")
        for name in ("up_lengths", "down_lengths", "crest_lengths"):
            arr = getattr(self, name)
            if np.any(arr <= 0):
                raise ValueError(f"{name}: spoke {int(np.argmax(arr <= 0))} has length {float(arr[np.argmax(arr <= 0)])}; lengths must be positive")
        if m and (self.crest_atoms.min() < 0 or self.crest_atoms.max() >= n):
            raise ValueError(f"crest_atoms: indices must lie in [0, {n})")

    # -- structure ----------------------------------------------------------------------------------
    @property
    def n_atoms(self) -> int:
        return self.grid[0] * self.grid[1]

    def index(self, i, j) -> np.ndarray:
        return np.asarray(i) * self.grid[1] + np.asarray(j)

    def edge_atoms(self) -> np.ndarray:
        """Atoms on the crest, in order around it (lattice: the perimeter; radial: s = steps)."""
        a, b = self.grid
        if self.layout == "radial":
            return self.index(np.arange(a), b - 1)
        if a == 1:
            return self.index(0, np.arange(b))
        top = [(0, c) for c in range(b)]
        right = [(r, b - 1) for r in range(1, a)]
        bottom = [(a - 1, c) for c in range(b - 2, -1, -1)]
        left = [(r, 0) for r in range(a - 2, 0, -1)]
        rc = np.array(top + right + bottom + left)
        return self.index(rc[:, 0], rc[:, 1])

    def spine_twins(self) -> np.ndarray:
        """For each atom, the atom whose frame it shares: radial spine points of lines l and
        ``lines - l`` are one point, and take the lower line's frame. Identity for lattices."""
        twin = np.arange(self.n_atoms)
        if self.layout == "radial":
            lines = self.grid[0]
            l = np.arange(lines)
            other = (lines - l) % lines
            low = np.minimum(l, other)
            twin[self.index(l, 0)] = self.index(low, 0)
        return twin

    def copy(self, **changes) -> "MedialModel":
        base = {k: (np.array(getattr(self, k)) if isinstance(getattr(self, k), np.ndarray) else getattr(self, k))
                for k in self.__dataclass_fields__}
        base["meta"] = dict(self.meta)
        base.update(changes)
        return MedialModel(**base)

    # -- geometry -----------------------------------------------------------------------------------
    def up_ends(self) -> np.ndarray:
        return self.hubs + self.up_lengths[:, None] * self.up_dirs

    def down_ends(self) -> np.ndarray:
        return self.hubs + self.down_lengths[:, None] * self.down_dirs

    def crest_ends(self) -> np.ndarray:
        return self.crest_bases + self.crest_lengths[:, None] * self.crest_dirs

    def same_structure(self, other: "MedialModel") -> str | None:
        """None if both models have the same layout, grid and crest atoms; else what differs."""
        if self.layout != other.layout:
            return f"layouts differ ({self.layout} vs {other.layout})"
        if self.grid != other.grid:
            return f"grids differ ({self.grid[0]} x {self.grid[1]} vs {other.grid[0]} x {other.grid[1]})"
        if len(self.crest_atoms) != len(other.crest_atoms):
            return f"crest spoke counts differ ({len(self.crest_atoms)} vs {len(other.crest_atoms)})"
        if not np.array_equal(np.sort(self.crest_atoms), np.sort(other.crest_atoms)):
            return "crest spokes sit on different atoms"
        return None

    def in_crest_order_of(self, other: "MedialModel") -> "MedialModel":
        """This model with its crest spokes listed in ``other``'s crest order (same atoms)."""
        if np.array_equal(self.crest_atoms, other.crest_atoms):
            return self
        pos = {int(a): k for k, a in enumerate(self.crest_atoms)}
        order = np.array([pos[int(a)] for a in other.crest_atoms])
        return self.copy(crest_atoms=self.crest_atoms[order], crest_dirs=self.crest_dirs[order],
                         crest_lengths=self.crest_lengths[order], crest_bases=self.crest_bases[order])

    def transformed(self, rotation, translation=(0.0, 0.0, 0.0), scale: float = 1.0) -> "MedialModel":
        """The model moved by ``x -> scale * R x + t`` (spokes turn, lengths scale)."""
        r = np.asarray(rotation, dtype=np.float64)
        t = np.asarray(translation, dtype=np.float64)
        return replace(
            self.copy(),
            hubs=scale * self.hubs @ r.T + t,
            up_dirs=self.up_dirs @ r.T,
            down_dirs=self.down_dirs @ r.T,
            crest_dirs=self.crest_dirs @ r.T,
            crest_bases=scale * self.crest_bases @ r.T + t,
            up_lengths=scale * self.up_lengths,
            down_lengths=scale * self.down_lengths,
            crest_lengths=scale * self.crest_lengths,
        )
