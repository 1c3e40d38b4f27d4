"""Compiled kernels of the [`hulltree`][ioda.plugins.searches.hull_tree.HullTree] search.

A node of the tree bounds its states three ways. Block by block of at most 8
coordinates: by their bounding box, and by their support function `h(s) = max_x s . x`
on every sign vector `s` of the block. Under L1, `|q - x|_1 >= s . q - s . x` for any
`s` in {-1, +1}^b, so `s . q - h(s)` bounds the distance from `q` to every state of the
node; with `s` the signs of `q` minus the box centre this is tight for a query outside
the node in every coordinate, which is where a far OOD state lies and where a box alone
is loose (a diagonal run of states fills a small part of its box). Under L2 the same
bound divided by `sqrt(b)` holds. Each block's bound is the larger of the two, and the
blocks add up. And whole: by a ball around the box centre, tighter where the blocks'
support maxima come from different states.

A query without seeds opens nodes best first (a binary heap on their bounds); a query
seeded with earlier answers (a [`HullTracker`][ioda.plugins.searches.hull_tree.HullTracker])
depth first, nearer child first. Distances are compared as computed by the leaf loop
(L1: the sum of `|x_j - q_j|` in coordinate order; L2: the sum of squares); nodes are
pruned only when their bound exceeds the k-th best by more than a rounding margin, and
ties go to the lower index of D, so the answer does not depend on the search order or
on the seeds.
"""

from __future__ import annotations

import numba as nb
import numpy as np

MAX_BLOCK = 8
# A node is pruned when its bound exceeds the k-th best distance by more than this
# fraction of the query's magnitude: far above the rounding error of a bound or a
# distance (a few ulps of that magnitude), far below any real gap.
_MARGIN = 1e-12
# Nodes the best-first queue holds; past it, a node's subtree is searched depth first.
_HEAP = 1 << 12


