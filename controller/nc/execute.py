"""Step 4 of a line: build its block(s) from the :class:`~controller.nc.resolve.Resolution` and commit.

In this order: the block (a frame change, a dwell, a canned cycle's moves, a
motion block, or none), the commit of the line's modal values
(:meth:`~controller.nc.state.ReaderState.commit`), the M codes (stops, program
end, ``M98``/``M99`` subprograms), and last the control statement
(:mod:`controller.nc.flow`).  A frame block (``TRANS``, ``ATRANS``, ``G92``)
makes no block and runs neither its M codes nor a control statement; a dwell
block runs its M codes.
"""

from __future__ import annotations

from dataclasses import replace

from controller.nc.block_error import BlockError, ProgramEnd
from controller.nc.blocks import Block, Motion, PathMode
from controller.nc.canned import CYCLES
from controller.nc.coordinates import WORK_OFFSETS, ZERO_MM, words_target_mm
from controller.nc.flow import call_subprogram, return_from_subprogram, run_flow
from controller.nc.gcodes import M_CODES, Dialect
from controller.nc.motion_blocks import (
    cycle84_blocks, cycle_blocks, dwell_block, event_block, motion_block, path_feed_mm_s, spline_degree_word, stop_block,
)
from controller.nc.resolve import Resolution
from controller.nc.state import SPLINE_MOTIONS, ReaderState
from controller.nc.words import Word

Blocks = Block | list[Block] | None
_EXTRA_AXES = frozenset("ABCUVWE")
_ARC_OR_SPLINE_WORDS = ("I", "J", "K", "CR", "R", "PW", "SD", "PL")


