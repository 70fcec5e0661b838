"""The planner's input from the path stage: Path + MachineModel -> PathSamples.

The planner sees the path only at samples on an arc-length grid.  The grid is the nominal
step (``DEFAULT_STEP_MM``; on a straight block only within its stopping distance of each end,
geometrically sparser in its middle up to ``grid.MAX_STEP_MM``) plus every block boundary,
joint and event, made denser where a planner cap dips between samples or the curvature is not resolved (:func:`planner_grid`, with
:func:`controller.planner.grid.refine_grid`).  At each sample the path gives r, T, K, Q, the
programmed feed and the block; the joint table gives the knees, the stops and the curvature
jumps at tangent joints.

This is the planner's one module that reads the stages before it: the path stage's ``Path``
(``sample_s``, ``evaluate``, ``feed_at``, ``rapid_at``, ``block_at``, ``line_at``, ``events``,
``joint_table``, the block tables) and the NC blocks' dynamics word (:func:`profile_for`).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from controller.errors import PlanningError
from controller.nc import Block, Dynamics
from controller.path import KIND_NAMES, Path
from controller.planner.grid import MAX_STEP_MM, nominal_grid, refine_grid
from controller.planner.scurve import scurve_distance_mm
from controller.planner.types import PathSamples, PlannerLimits, Profile
from machine_models import MachineModel

#: Nominal planner grid step along the path, mm (block boundaries, knees and stops are always on it).
DEFAULT_STEP_MM = 0.25
#: Curvatures of the two sides of a tangent joint closer than this are one curvature (no jump), 1/mm.
CURVATURE_JUMP_1_MM = 1e-6
#: s on the left of a sample, for the lower feed of the two blocks at a boundary, mm.
LEFT_MM = 1e-9
#: A joint within this of a sample is on the grid, mm.
ON_GRID_MM = 1e-9


def profile_for(blocks: Sequence[Block]) -> Profile:
    """SOFT unless the program's blocks are all BRISK (or DRIVE, planned like BRISK)."""
    dynamics = {b.modal.dynamics for b in blocks}
    return Profile.BRISK if dynamics and dynamics <= {Dynamics.BRISK, Dynamics.DRIVE} else Profile.SOFT


def planner_grid(path: Path, machine: MachineModel, step_mm: float = DEFAULT_STEP_MM,
                 max_step_mm: float = MAX_STEP_MM) -> np.ndarray:
    """The planner's arc-length grid (M,), mm, sorted: every ``step_mm`` (on straight blocks near
    their ends only, up to ``max_step_mm`` apart in their middles: :func:`_nominal`; ``max_step_mm``
    = ``step_mm`` gives the uniform grid), every joint and event,
    and the points :func:`~controller.planner.grid.refine_grid` adds where a planner cap dips,
    or the curvature is not resolved, between samples (compensated corners change curvature
    within a few hundredths of a mm, which a 0.25 mm grid would miss)."""
    extra = [e.s_mm for e in path.events]
    extra.extend(path.joint_table.s_mm.tolist())  # every joint is a sample: a short element is seen
    s = np.unique(np.concatenate([_nominal(path, machine, step_mm, max_step_mm), np.asarray(extra, dtype=float)]))
    s = s[(s >= 0.0) & (s <= path.length_mm)]
    ctl = machine.controller
    left = np.maximum(s - LEFT_MM, 0.0)
    v_top = np.maximum(path.feed_at(s, sorted_input=True), path.feed_at(left, sorted_input=True)) * ctl.feed_override
    rapid_top = max(ctl.rapid_feed_mm_s, *machine.axis_rapid_mm_s)  # no G0 runs faster (rapid_speed_mm_s)
    v_top = np.where(path.rapid_at(s, sorted_input=True) | path.rapid_at(left, sorted_input=True), rapid_top, v_top)

    joints = np.asarray(path.joint_table.s_mm, dtype=float)

    def derivatives(x: np.ndarray):
        ordered = x.size < 2 or bool(np.all(x[1:] >= x[:-1]))  # the first grid is; midpoints are not
        t, k, q = path.evaluate(x, 3, sorted_input=ordered)[1:]
        return (t, *_larger_side(path, x, joints, k, q, ordered))

    return refine_grid(s, derivatives, PlannerLimits.from_machine(machine), v_top)


