"""ISO canned cycles (drilling G73, G81, G82, G83, G85, G86, G89; rigid tapping G84, G74) expanded into moves.

The expansion follows RS274NGC (LinuxCNC's interpreter documentation), which
Fanuc's cycles match in their motion:

* the *initial level* ``il`` is the Z when the cycle mode starts (it is kept
  while cycle blocks follow each other, as in the LinuxCNC golden output);
* ``R`` is the retract plane: absolute, or in G91 an increment from ``il``;
  ``Z`` is the hole bottom: absolute, or in G91 an increment from R;
* the clearance level is R with G99 and max(il, R) with G98 (the default);
* per hole: rapid up to the clearance level, rapid over the hole, rapid down
  to R, the cycle's in-feed, and the retract (rapid; G85/G89 feed out to R);
* G83 pecks by ``Q`` back to R, G73 by a small retract; both return to
  :data:`PECK_CLEARANCE_MM` above the previous depth before feeding on;
* ``L`` (LinuxCNC) or ``K`` (Fanuc) repeats the hole, incrementally in G91.
* G84 (right-hand) and G74 (left-hand) rigid tapping, as RS274NGC and Fanuc define them:
  feed to Z at the tapping feed (the spindle-synchronised F: S × pitch per minute in G94,
  the pitch per revolution in G95), the P dwell, the spindle reversal (an EVENT block
  :data:`REVERSAL`, whose time is the machine's ``tapping_reversal_s``), feed back out to R
  at the same feed, the reversal back to the original direction, then the clearance level.
  G74 moves the same way (only the spindle turns the other way).

Sinumerik ``CYCLE84(RTP, RFP, SDIS, DP, DPR, DIT, SDAC, MPIT, PIT, POSS, SST, SST1)``, rigid
tapping at the current position (:func:`cycle84_moves`), moves the same way: G0 to RFP + SDIS,
tapping to DP (or RFP − DPR) at SST × pitch, the dwell DIT, the reversal, out to RFP + SDIS at
SST1 × pitch (SST1 0: SST), the reversal to SDAC, G0 to RTP.  The pitch is PIT, or the ISO
coarse pitch of the thread size MPIT (:data:`ISO_COARSE_PITCH_MM`).  The spindle orientation
POSS and the parameters after SST1 (chip breaking, tables) are not simulated.

Still refused (:mod:`controller.nc.gcodes`): G76 fine boring and G87 back boring (both move
with an oriented spindle and a shift Q of the tool off the bore wall, which needs the
machine's orientation and shift direction), and G88 (the operator retracts by hand).

Every move of one hole carries the cycle block's source location.
"""

from __future__ import annotations

from controller.nc.blocks import Block, Motion

PECK_CLEARANCE_MM = 0.254  # LinuxCNC's 0.010 in: retract and re-approach distance of G73/G83 pecks
CYCLES = ("G73", "G81", "G82", "G83", "G85", "G86", "G89", "G84", "G74")
TAPPING = ("G84", "G74")
#: Code of the EVENT block of a tapping cycle's spindle reversal (``Block.stop_code``).
REVERSAL = "SPINDLE_REVERSAL"


#: ISO 261 coarse thread pitch of metric thread sizes M3 … M48 (CYCLE84 MPIT), mm.
ISO_COARSE_PITCH_MM = {3: 0.5, 4: 0.7, 5: 0.8, 6: 1.0, 8: 1.25, 10: 1.5, 12: 1.75, 14: 2.0, 16: 2.0, 18: 2.5,
                       20: 2.5, 22: 2.5, 24: 3.0, 27: 3.0, 30: 3.5, 33: 3.5, 36: 4.0, 39: 4.0, 42: 4.5, 45: 4.5,
                       48: 5.0}


class CycleState:
    """Sticky cycle words (Fanuc/LinuxCNC keep R, Z, Q, P between holes)."""

    __slots__ = ("initial_z", "r", "z", "q", "p_s")

    def __init__(self, initial_z: float):
        self.initial_z = initial_z
        self.r: float | None = None  # programmed value (scaled to mm), not yet resolved
        self.z: float | None = None
        self.q: float | None = None
        self.p_s = 0.0


def expand_hole(code: str, state: CycleState, start, xy, incremental: bool, retract_to_r: bool,
                offset_z: float, feed_mm_s: float, make) -> list[Block]:
    """Moves of one hole.  ``make(motion, start, end, dwell_s=0, code="")`` builds a Block."""
    il = state.initial_z
    r = il + state.r if incremental else state.r + offset_z
    bottom = r + state.z if incremental else state.z + offset_z
    clear = r if retract_to_r else max(il, r)
    x, y = xy
    moves: list[Block] = []
    pos = start

    def go(motion, end, dwell_s=0.0, code=""):
        nonlocal pos
        moves.append(make(motion, pos, end, dwell_s, code))
        pos = end

    go(Motion.RAPID, (pos[0], pos[1], clear))
    go(Motion.RAPID, (x, y, clear))
    if r != clear:
        go(Motion.RAPID, (x, y, r))
    if code in ("G83", "G73") and state.q:
        depth = r
        while depth - state.q > bottom + 1e-9:
            depth -= state.q
            go(Motion.LINEAR, (x, y, depth))
            if code == "G83":
                go(Motion.RAPID, (x, y, r))
            else:
                go(Motion.RAPID, (x, y, depth + PECK_CLEARANCE_MM))
            go(Motion.RAPID, (x, y, min(r, depth + PECK_CLEARANCE_MM)))
        go(Motion.LINEAR, (x, y, bottom))
    else:
        go(Motion.LINEAR, (x, y, bottom))
    if code in ("G82", "G89", *TAPPING) and state.p_s > 0:
        go(Motion.DWELL, pos, state.p_s)
    if code in TAPPING:  # reverse, feed out synchronised, reverse back
        go(Motion.EVENT, pos, code=REVERSAL)
        go(Motion.LINEAR, (x, y, r))
        go(Motion.EVENT, pos, code=REVERSAL)
    if code in ("G85", "G89"):
        go(Motion.LINEAR, (x, y, r))
    go(Motion.RAPID, (x, y, clear))
    return moves


def cycle84_moves(start, rtp: float, clearance: float, bottom: float, dwell_s: float, feed_in_mm_s: float,
                  feed_out_mm_s: float, make) -> list[Block]:
    """Moves of Sinumerik CYCLE84 at ``start``'s X Y: ``clearance`` = RFP + SDIS, ``bottom`` the
    thread depth, ``rtp`` the retraction plane (absolute Z, mm); ``make(motion, start, end,
    dwell_s=0, code="", feed_mm_s=None)`` builds a Block."""
    x, y, _ = start
    moves: list[Block] = []
    pos = start

    def go(motion, end, dwell=0.0, code="", feed=None):
        nonlocal pos
        moves.append(make(motion, pos, end, dwell, code, feed))
        pos = end

    go(Motion.RAPID, (x, y, clearance))
    go(Motion.LINEAR, (x, y, bottom), feed=feed_in_mm_s)
    if dwell_s > 0:
        go(Motion.DWELL, pos, dwell_s)
    go(Motion.EVENT, pos, code=REVERSAL)
    go(Motion.LINEAR, (x, y, clearance), feed=feed_out_mm_s)
    go(Motion.EVENT, pos, code=REVERSAL)
    go(Motion.RAPID, (x, y, rtp))
    return moves