def execute(state: ReaderState, res: Resolution) -> Blocks:
    """Step 4: the line's block(s) (a Block, a list of them, or None); raises BlockError or ProgramEnd."""
    words = res.words
    addr = words.addr

    def commit(modal_done: bool = False) -> None:
        state.commit(res.modal_changes, res.motion, res.incremental, res.length_scale, res.feed_scale,
                     res.feed_mm_min, words.assigns, modal_done=modal_done)

    if res.axis_words_are_offsets:
        _set_offset(state, res.axis_words_are_offsets, addr, res.length_scale, res.incremental)
        commit()
        return None

    if res.dwell:
        block = dwell_block(state, addr)
        commit()
        return _with_m_codes(state, block, words.mcodes, words.block_number, addr)

    has_axes = "X" in addr or "Y" in addr or "Z" in addr
    for k in sorted((k for k in _EXTRA_AXES if k in addr), key=lambda k: addr[k].column):  # line order
        state.warn(f"axis {k} is not simulated (3-axis model): its motion is ignored",
                   addr[k].column, addr[k].text, key=f"axis {k}")
    modal = state.modal
    new_modal = replace(modal, **res.modal_changes) if res.modal_changes else modal
    motion = res.motion

    if motion in CYCLES and not res.reference_return:
        blocks = cycle_blocks(state, motion, addr, res.incremental, res.length_scale, res.offset, res.feed_mm_min,
                              res.feed_scale, new_modal) if has_axes or "R" in addr else None
        state.modal = new_modal
        commit(modal_done=True)
        if blocks:
            state.pos = blocks[-1].end_mm
        result = _with_m_codes(state, blocks or None, words.mcodes, words.block_number, addr)
        if words.flow is not None:
            run_flow(state, words.flow)
        return result

    block = None
    if has_axes or (motion in ("G2", "G3") and any(k in addr for k in ("I", "J", "K"))) or (
        motion == "NURBS_FANUC" and "K" in addr
    ) or (motion == "NURBS_LCNC" and res.new_motion_started and "L" in addr):
        machine_iso = res.machine_coords and state.iso  # Fanuc G53: absolute machine coordinates, at rapid
        end = words_target_mm(state.pos, (addr.get("X"), addr.get("Y"), addr.get("Z")), res.length_scale,
                              (0.0, 0.0, 0.0) if res.machine_coords else res.offset,
                              res.incremental and not machine_iso)
        motion_for_block = "G0" if res.reference_return or machine_iso else motion
        feed = path_feed_mm_s(state, res.feed_mm_min, res.feed_scale, motion_for_block, addr)
        block = motion_block(state, motion_for_block, end, feed, new_modal, addr,
                             res.exact_stop or new_modal.path_mode is PathMode.EXACT_STOP,
                             words.block_number, res.new_motion_started, res.length_scale)
        if res.reference_return:
            block = [block, _reference_move(state, res, block, addr, new_modal)]
        if res.reference_return or machine_iso:
            res.motion = state.motion  # G28/G30/G53 keep the modal motion
    elif res.reference_return and state.dialect is Dialect.LINUXCNC:
        # LinuxCNC G28/G30 without axis words: every axis straight to the reference position
        feed = path_feed_mm_s(state, res.feed_mm_min, res.feed_scale, "G0", addr)
        start = motion_block(state, "G0", state.pos, feed, new_modal, addr, False, words.block_number, False,
                             res.length_scale)
        block = _reference_move(state, res, start, {"X": 1, "Y": 1, "Z": 1}, new_modal)
        res.motion = state.motion
    elif res.reference_return:
        pass
    elif motion == "BSPLINE" and "SD" in addr:
        spline_degree_word(state, addr)  # BSPLINE SD=2 before the first point
    elif motion not in SPLINE_MOTIONS and any(k in addr for k in _ARC_OR_SPLINE_WORDS):
        w = next(addr[k] for k in _ARC_OR_SPLINE_WORDS if k in addr)
        if not (state.iso and w.key == "R"):
            raise BlockError(f"{w.key} without a motion to apply it to", w)
    state.modal = new_modal
    commit(modal_done=True)
    if block is not None:
        state.pos = (block[-1] if isinstance(block, list) else block).end_mm
    if res.cycle_call is not None:  # CYCLE84 at the position the line reached
        tapping = cycle84_blocks(state, res.cycle_call, state.offset, state.length_scale, state.modal)
        block = [*_as_list(block), *tapping]
        state.pos = tapping[-1].end_mm
    result = _with_m_codes(state, block, words.mcodes, words.block_number, addr)
    if words.flow is not None:
        run_flow(state, words.flow)
    return result


def _reference_move(state: ReaderState, res: Resolution, via: Block, axes, modal) -> Block:
    """The second move of ``G28``/``G30``: from the intermediate point (the end of ``via``) at
    rapid to the reference position (the machine frame's ``home_mm``/``g30_mm``, machine
    coordinates), the axes programmed (``axes`` has "X"/"Y"/"Z") only."""
    if res.reference_return == "G30":
        p = res.words.addr.get("P")
        if p is not None and p.value not in (1.0, 2.0):
            raise BlockError(f"G30 P{p.value:g}: only the second reference position (P2) is modelled", p)
        target = state.frame.g30_mm
    else:
        target = state.frame.home_mm
    start = via.end_mm
    end = tuple(target[i] if k in axes else start[i] for i, k in enumerate("XYZ"))
    return Block(via.loc, Motion.RAPID, start, end, via.feed_mm_s, modal, exact_stop=via.exact_stop,
                 block_number=via.block_number)


def _set_offset(state: ReaderState, kind: str, addr: dict[str, Word], length_scale: float,
                incremental: bool) -> None:
    """``TRANS`` (offset = work offset + the axis words), ``ATRANS`` (offset += them), ``G92``
    (here = them), ``G10 L2 P<n>`` (work offset n = them, or += them in G91); mm."""
    values = {i: addr[k].value * length_scale for i, k in enumerate("XYZ") if k in addr}
    work = state.work_offset
    if kind == "TRANS":
        state.offset = tuple(work[i] + values.get(i, 0.0) for i in range(3))
    elif kind == "ATRANS":
        state.offset = tuple(state.offset[i] + values.get(i, 0.0) for i in range(3))
    elif kind == "G92":  # the current position gets the programmed coordinates
        state.offset = tuple(state.pos[i] - values[i] if i in values else state.offset[i] for i in range(3))
    else:
        _g10(state, addr, values, incremental)


