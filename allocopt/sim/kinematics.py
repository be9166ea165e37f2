"""Pursuit kinematics as pure array functions (``spec/model.md`` section 7).

Every function works on all agents at once; none loops over agents or pairs. The only
Python loop is over cache-sized blocks of evaders in the large-problem path of
:func:`repulsion_all`, which keeps the temporaries at ``(h, block m)`` instead of
``(k, h, m, 2)``.

Geometry used throughout: for an agent at ``x`` stepping ``s`` along the unit heading
``u_q``, its squared distance to a point ``y`` after the step is
``|x + s u_q - y|^2 = |x - y|^2 + 2 s (x - y) . u_q + s^2``; so one matrix product of the
offsets with the ``(2, h)`` heading matrix scores every heading of every agent, and the
expansion is exact where it matters (it works on the offset ``x - y``, not on absolute
coordinates, so nearby robots lose no precision).
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "BLOCK_ELEMENTS",
    "FUSED_LIMIT",
    "MIN_DISTANCE",
    "TIE_RTOL",
    "attraction_headings",
    "capture_mask",
    "choose_min",
    "headings",
    "repulsion_all",
    "repulsion_team",
]

#: Distances below this count as this (no division by zero, eqs. 15-16).
MIN_DISTANCE = 1e-9
#: Relative tolerance under which two heading scores are a tie (lowest heading index wins).
TIE_RTOL = 1e-12

_MIN_D2 = MIN_DISTANCE * MIN_DISTANCE


def headings(n_headings: int) -> np.ndarray:
    """The ``n_headings`` unit directions at angles ``2 pi q / n_headings``, shape (h, 2).

    Examples
    --------
    >>> headings(4).round(12).tolist()
    [[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [-0.0, -1.0]]
    """
    ang = 2.0 * np.pi * np.arange(int(n_headings)) / int(n_headings)
    return np.stack([np.cos(ang), np.sin(ang)], axis=1)


def choose_min(score: np.ndarray) -> np.ndarray:
    """Index of the smallest score per row; near-ties (``TIE_RTOL``) go to the lowest index.

    Floating-point noise must not decide between two headings that are equally good
    by symmetry, so a score within ``TIE_RTOL`` (relative) of the row minimum counts as
    the minimum.

    Examples
    --------
    >>> choose_min(np.array([[2.0, 1.0, 1.0 + 1e-15], [3.0, 3.0, 4.0]])).tolist()
    [1, 0]
    """
    best = score.min(axis=1, keepdims=True)
    return np.argmax(score <= best + TIE_RTOL * np.abs(best), axis=1)


def attraction_headings(offset: np.ndarray, step: np.ndarray, dirs: np.ndarray,
                        offset_dirs: np.ndarray | None = None) -> np.ndarray:
    """Headings of pursuers maximising the attraction ``gamma / d`` to their evader (eq. 15).

    Parameters
    ----------
    offset : (a, 2) array
        ``pursuer - evader`` for each assigned pursuer (its own evader only).
    step : (a,) array
        Step length ``speed * dt`` of each pursuer.
    dirs : (h, 2) array
        Unit headings (:func:`headings`).
    offset_dirs : (a, h) array, optional
        ``offset @ dirs.T`` if already computed.

    Returns
    -------
    (a,) int array
        Heading index per pursuer. Maximising ``gamma / max(d, 1e-9)`` is minimising
        ``max(d, 1e-9)``, so the force scale plays no part here.

    Examples
    --------
    >>> attraction_headings(np.array([[-5.0, 0.0], [0.0, 3.0]]), np.array([1.0, 1.0]),
    ...                     headings(8)).tolist()
    [0, 6]
    """
    od = offset @ dirs.T if offset_dirs is None else offset_dirs
    rr = np.einsum("ij,ij->i", offset, offset)
    d2 = rr[:, None] + 2.0 * step[:, None] * od + (step * step)[:, None]
    np.maximum(d2, _MIN_D2, out=d2)
    return choose_min(d2)


def repulsion_team(offset_dirs: np.ndarray, rr: np.ndarray, target: np.ndarray,
                   evader_step: float, k: int, force_scale: float = 1.0) -> np.ndarray:
    """Repulsion ``gamma sum_i 1 / max(d_i, 1e-9)`` of every heading of every evader from
    the pursuers of its own team (eq. 16), shape (k, h).

    Each pursuer belongs to at most one team, so this costs ``O(a h)`` for ``a`` assigned
    pursuers: their distances to their evader's candidate positions are summed per evader
    with one ``bincount``.

    Parameters
    ----------
    offset_dirs : (a, h) array
        ``(pursuer - evader) @ dirs.T`` per assigned pursuer.
    rr : (a,) array
        Squared pursuer-evader distance.
    target : (a,) int array
        Evader of each assigned pursuer.
    evader_step : float
        ``v_e * dt``.
    k : int
        Number of evaders (rows of the result; evaders without a team get zeros).
    force_scale : float

    Examples
    --------
    >>> dirs = headings(4)
    >>> off = np.array([[1.0, 0.0]])            # pursuer one unit east of evader 0
    >>> f = repulsion_team(off @ dirs.T, np.array([1.0]), np.array([0]), 1.0, 1)
    >>> int(f.argmin())                          # fleeing west is best
    2
    """
    h = offset_dirs.shape[1]
    # candidate evader position e + s u minus pursuer p: -(offset) + s u
    d2 = rr[:, None] - 2.0 * evader_step * offset_dirs + evader_step * evader_step
    np.maximum(d2, _MIN_D2, out=d2)
    inv = 1.0 / np.sqrt(d2)
    idx = (target[:, None] * h + np.arange(h)[None, :]).ravel()
    out = np.bincount(idx, weights=inv.ravel(), minlength=k * h).reshape(k, h)
    if force_scale != 1.0:
        out *= force_scale
    return out


#: Up to this many (evader, pursuer, heading) triples, :func:`repulsion_all` scores every
#: heading in one fused (k, m, h) computation (few numpy calls: small teams are bound by
#: call overhead); above it, it loops over headings and evader blocks with in-place
#: (h, block m) buffers that stay in cache (large teams are bound by memory traffic).
FUSED_LIMIT = 1 << 12
#: Work-buffer size (elements, ``block * m * h``) of one evader block in the blocked path.
BLOCK_ELEMENTS = 1 << 15


def repulsion_all(evader_pos: np.ndarray, pursuer_pos: np.ndarray, evader_step: float,
                  dirs: np.ndarray, force_scale: float = 1.0) -> np.ndarray:
    """Repulsion of every heading of every evader from *all* pursuers (eq. 16), (k, h).

    Used for evaders without a team and for the option ``repulsion: all``. Computes
    ``d^2 = |e - p|^2 + 2 s (e - p) . u_q + s^2`` for every (evader, pursuer, heading):
    in one fused ``(k, m, h)`` array for small problems, otherwise on cache-sized blocks
    of evaders, every heading of a block by one matrix product of the ``(h, 3)``
    coefficients ``[2 s u_x, 2 s u_y, 1]`` with the ``(3, block m)`` rows
    ``[dx, dy, |e - p|^2 + s^2]``, then in place (never a ``(k, h, m, 2)`` temporary).

    Examples
    --------
    >>> e = np.array([[0.0, 0.0]])
    >>> p = np.array([[-5.0, 0.0], [5.0, 0.0]])  # evader between two pursuers
    >>> f = repulsion_all(e, p, 1.0, headings(4))
    >>> int(choose_min(f)[0])                     # north and south tie: lowest index
    1
    """
    k, m, h = evader_pos.shape[0], pursuer_pos.shape[0], dirs.shape[0]
    if k == 0 or m == 0:
        return np.zeros((k, h))
    s2 = evader_step * evader_step
    two_s = 2.0 * evader_step
    if k * m * h <= FUSED_LIMIT:
        off = evader_pos[:, None, :] - pursuer_pos[None, :, :]          # (k, m, 2)
        d2 = off @ (two_s * dirs.T)                                      # (k, m, h)
        d2 += (np.einsum("kmi,kmi->km", off, off) + s2)[:, :, None]
        np.maximum(d2, _MIN_D2, out=d2)
        np.sqrt(d2, out=d2)
        np.divide(1.0, d2, out=d2)
        res = d2.sum(axis=1)
    else:
        # per block of evaders: rows [dx, dy, |e-p|^2 + s^2] (3, b*m), all headings at
        # once by one matrix product with [2 s u_x, 2 s u_y, 1] (h, 3), then in place
        coef = np.empty((h, 3))
        coef[:, :2] = two_s * dirs
        coef[:, 2] = 1.0
        res = np.empty((k, h))
        b = max(1, BLOCK_ELEMENTS // (m * h))
        M = np.empty((3, b * m))
        G = np.empty((h, b * m))
        ones = np.ones(m)
        px, py = pursuer_pos[:, 0], pursuer_pos[:, 1]
        for lo in range(0, k, b):
            hi = min(k, lo + b)
            w = (hi - lo) * m
            X = M[0, :w].reshape(hi - lo, m)
            Y = M[1, :w].reshape(hi - lo, m)
            B = M[2, :w].reshape(hi - lo, m)
            np.subtract(evader_pos[lo:hi, 0:1], px, out=X)
            np.subtract(evader_pos[lo:hi, 1:2], py, out=Y)
            np.multiply(X, X, out=B)
            B += Y * Y
            B += s2
            g = G[:, :w]
            np.matmul(coef, M[:, :w], out=g)
            np.maximum(g, _MIN_D2, out=g)
            np.sqrt(g, out=g)
            np.divide(1.0, g, out=g)
            res[lo:hi] = (g.reshape(h, hi - lo, m) @ ones).T
    if force_scale != 1.0:
        res *= force_scale
    return res


def capture_mask(pursuer_pos: np.ndarray, evader_pos: np.ndarray, assignment: np.ndarray,
                 captured: np.ndarray, capture_radius: float, rule: str = "any",
                 pursuer_cap: np.ndarray | None = None,
                 evader_cap: np.ndarray | None = None) -> np.ndarray:
    """Evaders captured now (eq. 17): a team member within ``capture_radius``.

    With ``rule="team_capacity"`` the capacities of the team members within the radius at
    this instant must together reach the evader's capacity. Already captured evaders are
    not reported again.

    Returns
    -------
    (k,) bool array
        Newly captured evaders.

    Examples
    --------
    >>> P = np.array([[0.0, 0.0], [9.0, 0.0]]); E = np.array([[0.5, 0.0], [0.0, 9.0]])
    >>> capture_mask(P, E, np.array([0, 1]), np.zeros(2, bool), 1.0).tolist()
    [True, False]
    """
    k = evader_pos.shape[0]
    ai = np.flatnonzero(assignment >= 0)
    if ai.size == 0:
        return np.zeros(k, dtype=bool)
    tj = assignment[ai]
    off = pursuer_pos[ai] - evader_pos[tj]
    near = np.einsum("ij,ij->i", off, off) <= capture_radius * capture_radius
    if rule == "team_capacity":
        reach = np.bincount(tj[near], weights=pursuer_cap[ai][near], minlength=k)
        hit = reach >= evader_cap - 1e-9
    else:
        hit = np.bincount(tj[near], minlength=k) > 0
    return hit & ~captured
