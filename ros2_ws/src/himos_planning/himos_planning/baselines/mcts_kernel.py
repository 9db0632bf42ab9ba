"""The compiled MCTS search (numba): the whole decision - tree, rollouts, sampled sensing - in
machine code, beside the numpy reference it is tested against (:mod:`.mcts_numpy`).

**Same search, same random stream.**  The kernel draws from the decision's own
``numpy.random.Generator`` (numba calls the bit generator's C functions, so the state is shared
with numpy), in the order the reference draws: per simulation the untried-action picks of the
descent, then per simulated step the rollout action (one integer, one double, nine doubles if
the pick leaves the map), then one float32 per FLS table entry, one per FLC entry and one per DLC
entry, padding included.  The belief arithmetic is the reference's float32 operations in the
reference's order, so every sampled outcome z, and hence every window update, is bit-for-bit the
reference's; only the reward sums may differ in the last bits (summation order; libm against
numpy's SIMD log), ~1e-16 relative.  With ``batch = 1`` a decision is therefore the reference's
sequential UCT decision (test: whole missions take the same actions).  With ``batch > 1`` the
tree policy is the same (``batch`` descents with virtual loss, then their simulations, then the
backups), but the simulations run one after the other, so the random stream differs from the
numpy batch, which draws across the batch per step.

**Layout.**  The tree is a pool of preallocated arrays (:func:`new_tree`), one row per node:
pose, admissible actions, per-action visits ``n`` and return sums ``w``, children, visits, and
the sensing geometry (FLS/FLC table row, window base cell, exact DLC cells).  A simulation works
on a scratch copy of the decision's belief window (exp-space, :meth:`MctsPlanner._window`); the
padded table entries of the reference (which point at the dead *sink* cell and neither reward
nor update) are skipped, their random draws consumed.
"""
from __future__ import annotations

import math

import numba as nb
import numpy as np

_TWO_PI = 2.0 * math.pi
_N_ACT = 9
_ONE = np.float32(1.0)

# tree arrays (new_tree), in this order
POSE, VALID, N, W, CHILD, VISITS, TAB, BASE, DLC, COUNT = range(10)


def new_tree(capacity: int, kd: int) -> tuple:
    """An empty node pool for ``capacity`` nodes with ``kd`` DLC cells each (see module docstring)."""
    return (np.zeros((capacity, 3)), np.zeros((capacity, _N_ACT), dtype=np.bool_),
            np.zeros((capacity, _N_ACT)), np.zeros((capacity, _N_ACT)),
            np.full((capacity, _N_ACT), -1, dtype=np.int64), np.zeros(capacity, dtype=np.int64),
            np.zeros(capacity, dtype=np.int64), np.zeros(capacity, dtype=np.int64),
            np.zeros((capacity, kd), dtype=np.int64), np.zeros(1, dtype=np.int64))


@nb.njit(cache=True, error_model="numpy")
def _sub_bin(a, sub):
    k = int(a * sub)
    return k if k < sub - 1 else sub - 1


@nb.njit(cache=True, error_model="numpy")
def _heading_bin(th, hbins):
    # the reference rounds half to even (np.rint / Python round): so does np.rint here
    return int(np.rint((th % _TWO_PI) / _TWO_PI * hbins)) % hbins


@nb.njit(cache=True, error_model="numpy")
def next_pose(x, y, th, actions, a, dt):
    """x_{t+1} = f(x_t, u_a) (himos_core.vehicle.step), in the reference's operation order."""
    c, s = math.cos(th), math.sin(th)
    u0, u1, u2 = actions[a, 0], actions[a, 1], actions[a, 2]
    return x + dt * (c * u0 - s * u1), y + dt * (s * u0 + c * u1), th + dt * u2


@nb.njit(cache=True, error_model="numpy")
def _admissible(x, y, th, actions, dt, ext, out):
    """out[a] = action a's next position stays strictly inside the map; all True if none does."""
    any_ok = False
    for a in range(_N_ACT):
        nx, ny, _ = next_pose(x, y, th, actions, a, dt)
        ok = ext[0] < nx < ext[1] and ext[2] < ny < ext[3]
        out[a] = ok
        any_ok = any_ok or ok
    if not any_ok:
        out[:] = True