def _g10(state: ReaderState, addr: dict[str, Word], values: dict[int, float], incremental: bool) -> None:
    """``G10 L2 P1..P6``: set a work offset (machine coordinates of the program zero, mm)."""
    lw, pw = addr.get("L"), addr.get("P")
    if lw is None or lw.value != 2:
        w = lw or next((addr[k] for k in ("P", "X", "Y", "Z", "R") if k in addr), None)
        state.warn("G10 data setting other than L2 (work offsets) is not simulated", w.column if w else 0,
                   w.text if w else "G10", key="G10")
        return
    if pw is None or pw.value != int(pw.value) or not 1 <= pw.value <= len(WORK_OFFSETS):
        raise BlockError(f"G10 L2 needs P1 … P{len(WORK_OFFSETS)} (the work offset G54 … G59)", pw or lw)
    name = WORK_OFFSETS[int(pw.value) - 1]
    old = state.work_table.get(name, ZERO_MM)
    new = tuple(old[i] + values.get(i, 0.0) if incremental else values.get(i, old[i]) for i in range(3))
    state.work_table = {**state.work_table, name: new}
    if state.work_name == name:  # the active one: the moves after this block use it
        state.offset = tuple(state.offset[i] - old[i] + new[i] for i in range(3))
        state.work_offset = new


def _with_m_codes(state: ReaderState, block: Blocks, mcodes: list[tuple[int, Word]], block_number: int | None,
                  addr: dict[str, Word]) -> Blocks:
    """Apply the line's M codes after its block, in line order: machine functions (M1 M5 M6 M7
    M8 M9) add an EVENT block, M0 a STOP block, ends raise ProgramEnd (M3/M4 were resolved into
    the line's modal spindle speed)."""
    if not mcodes:
        return block
    after: list[Block] = []
    for code, w in mcodes:
        kind, description = M_CODES.get(code, ("other", ""))
        if kind == "stop":
            after.append(stop_block(state, block_number, "M0"))
        elif kind == "event":
            after.append(event_block(state, block_number, f"M{code}"))
        elif kind == "spindle":
            continue
        elif kind == "end":
            raise ProgramEnd(_as_list(block) + after + [stop_block(state, block_number, f"M{code}")])
        elif kind == "call" and state.iso:
            call_subprogram(state, _m98_target(w, addr.get("P"), addr.get("L")), w)
        elif kind == "return" and state.iso:
            if not return_from_subprogram(state):
                state.warn("M99 in the main program: treated as program end", w.column, w.text, key="M99")
                raise ProgramEnd(_as_list(block) + after + [stop_block(state, block_number, "M99")])
        else:
            state.warn(f"M{code} (machine function) is not simulated", w.column, w.text, key=f"M{code}")
    if not after:
        return block
    return _as_list(block) + after


def _as_list(block: Blocks) -> list[Block]:
    if block is None:
        return []
    return block if isinstance(block, list) else [block]


def _m98_target(w: Word, p: Word | None, l: Word | None) -> tuple[int, int]:
    """(program number, repeats) of ``M98 P.. [L..]``; Fanuc also packs repeats into P (LLLLnnnn)."""
    if p is None:
        raise BlockError("M98 needs P (the subprogram number)", w)
    number = int(p.value)
    repeats = int(l.value) if l is not None else 1
    if number > 9999 and l is None:
        number, repeats = number % 10000, number // 10000
    if repeats < 0:
        raise BlockError("M98 repeat count L must not be negative", l)
    return number, repeats
