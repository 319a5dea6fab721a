"""The pencil's heading branches: psi's sign and half turns per sample.

The ellipse is the same under psi -> -psi and a half turn, so the pencil's
heading is tangent + sign psi + pi/2 + k pi. Choosing sign and k before
solving (from a heading path that keeps |psi| <= psi_max and turns no
faster than allowed) makes the heading rate linear in psi; through the
paper's corner the pencil then turns about 18 deg, not 90, and through an
equal-width one (0.95 mm both legs) 10 deg, not 80.
"""

import dataclasses as dc
import math

import numpy as np


def choose_heading_branches(problem, psi, heading=None):
    """The problem with each sample's psi sign and half turns chosen.

    From the guess ``psi`` (>= 0): the pencil's heading tangent +- psi +
    pi/2, each sample's sign the one of least summed squared heading steps
    (each modulo a half turn; ``_guess_heading``), spread to the allowed
    turning rate, gives one continuous heading; each sample's branch is
    read off it (the sign of its psi and how many half turns it is from
    the tangent's). The branches are then consistent along the whole
    stroke, and a corner turns the short way for the widths either side.

    ``heading``, when given (a warm start's), is used instead of the one
    built from ``psi``.

    Returns (problem, psi0): the problem with ``sign`` and ``turn``, and
    the guess's |psi| on those branches, within [0, psi_max].
    """
    if problem.psi_max == 0:
        return problem, psi
    tangent = np.unwrap(problem.reference.tangent_headings())
    if heading is None:
        heading = _guess_heading(tangent, psi)
    heading = _feasible_heading(
        heading,
        tangent,
        problem.psi_max,
        0.9 * problem.config.max_psi_rate * problem.dt,
    )
    relative = heading - tangent - math.pi / 2
    half_turns = np.round(relative / math.pi)
    reduced = relative - half_turns * math.pi
    sign = np.where(reduced >= 0, 1.0, -1.0)
    turn = np.diff(tangent) + np.diff(half_turns) * math.pi
    psi0 = np.clip(np.abs(reduced), 0.0, problem.psi_max)
    return dc.replace(problem, sign=sign, turn=turn), psi0


def _wrap(angle):
    """``angle`` (rad) modulo a half turn, in [-pi/2, pi/2)."""
    return (angle + math.pi / 2) % math.pi - math.pi / 2


def _guess_heading(tangent, psi):
    """The unwrapped heading (rad) through tangent + pi/2 +- psi (modulo a
    half turn) whose steps have the least sum of squares.

    Each sample may take either sign of ``psi`` (>= 0): a 2-state Viterbi
    search over the signs, each step taken modulo a half turn. Through a
    corner the pencil then turns the short way for the widths either side
    (10 deg, not 80, for 0.95 mm on both legs of a right angle).
    """
    n = len(psi)
    centre = tangent + math.pi / 2
    heading = np.stack([centre + psi, centre - psi])  # By sign index 0: +.
    # cost[a, b]: the step from sign a at t to sign b at t + 1, squared.
    cost = _wrap(heading[None, :, 1:] - heading[:, None, :-1]) ** 2
    chosen = heading[_viterbi_signs(cost), np.arange(n)]
    steps = _wrap(np.diff(chosen))
    return chosen[0] + np.concatenate([[0.0], np.cumsum(steps)])


def _viterbi_signs(cost):
    """The sign indices (0: +, 1: -), (N + 1,), of the least total
    ``cost`` (2, 2, N): cost[a, b, t] from sign a at t to b at t + 1.

    With D = V(+) - V(-), the difference of the costs to come, a sample
    keeps both states' predecessors (+ from +, - from -) while
    cost[1, 1] - cost[0, 1] <= D <= cost[1, 0] - cost[0, 0], and D then
    grows by cost[0, 0] - cost[1, 1]: such runs are checked in numpy and
    only the samples where a predecessor switches are stepped in Python.
    """
    n = cost.shape[2] + 1
    keep, switch_high = cost[0, 0], cost[1, 0] - cost[0, 0]
    switch_low = cost[1, 1] - cost[0, 1]
    drift = keep - cost[1, 1]
    # Per step: where + comes from - and where - comes from +.
    from_minus = np.zeros(n - 1, dtype=bool)
    from_plus = np.zeros(n - 1, dtype=bool)
    d, t, width = 0.0, 0, 64
    while t < n - 1:
        stop = min(n - 1, t + width)
        ahead = d + np.concatenate([[0.0], np.cumsum(drift[t : stop - 1])])
        bad = np.flatnonzero(
            (ahead > switch_high[t:stop]) | (ahead < switch_low[t:stop])
        )
        if not bad.size:
            d = float(ahead[-1] + drift[stop - 1])
            t, width = stop, 2 * width
            continue
        t += int(bad[0])
        d = float(ahead[bad[0]])
        # One Viterbi step in full: V(+) = D, V(-) = 0.
        plus = min(d + cost[0, 0, t], float(cost[1, 0, t]))
        minus = min(d + cost[0, 1, t], float(cost[1, 1, t]))
        from_minus[t] = cost[1, 0, t] < d + cost[0, 0, t]
        from_plus[t] = d + cost[0, 1, t] < cost[1, 1, t]
        d = plus - minus
        t, width = t + 1, 64
    sign = np.zeros(n, dtype=np.intp)
    sign[-1] = 0 if d <= 0 else 1
    # Back from the end: the sign holds but where its predecessor switches.
    switches = np.flatnonzero(from_minus | from_plus)
    end = n - 1
    for t in switches[::-1]:
        sign[t + 1 : end] = sign[end]
        if (from_minus if sign[t + 1] == 0 else from_plus)[t]:
            sign[t] = 1 - sign[t + 1]
        else:
            sign[t] = sign[t + 1]
        end = t
    sign[:end] = sign[end]
    return sign