@nb.njit(cache=True, error_model="numpy")
def add_node(tree, x, y, th, actions, dt, ext, geo, dlc_dr, dlc_dc, dlc_off, dlc_half):
    """Append a node at pose (x, y, th): admissible actions and exact sensing geometry (the
    reference's ``_geom_exact``: table row, base cell, SquareFootprint-exact DLC cells)."""
    k = tree[COUNT][0]
    tree[COUNT][0] = k + 1
    tree[POSE][k, 0], tree[POSE][k, 1], tree[POSE][k, 2] = x, y, th
    _admissible(x, y, th, actions, dt, ext, tree[VALID][k])
    tree[N][k, :] = 0.0
    tree[W][k, :] = 0.0
    tree[CHILD][k, :] = -1
    tree[VISITS][k] = 0
    wx0, wy0, res, wsize, sink, hbins, sub, sub_dlc = geo
    fx = (x - wx0) / res
    fy = (y - wy0) / res
    col, row = int(fx), int(fy)
    hb = _heading_bin(th, hbins)
    tree[TAB][k] = (_sub_bin(fy - row, sub) * sub + _sub_bin(fx - col, sub)) * hbins + hb
    base = row * wsize + col
    tree[BASE][k] = base
    c, s = math.cos(th), math.sin(th)
    h, eps = dlc_half, 1e-9
    cells = tree[DLC][k]
    for j in range(dlc_off.size):
        dx = wx0 + ((col + dlc_dc[j]) + 0.5) * res - x
        dy = wy0 + ((row + dlc_dr[j]) + 0.5) * res - y
        lon = c * dx + s * dy
        lat = -s * dx + c * dy
        inside = (lon >= -h - eps) and (lon < h - eps) and (lat >= -h - eps) and (lat < h - eps)
        cells[j] = base + dlc_off[j] if inside else sink
    return k


@nb.njit(cache=True, error_model="numpy")
def select(tree, node, c_uct, rng):
    """UCB1 on min-max normalised means; untried actions first, in a seeded random order
    (the reference's ``_select``)."""
    valid, n, w = tree[VALID][node], tree[N][node], tree[W][node]
    n_untried = 0
    for a in range(_N_ACT):
        if valid[a] and n[a] == 0.0:
            n_untried += 1
    if n_untried > 0:
        pick = rng.integers(0, n_untried)
        for a in range(_N_ACT):
            if valid[a] and n[a] == 0.0:
                if pick == 0:
                    return a
                pick -= 1
    lo, hi = math.inf, -math.inf
    for a in range(_N_ACT):
        if valid[a]:
            q = w[a] / max(n[a], 1.0)
            lo = min(lo, q)
            hi = max(hi, q)
    span = hi - lo
    log_n = math.log(tree[VISITS][node])
    best, best_score = -1, -math.inf
    for a in range(_N_ACT):
        if valid[a]:
            q = w[a] / max(n[a], 1.0)
            score = ((q - lo) / span if span > 0 else 0.0) + c_uct * math.sqrt(log_n / max(n[a], 1.0))
            if score > best_score:
                best, best_score = a, score
    return best


@nb.njit(cache=True, error_model="numpy")
def rollout_step(x, y, th, actions, dt, ext, p_forward, rng):
    """The rollout policy (the reference's ``_rollout`` for one simulation): surge on with
    probability ``p_forward``, else a uniform random action; one that leaves the map is replaced
    by a uniform random admissible one (any action if none is)."""
    ok = np.empty(_N_ACT, dtype=np.bool_)
    any_ok = False
    for j in range(_N_ACT):
        nx, ny, _ = next_pose(x, y, th, actions, j, dt)
        ok[j] = (nx > ext[0]) and (nx < ext[1]) and (ny > ext[2]) and (ny < ext[3])
        any_ok = any_ok or ok[j]
    a = rng.integers(0, _N_ACT)
    if rng.random() < p_forward and ok[0]:
        a = 0
    if not ok[a]:
        best, best_key = 0, -math.inf
        for j in range(_N_ACT):
            key = rng.random() + (1.0 if (ok[j] or not any_ok) else 0.0)
            if key > best_key:
                best, best_key = j, key
        a = best
    return next_pose(x, y, th, actions, a, dt)


@nb.njit(cache=True, error_model="numpy")
def log_array(x, out, n, e_buf, m_buf):
    """out[:n] = ln(x[:n]) for positive normal float64 x, to ~3e-16 relative (test): exponent and
    mantissa from the bits, then the atanh series of the mantissa in [sqrt(1/2), sqrt(2)) to
    s^21.  A loop of plain arithmetic, so the compiler vectorises it, where libm's log is one call
    per value: the binary entropies of the sector cells were 3/4 of a decision's time.  No
    ``fastmath``: it let LLVM fuse the Horner steps into FMAs where the target CPU has them, so the
    bits followed the machine (issue 34); the loop vectorises without it."""
    xi = x.view(np.int64)
    mi = m_buf.view(np.int64)
    for i in range(n):
        b = xi[i]
        e_buf[i] = np.float64((b >> 52) - 1023)
        mi[i] = (b & 0xFFFFFFFFFFFFF) | 0x3FF0000000000000
    for i in range(n):
        m = m_buf[i]
        e = e_buf[i]
        big = m > 1.4142135623730951
        m = m * 0.5 if big else m
        e = e + 1.0 if big else e
        s = (m - 1.0) / (m + 1.0)
        z = s * s
        p = 2.0 / 21.0
        p = p * z + 2.0 / 19.0
        p = p * z + 2.0 / 17.0
        p = p * z + 2.0 / 15.0
        p = p * z + 2.0 / 13.0
        p = p * z + 2.0 / 11.0
        p = p * z + 2.0 / 9.0
        p = p * z + 2.0 / 7.0
        p = p * z + 2.0 / 5.0
        p = p * z + 2.0 / 3.0
        p = p * z + 2.0
        out[i] = e * 0.6931471805599453 + s * p