def _nominal(path: Path, machine: MachineModel, step_mm: float, max_step_mm: float) -> np.ndarray:
    """The nominal grid (M,), mm: ``Path.sample_s(step_mm)``'s samples, sparse in the middle of
    the blocks that are all straight line (:func:`~controller.planner.grid.nominal_grid`).

    A straight block keeps the nominal step within its stopping distance of each end: the
    jerk-limited distance from rest to its top speed (programmed feed × override, the machine's
    highest rapid rate on G0) at the lowest axis acceleration and the lowest of the axis and
    path jerks, times the path share of curved samples (``PlannerLimits.shares``, 1 unless
    md20602) (``scurve_distance_mm``).  No sample's path budget A, J starts below these (A =
    min_i a_i/|T_i| >= min_i a_i), nor does the look-ahead's, the lowest of its blocks'; so
    the look-ahead's braking curve to the block's end and the plan's S-curves from and to its
    joints run over nominal samples.  One step more covers the smooth caps' erosion by one
    sample (``velocity_limit``).  (The exact mode's axis check can lower A on curved samples
    further; a look-ahead buffer holding such samples then brakes over a longer distance than
    the zone, seen at the sparser samples only.)"""
    begin = np.asarray(path.owner_s_mm, dtype=float)
    if begin.size == 0:
        return np.zeros(1)
    end = np.append(begin[1:], path.length_mm)
    el = path.element_table
    not_line = np.concatenate([[0], np.cumsum(el.kind_code != KIND_NAMES.index("line"))])
    starts = np.asarray(el.s_start_mm, dtype=float)
    first = np.clip(np.searchsorted(starts, begin, side="right") - 1, 0, max(starts.size - 1, 0))
    last = np.clip(np.searchsorted(starts, end, side="left") - 1, first, max(starts.size - 1, 0))
    straight = (not_line[last + 1] - not_line[first]) == 0 if starts.size else np.zeros(begin.size, bool)
    ctl = machine.controller
    mid = 0.5 * (begin + end)
    v_top = path.feed_at(mid, sorted_input=True) * ctl.feed_override
    rapid_top = max(ctl.rapid_feed_mm_s, *machine.axis_rapid_mm_s)
    v_top = np.where(path.rapid_at(mid, sorted_input=True), rapid_top, v_top)
    limits = PlannerLimits.from_machine(machine)
    _, a_share, _, j_share = limits.shares()  # the path share on curved samples (md20602), else 1
    a_low = min(limits.a_max_mm_s2) * a_share
    j_low = min(min(limits.j_max_mm_s3) * j_share, limits.max_path_jerk_mm_s3)
    zone = scurve_distance_mm(0.0, v_top, a_low, j_low) + step_mm
    return nominal_grid(begin, end, step_mm, straight, zone, max_step_mm)