def _feasible_heading(guess, tangent, psi_max, step):
    """The heading nearest ``guess`` that keeps |psi| <= psi_max (modulo
    the ellipse's symmetries) and turns at most ``step`` per sample.

    Each sample allows the intervals tangent + pi/2 + k pi +- psi_max; the
    headings reachable from the start (forward) and able to go on to the
    end (backward) are intersected, then the path is picked greedily.
    Where the allowed set moves by at most a step per sample and keeps its
    branches, a reach that is the whole allowed set stays so: those runs
    are skipped, and along them the greedy path is the guess clipped to
    its branch and limited to a step per sample (``_slew_limited``), in
    numpy. Only near corners, where the reach is not the whole set, is it
    computed sample by sample.
    """
    n = len(guess)

    def allowed(t, near=None):
        """Sample t's intervals; with ``near`` (lo, hi), only those that
        may meet it (and one more each side), which changes no
        intersection with it but keeps each step's work constant."""
        centre = tangent[t] + math.pi / 2
        k0 = round((guess[t] - centre) / math.pi)
        first, last = k0 - 3, k0 + 3
        if near is not None:
            low = (near[0] - psi_max - centre) / math.pi
            high = (near[1] + psi_max - centre) / math.pi
            first = max(first, math.floor(low) - 1)
            last = min(last, math.ceil(high) + 1)
        return [
            (centre + k * math.pi - psi_max, centre + k * math.pi + psi_max)
            for k in range(first, last + 1)
        ]

    # Fast paths for one interval, the usual case: the same results.
    def merge(intervals):
        if len(intervals) < 2:
            return list(intervals)
        out = []
        for lo, hi in sorted(intervals):
            if out and lo <= out[-1][1]:
                out[-1] = (out[-1][0], max(out[-1][1], hi))
            else:
                out.append((lo, hi))
        return out

    def intersect(a, b):
        # Both sorted, none overlapping: one sweep finds every overlap, in
        # order, so touching pieces are joined without sorting.
        if len(a) == 1 and len(b) == 1:
            lo, hi = max(a[0][0], b[0][0]), min(a[0][1], b[0][1])
            return [(lo, hi)] if lo <= hi else []
        out = []
        i = j = 0
        while i < len(a) and j < len(b):
            lo, hi = max(a[i][0], b[j][0]), min(a[i][1], b[j][1])
            if lo <= hi:
                if out and lo <= out[-1][1]:
                    out[-1] = (out[-1][0], max(out[-1][1], hi))
                else:
                    out.append((lo, hi))
            if a[i][1] < b[j][1]:
                i += 1
            else:
                j += 1
        return out

    def dilate(a):
        if len(a) == 1:
            return [(a[0][0] - step, a[0][1] + step)]
        return merge([(lo - step, hi + step) for lo, hi in a])

    # Where the allowed set moves by at most a step and keeps its branches
    # (most samples), a full reach stays full: such runs are skipped, and
    # the greedy path along them is the guess clipped to its branch (or to
    # the merged intervals), limited to turn a step per sample.
    centre = tangent + math.pi / 2
    k0 = np.round((guess - centre) / math.pi)
    easy = np.zeros(n, dtype=bool)
    easy[1:] = (np.abs(np.diff(centre)) <= step) & (np.diff(k0) == 0)
    gap = math.pi - 2 * psi_max
    merged = gap <= 0
    if not (merged or gap > 2 * step):
        easy[:] = False  # A window may meet two branches: no shortcut.

    fulls = {}

    def full(t):
        # Cached: along a straight run every sample's set is the same.
        key = (centre[t], k0[t])
        if key not in fulls:
            fulls[key] = merge(allowed(t))
        return fulls[key]

    def is_full(r, t):
        f = full(t)
        return len(r) == len(f) and all(
            abs(x[0] - y[0]) <= 1e-12 and abs(x[1] - y[1]) <= 1e-12
            for x, y in zip(r, f, strict=True)
        )

    def get(r, t):
        return full(t) if r is None else r

    index = np.arange(n)
    hard = np.minimum.accumulate(np.where(easy, n, index)[::-1])[::-1]
    reach = [None] * n  # None: the whole allowed set.
    t = 1
    while t < n:
        if reach[t - 1] is None and easy[t]:
            t = int(hard[t])
            continue
        grown = dilate(get(reach[t - 1], t - 1))
        near = (grown[0][0], grown[-1][1])
        r = intersect(grown, allowed(t, near))
        if not r:
            return guess  # No feasible path; the solver will say so.
        reach[t] = None if is_full(r, t) else r
        t += 1
    forward_full = np.array([r is None for r in reach])
    keeps = forward_full.copy()
    keeps[:-1] &= easy[1:]
    last_bad = np.maximum.accumulate(np.where(keeps, -1, index))
    t = n - 2
    while t >= 0:
        if reach[t + 1] is None and keeps[t]:
            t = int(last_bad[t])
            continue
        r = intersect(get(reach[t], t), dilate(get(reach[t + 1], t + 1)))
        reach[t] = None if is_full(r, t) else r
        t -= 1
    # Along a run of easy samples the path is the guess clipped to the
    # branch it is on, limited to a step per sample, wherever that stays in
    # the reach: then it is also the point of the reach nearest the guess.
    # Only the samples whose reach is not full are checked, in Python.
    partial = np.flatnonzero([r is not None for r in reach])
    path = np.empty(n)
    t = 0
    while t < n:
        if t > 0 and easy[t]:
            end = int(hard[t])
            first = np.searchsorted(partial, t)
            if first < len(partial) and partial[first] < end:
                # A reach to check: short pieces, since a failed check
                # throws away the rest of the piece.
                end = min(end, max(t + 64, int(partial[first])))
            if merged:
                lo = centre[t:end] + (k0[t:end] - 3) * math.pi - psi_max
                hi = centre[t:end] + (k0[t:end] + 3) * math.pi + psi_max
            else:
                k = round((path[t - 1] - centre[t - 1]) / math.pi)
                lo = centre[t:end] + k * math.pi - psi_max
                hi = lo + 2 * psi_max
            target = np.concatenate(
                [[path[t - 1]], np.clip(guess[t:end], lo, hi)]
            )
            candidate = _slew_limited(target, step)[1:]
            held = end
            checks = partial[first:]
            for j in checks[: np.searchsorted(checks, end)]:
                value = candidate[j - t]
                if not any(a <= value <= b for a, b in reach[j]):
                    held = int(j)
                    break
            path[t:held] = candidate[: held - t]
            t = held
            if t == end:
                continue
        window = get(reach[t], t)
        if t > 0:
            window = intersect(
                window, [(path[t - 1] - step, path[t - 1] + step)]
            )
        best = None
        for lo, hi in window:
            value = min(max(guess[t], lo), hi)
            if best is None or abs(value - guess[t]) < abs(best - guess[t]):
                best = value
        path[t] = best
        t += 1
    return path