@nb.njit(cache=True, error_model="numpy")
def sector_update(rng, row, base, off, length, fp, dq, hfp, dh, f1, f0, es, ec, alive, sink, kinv, on_s,
                  lo, hi, with_info, buf):
    """One FLS (``on_s``) or FLC sighting from a table row: the information gain sum_i I(x_i; z_i)
    over live cells [nats], and the sampled outcomes fused into ``es`` (FLS) or ``ec`` (FLC)
    in place (the reference's ``_sense``, one sensor).  ``buf``: scratch arrays (:func:`scratch`).

    As in the reference, all predictive probabilities are formed first, then one float32 is
    drawn per table entry, padding included, then the window is updated."""
    cells, p_buf, q_buf, u_buf, x64, l64, e_buf, m_buf = buf
    k = off.shape[1]
    for i in range(length):
        c = base + off[row, i]
        cells[i] = c if c < sink else sink
    for i in range(length):
        c = cells[i]
        e_s, e_c = es[c], ec[c]
        if on_s:
            p = _ONE / (_ONE + kinv * e_s / (_ONE + e_c))
        else:
            p = e_c / (_ONE + e_c) / (_ONE + kinv * e_s / (_ONE + e_c))
        p_buf[i] = p
        q_buf[i] = fp[row, i] + p * dq[row, i]
    gain = 0.0
    if with_info:
        # I = H(q) - H(fp) - p (H(tp) - H(fp)), H from ln q and ln(1 - q) (1 - q is exact in float64)
        for i in range(length):
            q = np.float64(q_buf[i])
            x64[i] = q
            x64[length + i] = 1.0 - q
        log_array(x64, l64, 2 * length, e_buf, m_buf)
        for i in range(length):
            q = x64[i]
            h = -(q * l64[i] + (1.0 - q) * l64[length + i])
            gain += (h - np.float64(hfp[row, i]) - np.float64(p_buf[i]) * np.float64(dh[row, i])) * alive[cells[i]]
    for i in range(k):
        u_buf[i] = rng.random(dtype=np.float32)
    for i in range(length):
        c = cells[i]
        f = f1[row, i] if u_buf[i] < q_buf[i] else f0[row, i]
        if on_s:
            es[c] = min(max(es[c] * f, lo), hi)
        else:
            ec[c] = min(max(ec[c] * f, lo), hi)
    return gain


def scratch(k: int) -> tuple:
    """Scratch arrays of :func:`sector_update` for tables of ``k`` entries per row."""
    return (np.empty(k, dtype=np.int64), np.empty(k, dtype=np.float32), np.empty(k, dtype=np.float32),
            np.empty(k, dtype=np.float32), np.empty(2 * k), np.empty(2 * k), np.empty(2 * k), np.empty(2 * k))


@nb.njit(cache=True, error_model="numpy")
def dlc_update(rng, cells, es, ec, cov, sink, kinv, es_lo, ec_lo, ec_hi):
    """DLC at one pose: Eq. (4)'s expected newly sampled targets (history mask), then the
    noise-free outcome fused (the reference's ``_sense``, DLC part)."""
    expected = 0.0
    for j in range(cells.size):
        c = cells[j]
        if c >= sink:
            rng.random(dtype=np.float32)
            continue
        e_s, e_c = es[c], ec[c]
        pc = e_c / (_ONE + e_c) / (_ONE + kinv * e_s / (_ONE + e_c))
        if not cov[c]:
            expected += np.float64(pc)
        if rng.random(dtype=np.float32) < pc:
            ec[c] = ec_hi
            es[c] = es_lo
        else:
            ec[c] = ec_lo
        cov[c] = True
    return expected