def _larger_side(path: Path, s: np.ndarray, joints_mm: np.ndarray, curvature: np.ndarray, dcurvature: np.ndarray,
                 ordered: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """K and Q (each (N, 3)) with the larger of the two sides at the samples that lie on a
    joint (``joints_mm`` sorted): the path evaluates a joint on the element after it, but the
    speed there must suit both elements (a blend whose curvature runs down to 0 at its end
    meets the next line with |Q| = dK/ds of the blend, tens of 1/mm², not 0)."""
    k, q = np.array(curvature, dtype=float), np.array(dcurvature, dtype=float)
    if joints_mm.size == 0 or s.size == 0:
        return k, q
    j = np.clip(np.searchsorted(joints_mm, s), 0, joints_mm.size - 1)
    at = np.flatnonzero((np.abs(joints_mm[j] - s) < ON_GRID_MM) & (s > LEFT_MM))
    if at.size == 0:
        return k, q
    _, _, k_left, q_left = path.evaluate(s[at] - LEFT_MM, 3, sorted_input=ordered)
    for mine, left in ((k, k_left), (q, q_left)):
        larger = np.linalg.norm(left, axis=1) > np.linalg.norm(mine[at], axis=1)
        mine[at[larger]] = left[larger]
    return k, q


def _rapid_feed(path: Path, machine: MachineModel, s: np.ndarray, left: np.ndarray, tangent: np.ndarray,
                block: np.ndarray, rapid: np.ndarray) -> np.ndarray:
    """G0 feed (N,) mm/s at the samples where ``rapid``: the machine's rapid speed along the
    path tangent (``MachineModel.rapid_speed_mm_s``: each axis within its G0 rate, in
    interpolated mode the path rate too); a sample on a block boundary takes the lower speed of
    its two sides (tangent at ``left`` = s − LEFT_MM for the block before)."""
    v = np.full(s.shape, np.inf)
    v[rapid] = machine.rapid_speed_mm_s(tangent[rapid])
    boundary = rapid & path.rapid_at(left, sorted_input=True) & (path.block_at(left, sorted_input=True) != block)
    if np.any(boundary):
        t_left = path.evaluate(left[boundary], 1, sorted_input=True)[1]
        v[boundary] = np.minimum(v[boundary], machine.rapid_speed_mm_s(t_left))
    return v


def path_samples(path: Path, machine: MachineModel, step_mm: float = DEFAULT_STEP_MM,
                 max_step_mm: float = MAX_STEP_MM) -> PathSamples:
    """The planner's view of the path: r, T, K, Q and the feed on :func:`planner_grid`, with the
    joint facts (knees, stops, and the curvature jumps at tangent joints in ``jump_s_mm`` /
    ``jump_dk``).

    At a tangent joint the curvature of the larger side is used (the speed there must suit
    both); a sample on a block boundary takes the lower feed of the two blocks; rapid blocks
    carry the machine's rapid speed along their tangent (``_rapid_feed``); every feed is multiplied by the machine's feed override.

    Raises
    ------
    PlanningError
        A block whose feed (× override) is not positive, named by its NC location.
    """
    ctl = machine.controller
    s = planner_grid(path, machine, step_mm, max_step_mm)
    pos, tan, curv, dcurv = path.evaluate(s, 3, sorted_input=True)
    curv, dcurv = _larger_side(path, s, np.asarray(path.joint_table.s_mm, dtype=float), curv, dcurv)
    left = np.maximum(s - LEFT_MM, 0.0)
    block = path.block_at(s, sorted_input=True)
    feed = np.minimum(path.feed_at(s, sorted_input=True), path.feed_at(left, sorted_input=True)) * ctl.feed_override
    rapid = path.rapid_at(s, sorted_input=True) | path.rapid_at(left, sorted_input=True)
    if np.any(rapid):
        feed = np.where(rapid, _rapid_feed(path, machine, s, left, tan, block, rapid), feed)
    if np.any(~(feed > 0)):
        k = int(np.flatnonzero(~(feed > 0))[0])
        raise PlanningError("feed is zero", path.blocks[block[k]].loc)
    jt = path.joint_table
    stops = [e.s_mm for e in path.events]
    knee_s, knee_in, knee_out = np.zeros(0), np.zeros((0, 3)), np.zeros((0, 3))
    knee_line, knee_dk = np.zeros(0, dtype=np.int64), np.zeros((0, 3))
    jumps, jump_dk = np.zeros(0), np.zeros((0, 3))
    if jt.s_mm.size:
        stop_mask = jt.exact_stop | jt.motion_change | jt.has_event
        stops.extend(jt.s_mm[stop_mask].tolist())
        knee_mask = ~jt.tangent_continuous & ~stop_mask
        knee_s = jt.s_mm[knee_mask]
        knee_in, knee_out = jt.tangent_in[knee_mask], jt.tangent_out[knee_mask]
        knee_dk = jt.curvature_out[knee_mask] - jt.curvature_in[knee_mask]
        if knee_s.size:
            knee_line = path.line_at(knee_s)
        # at tangent joints, take the larger curvature of the two sides
        k = np.searchsorted(s, jt.s_mm)
        on_grid = (k < s.size) & (np.abs(s[np.minimum(k, s.size - 1)] - jt.s_mm) < ON_GRID_MM)
        kin, kout = jt.curvature_in, jt.curvature_out
        larger = np.where((np.linalg.norm(kin, axis=1) > np.linalg.norm(kout, axis=1))[:, None], kin, kout)
        curv[k[on_grid]] = larger[on_grid]
        jump = (np.linalg.norm(kin - kout, axis=1) > CURVATURE_JUMP_1_MM) & jt.tangent_continuous & ~stop_mask
        jumps = jt.s_mm[jump]
        jump_dk = (kout - kin)[jump]
    element = path.element_at(s, sorted_input=True)
    arc_id = np.where(path.element_table.kind_code[element] == KIND_NAMES.index("arc"), element, -1)
    block_starts = np.asarray(path.block_s_mm, dtype=float)
    ends = np.unique(np.append(block_starts[block_starts > 0.0], path.length_mm))
    stops_arr = np.unique(np.asarray(stops, dtype=float))
    stops_arr = stops_arr[(stops_arr > 0.0) & (stops_arr < path.length_mm)]
    return PathSamples(
        s_mm=s, tangent=tan, curvature=curv, dcurvature=dcurv, feed_mm_s=feed, line=path.block_line[block],
        block=block, block_end_s_mm=ends, stop_s_mm=stops_arr, knee_s_mm=knee_s,
        knee_dir_in=np.asarray(knee_in, float).reshape(-1, 3), knee_dir_out=np.asarray(knee_out, float).reshape(-1, 3),
        knee_line=np.asarray(knee_line, np.int64), knee_dk=np.asarray(knee_dk, float).reshape(-1, 3),
        position_mm=pos, jump_s_mm=jumps, jump_dk=jump_dk,
        arc_id=arc_id,
    )