def _slew_limited(q, step):
    """p_t = clip(q_t, p_{t-1} - step, p_{t-1} + step), p_0 = q_0: ``q``
    followed at most ``step`` per sample, in one numpy pass per ramp (a
    jump out of reach and the ramp that catches it up), not per sample."""
    p = q.copy()
    n = len(q)
    jumps = np.flatnonzero(np.abs(np.diff(q)) > step) + 1
    t = 1
    while True:
        k = int(np.searchsorted(jumps, t))
        if k == len(jumps):
            return p
        t = int(jumps[k])
        while True:  # Ramps from p[t - 1] while q stays out of reach.
            direction = 1.0 if q[t] > p[t - 1] else -1.0
            end, width = t, 32
            while True:  # Windows doubling: linear work per ramp.
                stop = min(n, end + width)
                ramp = p[t - 1] + direction * step * np.arange(1, stop - t + 1)
                caught = np.flatnonzero(
                    direction * (q[end:stop] - ramp[end - t :]) <= 0
                )
                if caught.size or stop == n:
                    break
                end, width = stop, 2 * width
            j = end + int(caught[0]) if caught.size else n
            p[t:j] = ramp[: j - t]
            if j == n:
                return p
            if j == t or abs(q[j] - p[j - 1]) <= step:
                # Caught up (at once: q was within a step but for
                # round-off): p follows q to its next jump.
                t = j + 1
                break
            t = j  # Out of reach the other way: a ramp back.