def blocks(width: int) -> np.ndarray:
    """Start offsets of the coordinate blocks (at most 8 wide, as even as possible), and the end."""
    count = -(-width // MAX_BLOCK)
    return np.linspace(0, width, count + 1).round().astype(np.int64)


def sign_vectors(b: int) -> np.ndarray:
    """`(2**b, b)` sign vectors: bit `j` of row `c` set means `+1` on coordinate `j`."""
    codes = np.arange(1 << b)[:, None]
    return np.where((codes >> np.arange(b)) & 1, 1.0, -1.0)


@nb.njit(cache=True, nogil=True, inline="always")
def _bound(v, q, lo, hi, H, edges, inv_sqrt, p, radius):
    """Lower bound on the distance (squared for p=2) from `q` to the states of node `v`."""
    total = 0.0
    centre = 0.0
    for k in range(edges.shape[0] - 1):
        box = 0.0
        sq = 0.0
        code = 0
        a = edges[k]
        for j in range(a, edges[k + 1]):
            lj, hj, x = lo[v, j], hi[v, j], q[j]
            gap = 0.0
            if x < lj:
                gap = lj - x
            elif x > hj:
                gap = x - hj
            box += gap if p == 1 else gap * gap
            off = x - 0.5 * (lj + hj)
            centre += abs(off) if p == 1 else off * off
            if x + x > lj + hj:
                code |= 1 << (j - a)
                sq += x
            else:
                sq -= x
        sup = sq - H[v, k, code]
        if p != 1:
            sup = sup * inv_sqrt[k] if sup > 0.0 else 0.0
            sup *= sup
        total += box if box > sup else sup
    # The ball around the box centre holding the node: tighter where the blocks' support
    # maxima come from different states (high d).
    ball = (centre if p == 1 else np.sqrt(centre)) - radius[v]
    if p != 1:
        ball = ball * ball if ball > 0.0 else 0.0
    return total if total > ball else ball


@nb.njit(cache=True, nogil=True, inline="always")
def _offer(pos, dist, ids, best_d, best_i, k):
    """Insert row `pos` at `dist` into the sorted k best, ties to the lower id; no duplicates."""
    worst = best_d[k - 1]
    if dist > worst or (dist == worst and best_i[k - 1] >= 0 and ids[pos] >= ids[best_i[k - 1]]):
        return
    for t in range(k):
        if best_i[t] == pos:
            return
    t = k - 1
    while t > 0 and (best_d[t - 1] > dist or (best_d[t - 1] == dist and best_i[t - 1] >= 0
                                              and ids[best_i[t - 1]] > ids[pos])):
        best_d[t] = best_d[t - 1]
        best_i[t] = best_i[t - 1]
        t -= 1
    best_d[t] = dist
    best_i[t] = pos


@nb.njit(cache=True, nogil=True, inline="always")
def _distance(P, i, q, p, limit):
    """Distance (squared for p=2) from `q` to row `i` of `P`; stops early past `limit`."""
    s = 0.0
    for j in range(q.shape[0]):
        diff = P[i, j] - q[j]
        s += abs(diff) if p == 1 else diff * diff
        if s > limit:
            break
    return s


@nb.njit(cache=True, nogil=True, inline="always")
def _push(heap_lb, heap_v, size, lb, v):
    """Push `(lb, v)` on the binary min-heap of `size` entries; returns the new size."""
    i = size
    while i > 0:
        parent = (i - 1) >> 1
        if heap_lb[parent] <= lb:
            break
        heap_lb[i], heap_v[i] = heap_lb[parent], heap_v[parent]
        i = parent
    heap_lb[i], heap_v[i] = lb, v
    return size + 1


@nb.njit(cache=True, nogil=True, inline="always")
def _pop(heap_lb, heap_v, size):
    """Remove the smallest entry of the heap (read it at index 0 first); returns the new size."""
    size -= 1
    lb, v = heap_lb[size], heap_v[size]
    i = 0
    while True:
        c = 2 * i + 1
        if c >= size:
            break
        if c + 1 < size and heap_lb[c + 1] < heap_lb[c]:
            c += 1
        if heap_lb[c] >= lb:
            break
        heap_lb[i], heap_v[i] = heap_lb[c], heap_v[c]
        i = c
    heap_lb[i], heap_v[i] = lb, v
    return size


@nb.njit(cache=True, nogil=True, inline="always")
def _start(q, k, seeds, P, ids, p, scale, best_d, best_i):
    """Empty the k best, offer the seeds; returns the query's pruning margin."""
    best_d[:] = np.inf
    best_i[:] = -1
    for t in range(seeds.shape[0]):
        pos = seeds[t]
        _offer(pos, _distance(P, pos, q, p, np.inf), ids, best_d, best_i, k)
    mag = scale
    for j in range(q.shape[0]):
        mag += abs(q[j])
    return _MARGIN * (mag if p == 1 else mag * mag)


@nb.njit(cache=True, nogil=True, inline="always")
def _scan_leaf(v, q, k, P, ids, starts, stops, p, best_d, best_i):
    """Offer each row of leaf `v` no farther than the k-th best."""
    for i in range(starts[v], stops[v]):
        s = _distance(P, i, q, p, best_d[k - 1])
        if s <= best_d[k - 1]:
            _offer(i, s, ids, best_d, best_i, k)


@nb.njit(cache=True, nogil=True)
def _one(q, k, seeds, P, ids, kids, starts, stops, lo, hi, H, edges, inv_sqrt, radius, p, scale,
         best_d, best_i, heap_lb, heap_v):
    """The k nearest rows of `P` to `q`, into `best_d`/`best_i` (rows of `P`).

    Best first: nodes are opened in the order of their bounds, so no node is opened
    whose bound exceeds the final k-th distance (beyond the rounding margin).
    """
    margin = _start(q, k, seeds, P, ids, p, scale, best_d, best_i)
    size = _push(heap_lb, heap_v, 0, 0.0, 0)
    while size > 0:
        lb, v = heap_lb[0], heap_v[0]
        if lb > best_d[k - 1] + margin:
            break  # every node left has a bound at least this large
        size = _pop(heap_lb, heap_v, size)
        c = kids[v]
        if c < 0:
            _scan_leaf(v, q, k, P, ids, starts, stops, p, best_d, best_i)
            continue
        limit = best_d[k - 1] + margin
        for child in (c, c + 1):
            bound = _bound(child, q, lo, hi, H, edges, inv_sqrt, p, radius)
            if bound <= limit and size < heap_lb.shape[0]:
                size = _push(heap_lb, heap_v, size, bound, child)
            elif bound <= limit:  # the heap is full: open the node now, depth first
                size = _drain(child, q, k, P, ids, kids, starts, stops, lo, hi, H, edges,
                              inv_sqrt, radius, p, margin, best_d, best_i, heap_lb, heap_v, size)


@nb.njit(cache=True, nogil=True)
def _drain(v, q, k, P, ids, kids, starts, stops, lo, hi, H, edges, inv_sqrt, radius, p, margin,
           best_d, best_i, heap_lb, heap_v, size):
    """Search the subtree of `v` depth first (when the heap is full); returns the heap size."""
    stack = np.empty(128, dtype=np.int64)
    stack[0] = v
    sp = 1
    while sp > 0:
        sp -= 1
        u = stack[sp]
        if _bound(u, q, lo, hi, H, edges, inv_sqrt, p, radius) > best_d[k - 1] + margin:
            continue
        c = kids[u]
        if c < 0:
            _scan_leaf(u, q, k, P, ids, starts, stops, p, best_d, best_i)
        else:
            stack[sp] = c + 1
            stack[sp + 1] = c
            sp += 2
    return size


@nb.njit(cache=True, nogil=True)
def _one_seeded(q, k, seeds, P, ids, kids, starts, stops, lo, hi, H, edges, inv_sqrt, radius, p, scale,
         best_d, best_i, stack, stack_lb):
    """`_one` for a query with seeds: depth first, nearer child first.

    The seeds bound the search from its first node, so the order matters little, and a
    stack is cheaper than the best-first queue (measured: p50 10 us against 16 us on
    walks at |D| = 1e6, d = 8).
    """
    margin = _start(q, k, seeds, P, ids, p, scale, best_d, best_i)
    stack[0] = 0
    stack_lb[0] = 0.0
    sp = 1
    while sp > 0:
        sp -= 1
        v = stack[sp]
        if stack_lb[sp] > best_d[k - 1] + margin:
            continue
        c = kids[v]
        if c < 0:
            _scan_leaf(v, q, k, P, ids, starts, stops, p, best_d, best_i)
            continue
        l0 = _bound(c, q, lo, hi, H, edges, inv_sqrt, p, radius)
        l1 = _bound(c + 1, q, lo, hi, H, edges, inv_sqrt, p, radius)
        near, far, lnear, lfar = c, c + 1, l0, l1
        if l1 < l0:
            near, far, lnear, lfar = c + 1, c, l1, l0
        limit = best_d[k - 1] + margin
        if lfar <= limit:
            stack[sp] = far
            stack_lb[sp] = lfar
            sp += 1
        if lnear <= limit:
            stack[sp] = near
            stack_lb[sp] = lnear
            sp += 1


@nb.njit(cache=True, nogil=True)
def query(Q, k, seeds, P, ids, kids, starts, stops, lo, hi, H, edges, inv_sqrt, radius, p, scale,
          depth):
    """k nearest neighbours of each row of `Q`: `(distances, rows of P)`, nearest first.

    `seeds` (rows of `P`, possibly empty) are offered first to every query: exact
    whatever they are, faster when they are near the answer. Without seeds a query
    searches best first (measured on cold far queries at |D| = 1e6, d = 32: p50 0.6 ms
    against 7 ms depth first); with seeds, depth first.
    """
    n = Q.shape[0]
    out_d = np.empty((n, k))
    out_i = np.empty((n, k), dtype=np.int64)
    best_d = np.empty(k)
    best_i = np.empty(k, dtype=np.int64)
    heap_lb = np.empty(_HEAP)
    heap_v = np.empty(_HEAP, dtype=np.int64)
    stack = np.empty(2 * depth + 4, dtype=np.int64)
    stack_lb = np.empty(2 * depth + 4)
    for r in range(n):
        if seeds.shape[0] > 0:
            _one_seeded(Q[r], k, seeds, P, ids, kids, starts, stops, lo, hi, H, edges, inv_sqrt,
                        radius, p, scale, best_d, best_i, stack, stack_lb)
        else:
            _one(Q[r], k, seeds, P, ids, kids, starts, stops, lo, hi, H, edges, inv_sqrt, radius, p,
                 scale, best_d, best_i, heap_lb, heap_v)
        for t in range(k):
            out_d[r, t] = best_d[t] if p == 1 else np.sqrt(best_d[t])
            out_i[r, t] = best_i[t]
    return out_d, out_i
