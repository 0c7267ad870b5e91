"""The discrete medial model: hubs with up, down and crest spokes, on a lattice or radial layout.

Layouts (docs/medial.md has the table): ``"lattice"`` (m-reps, legacy s-reps, Pablo), ``grid = (rows,
cols)``, atom ``(r, c)`` numbered ``r * cols + c``, crest spokes on the perimeter; ``"radial"``
(``.srep.json``), ``grid = (lines, steps + 1)``, atom ``(l, s)`` numbered ``l * (steps + 1) + s``, s = 0
on the spine and s = steps on the crest. Spokes are unit directions and lengths; crest spokes have
their own tail point.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from ..limits import COORD_MAX as _COORD_MAX
from ..tolerances import TOL


__all__ = ["MedialModel", "LAYOUTS"]

LAYOUTS = ("lattice", "radial")


def _unit_rows(name: str, v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v, axis=-1)
    bad = ~(n > 0) | ~np.isfinite(n)
    if bad.any():
        raise ValueError(f"{name}: spoke {int(np.argmax(bad))} has zero or non-finite direction")
    # Directions already unit to rounding are kept bit for bit, so files round-trip exactly.
    return np.where(np.abs(n - 1.0)[:, None] <= TOL.unit_length, v, v / n[:, None])


@dataclass
class MedialModel:
    """A discrete medial model (m-rep / s-rep).

    The constructor checks and normalizes its arguments: arrays become float64 of the shapes
    below (``n = grid[0] * grid[1]``), spoke directions are scaled to unit length (directions
    already unit to 1e-12 are kept bit for bit), ``grid`` becomes a tuple of ints.

    Attributes
    ----------
    layout : {"lattice", "radial"}
        How atoms are arranged and numbered (see the module's Layouts).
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

    Raises
    ------
    ValueError
        On an unknown layout, a grid that is not two positive sizes, arrays that do not reshape to
        the sizes above, zero or non-finite spoke directions, non-finite values or values beyond
        +-1e12, lengths that are not positive, or crest atoms outside ``[0, n)``.

    See Also
    --------
    rotflow.medial.ellipsoid_model : a model built analytically.

    Examples
    --------
    One atom with an up, a down and a crest spoke (a 1 x 1 lattice):

    >>> import numpy as np
    >>> m = MedialModel("lattice", (1, 1), hubs=[[0.0, 0.0, 0.0]],
    ...                 up_dirs=[[0.0, 0.0, 2.0]], up_lengths=[1.0],
    ...                 down_dirs=[[0.0, 0.0, -1.0]], down_lengths=[1.0],
    ...                 crest_atoms=[0], crest_dirs=[[1.0, 0.0, 0.0]], crest_lengths=[2.0],
    ...                 crest_bases=[[0.0, 0.0, 0.0]])
    >>> m.n_atoms, m.up_dirs.tolist(), m.crest_ends().tolist()
    (1, [[0.0, 0.0, 1.0]], [[2.0, 0.0, 0.0]])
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
        """Number of atoms (hubs), ``grid[0] * grid[1]``."""
        return self.grid[0] * self.grid[1]

    def index(self, i, j) -> np.ndarray:
        """Atom number of grid position ``(i, j)``: ``i * grid[1] + j`` (row-major).

        Parameters
        ----------
        i : int or array_like of int
            Row (lattice) or line (radial).
        j : int or array_like of int
            Column (lattice) or step from the spine (radial); broadcast against ``i``.

        Returns
        -------
        ndarray of int
            The atom numbers; not checked against the grid.

        Examples
        --------
        >>> from rotflow.medial import ellipsoid_model
        >>> m = ellipsoid_model(3, 5)
        >>> int(m.index(1, 2)), m.index([0, 2], 4).tolist()
        (7, [4, 14])
        """
        return np.asarray(i) * self.grid[1] + np.asarray(j)

    def edge_atoms(self) -> np.ndarray:
        """Atoms on the crest, in order around it (lattice: the perimeter; radial: s = steps).

        For a lattice the perimeter is walked from atom 0 along the first row, down the last
        column, back along the last row and up the first column; a single row is returned as is.

        Returns
        -------
        ndarray of int
            Atom numbers, each once: ``2 rows + 2 (cols - 2)`` of them for a lattice with at least
            two rows, ``lines`` for a radial model.

        Examples
        --------
        >>> from rotflow.medial import ellipsoid_model
        >>> ellipsoid_model(3, 4).edge_atoms().tolist()
        [0, 1, 2, 3, 7, 11, 10, 9, 8, 4]
        """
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
        ``lines - l`` are one point, and take the lower line's frame. Identity for lattices.

        Returns
        -------
        ndarray of int, shape (n,)
            ``twin[i]`` is ``i`` except at radial spine atoms ``(l, 0)``, where it is
            ``(min(l, (lines - l) % lines), 0)``.

        Examples
        --------
        >>> from rotflow.medial import ellipsoid_model
        >>> ellipsoid_model(2, 3).spine_twins().tolist()
        [0, 1, 2, 3, 4, 5]
        """
        twin = np.arange(self.n_atoms)
        if self.layout == "radial":
            lines = self.grid[0]
            l = np.arange(lines)
            other = (lines - l) % lines
            low = np.minimum(l, other)
            twin[self.index(l, 0)] = self.index(low, 0)
        return twin

    def copy(self, **changes) -> "MedialModel":
        """A copy with its own arrays and ``meta`` dict, with ``changes`` replacing fields.

        Other Parameters
        ----------------
        **changes
            New values for any of the fields (``hubs=...``, ``crest_atoms=...``); the result is
            checked as by the constructor.

        Returns
        -------
        MedialModel

        Raises
        ------
        ValueError
            If the changed model is invalid (see :class:`MedialModel`).
        TypeError
            For a keyword that is not a field.

        Examples
        --------
        >>> from rotflow.medial import ellipsoid_model
        >>> m = ellipsoid_model(3, 5)
        >>> moved = m.copy(hubs=m.hubs + [0.0, 0.0, 1.0])
        >>> float(moved.hubs[7, 2]), float(m.hubs[7, 2])
        (1.0, 0.0)
        """
        base = {k: (np.array(getattr(self, k)) if isinstance(getattr(self, k), np.ndarray) else getattr(self, k))
                for k in self.__dataclass_fields__}
        base["meta"] = dict(self.meta)
        base.update(changes)
        return MedialModel(**base)

    # -- geometry -----------------------------------------------------------------------------------
    def up_ends(self) -> np.ndarray:
        """Ends of the up spokes, ``hubs + up_lengths * up_dirs``, shape ``(n, 3)``.

        Returns
        -------
        ndarray, shape (n, 3)

        Examples
        --------
        >>> from rotflow.medial import ellipsoid_model
        >>> ellipsoid_model(3, 5, radii=(3.0, 1.6, 0.8)).up_ends()[7].tolist()  # center: z = c
        [0.0, 0.0, 0.8]
        """
        return self.hubs + self.up_lengths[:, None] * self.up_dirs

    def down_ends(self) -> np.ndarray:
        """Ends of the down spokes, ``hubs + down_lengths * down_dirs``, shape ``(n, 3)``.

        Returns
        -------
        ndarray, shape (n, 3)

        Examples
        --------
        >>> from rotflow.medial import ellipsoid_model
        >>> ellipsoid_model(3, 5, radii=(3.0, 1.6, 0.8)).down_ends()[7].tolist()
        [0.0, 0.0, -0.8]
        """
        return self.hubs + self.down_lengths[:, None] * self.down_dirs

    def crest_ends(self) -> np.ndarray:
        """Ends of the crest spokes, ``crest_bases + crest_lengths * crest_dirs``, shape ``(m, 3)``.

        Returns
        -------
        ndarray, shape (m, 3)
            In the order of :attr:`crest_atoms`.

        Examples
        --------
        >>> from rotflow.medial import ellipsoid_model
        >>> ellipsoid_model(3, 5).crest_ends().shape
        (12, 3)
        """
        return self.crest_bases + self.crest_lengths[:, None] * self.crest_dirs

    def same_structure(self, other: "MedialModel") -> str | None:
        """None if both models have the same layout, grid and crest atoms; else what differs.

        Crest atoms are compared as sets (their order may differ; see :meth:`in_crest_order_of`).

        Parameters
        ----------
        other : MedialModel
            The model to compare with.

        Returns
        -------
        str or None
            None when the models can be interpolated atom by atom, else a short phrase for a
            message, e.g. ``"grids differ (3 x 5 vs 3 x 7)"``.

        Examples
        --------
        >>> from rotflow.medial import bend_model, ellipsoid_model
        >>> m = ellipsoid_model(3, 5)
        >>> m.same_structure(bend_model(m, 0.2)) is None
        True
        >>> m.same_structure(ellipsoid_model(3, 7))
        'grids differ (3 x 5 vs 3 x 7)'
        """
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
        """This model with its crest spokes listed in ``other``'s crest order (same atoms).

        Parameters
        ----------
        other : MedialModel
            A model whose crest spokes sit on the same atoms (see :meth:`same_structure`).

        Returns
        -------
        MedialModel
            ``self`` itself when the orders already agree, else a reordered copy.

        Raises
        ------
        KeyError
            If ``other`` has a crest spoke on an atom that has none here.

        Examples
        --------
        >>> from rotflow.medial import ellipsoid_model
        >>> m = ellipsoid_model(3, 5)
        >>> rev = m.copy(crest_atoms=m.crest_atoms[::-1], crest_dirs=m.crest_dirs[::-1],
        ...              crest_lengths=m.crest_lengths[::-1], crest_bases=m.crest_bases[::-1])
        >>> rev.in_crest_order_of(m).crest_atoms.tolist() == m.crest_atoms.tolist()
        True
        >>> m.in_crest_order_of(m) is m
        True
        """
        if np.array_equal(self.crest_atoms, other.crest_atoms):
            return self
        pos = {int(a): k for k, a in enumerate(self.crest_atoms)}
        order = np.array([pos[int(a)] for a in other.crest_atoms])
        return self.copy(crest_atoms=self.crest_atoms[order], crest_dirs=self.crest_dirs[order],
                         crest_lengths=self.crest_lengths[order], crest_bases=self.crest_bases[order])

    def transformed(self, rotation, translation=(0.0, 0.0, 0.0), scale: float = 1.0) -> "MedialModel":
        """The model moved by ``x -> scale * R x + t`` (spokes turn, lengths scale).

        Hubs and crest bases map by ``scale * R x + t``, spoke directions by ``R``, lengths are
        multiplied by ``scale``; ``meta`` is copied.

        Parameters
        ----------
        rotation : array_like, shape (3, 3)
            The rotation ``R`` (not checked; a non-rotation is renormalized out of the directions,
            which then no longer follow the points).
        translation : array_like, shape (3,)
            The translation ``t``, applied after rotating and scaling.
        scale : float
            Uniform scale factor, positive.

        Returns
        -------
        MedialModel
            A new model; this one is not changed.

        Raises
        ------
        ValueError
            If ``scale`` is not positive (the lengths would not be).

        Examples
        --------
        >>> import numpy as np
        >>> from rotflow.medial import ellipsoid_model
        >>> m = ellipsoid_model(3, 5)
        >>> t = m.transformed(np.eye(3), translation=(1.0, 0.0, 0.0), scale=2.0)
        >>> t.hubs[7].tolist(), float(t.up_lengths[7] / m.up_lengths[7])
        ([1.0, 0.0, 0.0], 2.0)
        """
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
