"""The controller's path for a whole program: elements, joints, events, queries along s.

:class:`Path` is made by :func:`controller.path.build_path`.  Everything is a
function of the arc length s (mm, 0 at the program start, motion only):
``evaluate`` gives position, unit tangent T, curvature vector K = dT/ds and
Q = dK/ds; ``line_at`` / ``block_at`` / ``element_at`` map s back to the
program.  Per-element and per-joint data are stored column-wise (numpy arrays,
read-only); ``path.elements`` and ``path.joints`` give one record per item on
demand, so a program of many blocks makes no per-element objects up front.

Ownership of s: an element, and a block, owns [s_begin, s_end); the path end
s = L belongs to the last one.  Zero-length motion blocks (start == end within
``ZERO_LENGTH_MM``), dwells, stops and machine functions own nothing: they begin
and end at the s where they occur.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from controller.nc.blocks import Block, Modal, Motion
from controller.path.elements import Geometry, sorted_lookup
from controller.path.extent import path_bounds
from controller.path.settings import PathSettings

EVAL_CHUNK = 1 << 15  # points per vectorised evaluation pass

#: Element kinds (``ElementTable.kind_code`` indexes this): lines, arcs, the spline types, and
#: "blend", the corner rounding of G641/G642/G645 (:mod:`controller.path.blend`), and
#: "compressed", G1 runs under COMPON/COMPCURV/COMPCAD (:mod:`controller.path.compressor`).
KIND_NAMES = ("line", "arc", "bspline", "cspline", "aspline", "cubic_bezier",
              "quadratic_bspline", "nurbs", "blend", "compressed")


@dataclass(frozen=True, slots=True)
class PathElement:
    """One geometric element: a line, an arc, (part of) a spline curve, or a corner blend."""

    index: int
    kind: str  # one of KIND_NAMES
    s_start_mm: float
    length_mm: float
    first_block: int  # index into Path.blocks
    last_block: int
    motion: Motion
    feed_mm_s: float  # feed of the first block, mm/s (F may change inside a spline: Path.feed_at)
    rapid: bool  # G0: runs at the machine's rapid rate
    modal: Modal  # modal state of the first block

    @property
    def s_end_mm(self) -> float:
        return self.s_start_mm + self.length_mm


@dataclass(frozen=True, slots=True)
class Joint:
    """The boundary between element ``index`` and ``index + 1``.

    Tangents are unit vectors; curvatures in 1/mm (vectors K = dT/ds).
    ``tangent_continuous``: the tangent turns by less than
    ``PathSettings.tangent_tolerance_rad``.  ``exact_stop``: a block ending here
    has G9 or G60/G61 path mode (also a zero-length block at this s).
    ``motion_change``: RAPID on one side, feed motion on the other.
    ``has_event``: a dwell or stop happens at this joint.
    """

    index: int
    s_mm: float
    tangent_in: np.ndarray
    tangent_out: np.ndarray
    curvature_in: np.ndarray
    curvature_out: np.ndarray
    angle_rad: float
    block_after: int
    tangent_continuous: bool
    exact_stop: bool
    motion_change: bool
    has_event: bool


@dataclass(frozen=True, slots=True)
class PathEvent:
    """Something that happens at one s without motion (see :mod:`controller.path.events`).

    ``kind``: "dwell" (G4), "stop" (M0, or M1 with the optional-stop switch on: see ``code``),
    "program_end" (M2/M30, or the end of a program without one: ``code`` ""), "machine" (a
    machine function of an EVENT block: ``code`` "M6", "M5", "M8" ...), "spindle" (a feed
    move waits for the spindle: ``code`` "S<rpm>"), "program_start" (``line`` 0), or "exact_stop" (G9/G60
    on a block that ends inside a spline element; exact stops at element ends are joint flags).
    ``dwell_s``: how long the set-point is held here, s (0: none); ``category``: what that
    time is, one of :data:`controller.path.events.CATEGORIES` ("" for exact stops).
    """

    kind: str
    s_mm: float
    block_index: int
    line: int
    dwell_s: float = 0.0
    code: str = ""
    category: str = ""


@dataclass(frozen=True, eq=False)
class ElementTable:
    """Per-element columns, shape (E,)."""

    kind_code: np.ndarray  # index into KIND_NAMES
    s_start_mm: np.ndarray
    length_mm: np.ndarray
    first_block: np.ndarray
    last_block: np.ndarray
    rapid: np.ndarray


@dataclass(frozen=True, eq=False)
class JointTable:
    """Per-joint columns, shape (J,) or (J, 3); joint j lies between elements j and j + 1."""

    s_mm: np.ndarray
    tangent_in: np.ndarray
    tangent_out: np.ndarray
    curvature_in: np.ndarray
    curvature_out: np.ndarray
    angle_rad: np.ndarray
    block_after: np.ndarray
    tangent_continuous: np.ndarray
    exact_stop: np.ndarray
    motion_change: np.ndarray
    has_event: np.ndarray


class _Records(Sequence):
    """Read-only sequence that makes one record per index on access."""

    def __init__(self, n: int, make):
        self._n, self._make = n, make

    def __len__(self) -> int:
        return self._n

    def __getitem__(self, i):
        if isinstance(i, slice):
            return [self._make(j) for j in range(*i.indices(self._n))]
        if i < 0:
            i += self._n
        if not 0 <= i < self._n:
            raise IndexError(i)
        return self._make(i)


@dataclass(frozen=True, eq=False)
class Path:
    """Arc-length parameterised path of a program (see the module docstring).

    Attributes
    ----------
    blocks : tuple of Block
        The program's blocks, as given to ``build_path``.
    settings : PathSettings
    length_mm : float
        Total path length L.
    start_mm : (3,) array
        Position at s = 0.
    block_s_mm : (B,) array
        s where each block begins (non-decreasing).
    block_end_s_mm : (B,) array
        s where each block ends.
    element_table, joint_table : ElementTable, JointTable
        Column-wise data; ``elements`` and ``joints`` give records.
    events : tuple of PathEvent
    """

    blocks: tuple[Block, ...]
    settings: PathSettings
    length_mm: float
    start_mm: np.ndarray
    block_s_mm: np.ndarray
    block_end_s_mm: np.ndarray
    element_table: ElementTable
    joint_table: JointTable
    events: tuple[PathEvent, ...]
    geometry: Geometry
    block_line: np.ndarray  # (B,) NC line of each block
    block_feed_mm_s: np.ndarray  # (B,) programmed feed of each block, mm/s
    owner_s_mm: np.ndarray  # (P,) begin s of the blocks that own path length
    owner_block: np.ndarray  # (P,) their block indices

    # --- records --------------------------------------------------------------------

    @property
    def elements(self) -> Sequence[PathElement]:
        """One :class:`PathElement` per element, in path order."""
        return _Records(len(self.element_table.s_start_mm), self._element)

    @property
    def joints(self) -> Sequence[Joint]:
        """One :class:`Joint` per element boundary, in path order."""
        return _Records(len(self.joint_table.s_mm), self._joint)

    def _element(self, i: int) -> PathElement:
        t = self.element_table
        first = self.blocks[int(t.first_block[i])]
        return PathElement(i, KIND_NAMES[t.kind_code[i]], float(t.s_start_mm[i]),
                           float(t.length_mm[i]), int(t.first_block[i]), int(t.last_block[i]),
                           first.motion, first.feed_mm_s, bool(t.rapid[i]), first.modal)

    def _joint(self, i: int) -> Joint:
        t = self.joint_table
        return Joint(i, float(t.s_mm[i]), t.tangent_in[i], t.tangent_out[i], t.curvature_in[i],
                     t.curvature_out[i], float(t.angle_rad[i]), int(t.block_after[i]),
                     bool(t.tangent_continuous[i]), bool(t.exact_stop[i]),
                     bool(t.motion_change[i]), bool(t.has_event[i]))

    # --- queries along s ----------------------------------------------------------

    def _check_s(self, s_mm, sorted_input: bool = False) -> np.ndarray:
        s = np.atleast_1d(np.asarray(s_mm, dtype=float))
        if not s.size:
            return s
        slack = 1e-9 * (1.0 + self.length_mm)
        if sorted_input and not (s[1:] >= s[:-1]).all():  # one cheap pass; NaN fails it too
            raise ValueError("sorted_input=True but s is not non-decreasing (or has NaN)")
        lo, hi = (s[0], s[-1]) if sorted_input else (s.min(), s.max())  # NaN: min/max are NaN
        if not (lo >= -slack and hi <= self.length_mm + slack):
            raise ValueError(
                f"s outside the path [0, {self.length_mm:.6g}] mm: {s.min():.6g}..{s.max():.6g}"
            )
        if lo < 0.0 or hi > self.length_mm:
            return np.clip(s, 0.0, self.length_mm)
        return s

    def evaluate(self, s_mm: np.ndarray, order: int = 3, *, sorted_input: bool = False) -> tuple[np.ndarray, ...]:
        """Geometry at path positions ``s_mm``.

        Parameters
        ----------
        s_mm : (N,) array_like
            Arc lengths in [0, L], mm, any order.
        order : int, 0..3
            Number of derivatives to return.
        sorted_input : bool
            ``s_mm`` is non-decreasing (as the interpolator's IPO cycles are): the elements
            are then looked up among those between s[0] and s[-1] only (a merge instead of a
            binary search per point).  The result is exactly the same as without it; the
            order is checked (one comparison pass) and ValueError is raised if it does not hold.

        Returns
        -------
        tuple of (N, 3) arrays
            ``(pos_mm, T, K_1_mm, Q_1_mm2)[:order + 1]``: position, unit tangent,
            curvature vector dT/ds and its derivative dK/ds.  At an element
            boundary the element that begins there is used.
        """
        if not 0 <= order <= 3:
            raise ValueError("order must be 0, 1, 2 or 3")
        s = self._check_s(s_mm, sorted_input)
        geo = self.geometry
        if geo.n_elements == 0:
            pos = np.tile(self.start_mm, (len(s), 1))
            return (pos,) + tuple(np.zeros_like(pos) for _ in range(order))
        e = geo.element_of(s, sorted_input)
        local = s - geo.s_start_mm.take(e)
        np.minimum(np.maximum(local, 0.0, out=local), geo.length_mm.take(e), out=local)
        if len(s) <= EVAL_CHUNK:
            return tuple(geo.evaluate(e, local, order, sorted_input))
        out = tuple(np.empty((len(s), 3)) for _ in range(order + 1))
        for i in range(0, len(s), EVAL_CHUNK):  # chunks keep the temporaries in cache
            j = i + EVAL_CHUNK
            geo.evaluate(e[i:j], local[i:j], order, sorted_input, out=[o[i:j] for o in out])
        return out

    def element_at(self, s_mm: np.ndarray, *, sorted_input: bool = False) -> np.ndarray:
        """Element index (into ``elements``) at each s, int array (N,) (``sorted_input``: see ``evaluate``)."""
        return self.geometry.element_of(self._check_s(s_mm, sorted_input), sorted_input)

    def block_at(self, s_mm: np.ndarray, *, sorted_input: bool = False) -> np.ndarray:
        """Index of the block (into ``blocks``) that moves the tool at each s, int array (N,).

        ``sorted_input``: ``s_mm`` is non-decreasing (faster, same result; see ``evaluate``).
        """
        s = self._check_s(s_mm, sorted_input)
        if len(self.owner_block) == 0:
            return np.zeros(len(s), np.intp)
        return self.owner_block.take(sorted_lookup(self.owner_s_mm, s, sorted_input))

    def line_at(self, s_mm: np.ndarray, *, sorted_input: bool = False) -> np.ndarray:
        """NC source line of the block at each s, int array (N,) (``sorted_input``: see ``block_at``)."""
        return self.block_line.take(self.block_at(s_mm, sorted_input=sorted_input))

    def feed_at(self, s_mm: np.ndarray, *, sorted_input: bool = False) -> np.ndarray:
        """Programmed feed (mm/s) of the block at each s (RAPID blocks: see ``rapid_at``)."""
        return self.block_feed_mm_s.take(self.block_at(s_mm, sorted_input=sorted_input))

    def rapid_at(self, s_mm: np.ndarray, *, sorted_input: bool = False) -> np.ndarray:
        """True where the element at s is a G0 rapid, bool array (N,)."""
        return self.element_table.rapid.take(self.element_at(s_mm, sorted_input=sorted_input))

    # --- whole-path helpers ---------------------------------------------------------

    def sample_s(self, step_mm: float) -> np.ndarray:
        """Path positions every ≤ ``step_mm`` that include every block boundary, sorted (M,)."""
        if not step_mm > 0:
            raise ValueError("step_mm must be positive")
        begin = self.owner_s_mm
        end = np.append(begin[1:], self.length_mm)
        if begin.size == 0:
            return np.zeros(1)
        counts = np.maximum(1, np.ceil((end - begin) / step_mm - 1e-9)).astype(np.intp)
        first = np.repeat(np.cumsum(counts) - counts, counts)
        local = np.arange(counts.sum()) - first
        s = np.repeat(begin, counts) + local * np.repeat((end - begin) / counts, counts)
        return np.append(s, self.length_mm)

    def sample(self, step_mm: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Dense export: ``(s_mm (M,), pos_mm (M, 3), lines (M,))`` every ≤ ``step_mm``.

        Every block boundary (so every element boundary) is a sample, and the
        path end is the last one.
        """
        s = self.sample_s(step_mm)
        return s, self.evaluate(s, 0, sorted_input=True)[0], self.line_at(s, sorted_input=True)

    def bounding_box(self) -> tuple[np.ndarray, np.ndarray]:
        """(min_mm (3,), max_mm (3,)) of the path (exact for lines, circles and spline curves)."""
        return path_bounds(self)