@nb.njit(cache=True, error_model="numpy")
def run_sims(tree, root, n_sims, batch, rng, actions, dt, ext, geo, depth, gamma, c_uct, p_forward,
             w_fls, w_flc, fls, flc, dlc_tab, dlc_geo, window, bounds, buf):
    """``n_sims`` simulations from ``root`` into ``tree``, ``batch`` at a time (1: sequential
    UCT).  Returns the number done (fewer only if the node pool is full)."""
    wx0, wy0, res, wsize, sink, hbins, sub, sub_dlc = geo
    dlc_dr, dlc_dc, dlc_off, dlc_half = dlc_geo
    w_es, w_ec, w_cov, alive = window
    kinv, es_lo, es_hi, ec_lo, ec_hi = bounds
    f_off, f_len, f_fp, f_dq, f_hfp, f_dh, f_f1, f_f0 = fls
    c_off, c_len, c_fp, c_dq, c_hfp, c_dh, c_f1, c_f0 = flc
    cap = tree[POSE].shape[0]
    es = np.empty_like(w_es)
    ec = np.empty_like(w_ec)
    cov = np.empty_like(w_cov)
    path_node = np.empty((batch, depth), dtype=np.int64)
    path_act = np.empty((batch, depth), dtype=np.int64)
    path_len = np.empty(batch, dtype=np.int64)
    rewards = np.empty(depth)
    returns = np.empty((batch, depth))
    roll_dlc = np.empty(dlc_tab.shape[1], dtype=np.int64)
    done = 0
    while done < n_sims:
        n_b = min(batch, n_sims - done)
        if tree[COUNT][0] + n_b > cap:
            break
        # descend: UCB1 down to a new leaf, counting the visits on the way (virtual loss)
        for b in range(n_b):
            node = root
            k = 0
            for _ in range(depth):
                a = select(tree, node, c_uct, rng)
                tree[N][node, a] += 1.0
                tree[VISITS][node] += 1
                path_node[b, k], path_act[b, k] = node, a
                k += 1
                child = tree[CHILD][node, a]
                if child < 0:
                    x, y, th = next_pose(tree[POSE][node, 0], tree[POSE][node, 1], tree[POSE][node, 2],
                                         actions, a, dt)
                    tree[CHILD][node, a] = add_node(tree, x, y, th, actions, dt, ext, geo,
                                                    dlc_dr, dlc_dc, dlc_off, dlc_half)
                    break
                node = child
            path_len[b] = k
        # simulate: the tree steps at their nodes' exact geometry, then the rollout
        for b in range(n_b):
            es[:] = w_es
            ec[:] = w_ec
            cov[:] = w_cov
            last = tree[CHILD][path_node[b, path_len[b] - 1], path_act[b, path_len[b] - 1]]
            x, y, th = tree[POSE][last, 0], tree[POSE][last, 1], tree[POSE][last, 2]
            for k in range(depth):
                if k < path_len[b]:
                    nd = tree[CHILD][path_node[b, k], path_act[b, k]]
                    row, base = tree[TAB][nd], tree[BASE][nd]
                    cells = tree[DLC][nd]
                else:
                    x, y, th = rollout_step(x, y, th, actions, dt, ext, p_forward, rng)
                    fx = (x - wx0) / res
                    fy = (y - wy0) / res
                    col, rw = int(fx), int(fy)
                    hb = _heading_bin(th, hbins)
                    ax, ay = fx - col, fy - rw
                    row = (_sub_bin(ay, sub) * sub + _sub_bin(ax, sub)) * hbins + hb
                    drow = (_sub_bin(ay, sub_dlc) * sub_dlc + _sub_bin(ax, sub_dlc)) * hbins + hb
                    base = rw * wsize + col
                    for j in range(roll_dlc.size):
                        roll_dlc[j] = min(base + dlc_tab[drow, j], sink)
                    cells = roll_dlc
                r = 0.0
                g = sector_update(rng, row, base, f_off, f_len[row], f_fp, f_dq, f_hfp, f_dh, f_f1, f_f0,
                                  es, ec, alive, sink, kinv, True, es_lo, es_hi, w_fls != 0.0, buf)
                r += w_fls * g
                g = sector_update(rng, row, base, c_off, c_len[row], c_fp, c_dq, c_hfp, c_dh, c_f1, c_f0,
                                  es, ec, alive, sink, kinv, False, ec_lo, ec_hi, w_flc != 0.0, buf)
                r += w_flc * g
                r += dlc_update(rng, cells, es, ec, cov, sink, kinv, es_lo, ec_lo, ec_hi)
                rewards[k] = r
            g = 0.0
            for k in range(depth - 1, -1, -1):
                g = rewards[k] + gamma * g
                returns[b, k] = g
        # back up the discounted return of every suffix
        for b in range(n_b):
            for k in range(path_len[b]):
                tree[W][path_node[b, k], path_act[b, k]] += returns[b, k]
        done += n_b
    return done
