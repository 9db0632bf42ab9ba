"""Differentiable sensor field proxies (HIMoS Sec. V-C) with exact first and second derivatives.

For a pose ``x = [p_x, p_y, theta]`` and a cell centre ``p_i`` the soft visibility alpha_i(x) in
[0, 1] replaces the hard FOV indicator:

* sector sensors (FLS, FLC):
  ``alpha = sigma(gamma_d (R - ||dp||)) * sigma(gamma_a (cos phi - cos beta))``,
* the DLC square footprint of side L (Eq. 10), with ``[d_lon, d_lat] = R(theta)^T dp``:
  ``alpha = sigma((L/2 - |d_lon|) / eps) * sigma((L/2 - |d_lat|) / eps)``.

The local planner multiplies alpha by the evidence magnitude eta(d) (Eq. 6) and sums over the
horizon (Eq. 7).  IPOPT needs the gradient and Hessian of that sum with respect to every pose,
so every function here returns a :class:`Jet`: value, gradient (3) and Hessian (6 unique
entries) per (pose, cell) pair, computed with the chain and product rules on numpy arrays.
This is ~20x faster than evaluating the same expressions through CasADi's SX virtual machine
(measured: 27 ms vs 1.3 ms for 16 000 pairs with derivatives), and needs no code generation.
The objective's hot path (objective.py) runs the same operations compiled, in
:mod:`.kernels`, bit for bit; the functions here are the readable form the tests compare it with.

Three smoothings: ``||dp||`` is ``sqrt(dx^2 + dy^2 + d0^2)`` with d0 = BEARING_FLOOR = 5 cm (the
bearing is undefined at the sensor origin); eta(d) is evaluated at ``sqrt(d^2 + d_floor^2)``
(Eq. 6 diverges at d = 0, where P_FP = 0; d_floor is in the parameter file); and ``|d|`` in
Eq. (10) is ``sqrt(d^2 + s^2)`` with s = eps / 4 (Eq. 10 has a kink at d = 0, where the Hessian
would jump).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

BEARING_FLOOR = 0.05  # [m], see the module docstring

# Order of the 6 unique Hessian entries of a symmetric 3x3 matrix over (p_x, p_y, theta).
HESS_INDEX = ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))


@dataclass
class Jet:
    """Per-pair value (P,), gradient (3, P) and Hessian (6, P) with respect to the pose.

    ``grad`` and ``hess`` are None for a value-only jet (IPOPT's line search needs only J), so
    the same expressions serve both without computing derivatives nobody reads.
    """

    val: np.ndarray
    grad: np.ndarray | None = None
    hess: np.ndarray | None = None

    def __mul__(self, other: "Jet") -> "Jet":
        a, b = self, other
        if a.grad is None:
            return Jet(a.val * b.val)
        g1, g2 = a.grad, b.grad
        hess = a.hess * b.val + b.hess * a.val
        for e, (i, j) in enumerate(HESS_INDEX):
            hess[e] += g1[i] * g2[j] + g1[j] * g2[i]
        return Jet(a.val * b.val, a.grad * b.val + b.grad * a.val, hess)

    def scale(self, s: float) -> "Jet":
        if self.grad is None:
            return Jet(self.val * s)
        return Jet(self.val * s, self.grad * s, self.hess * s)


def compose(f: np.ndarray, df, d2f, inner: Jet) -> Jet:
    """Chain rule for a scalar function f applied to ``inner``: given f, f', f'' at inner.val.

    ``df`` and ``d2f`` are callables, evaluated only when derivatives are wanted.
    """
    if inner.grad is None:
        return Jet(f)
    g = inner.grad
    d1, d2 = df(), d2f()
    hess = inner.hess * d1
    for e, (i, j) in enumerate(HESS_INDEX):
        hess[e] += g[i] * g[j] * d2
    return Jet(f, g * d1, hess)


def sigmoid_of(inner: Jet, gain: float, offset: float) -> Jet:
    """sigma(gain * (inner - offset)) with its derivatives."""
    s = 0.5 * (1.0 + np.tanh(0.5 * gain * (inner.val - offset)))
    ds = lambda: gain * s * (1.0 - s)  # noqa: E731
    return compose(s, ds, lambda: gain * gain * s * (1.0 - s) * (1.0 - 2.0 * s), inner)


@dataclass
class Geometry:
    """Shared relative geometry of each (pose, cell) pair: distance, forward/lateral offsets."""

    dist: Jet        # sqrt(dx^2 + dy^2 + d0^2)
    lon: Jet         # forward (longitudinal) component of dp in the body frame
    lat: Jet         # sideways (lateral) component
    cos_bearing: Jet  # lon / dist


def geometry(poses: np.ndarray, cells: np.ndarray, d0: float = BEARING_FLOOR, derivatives: bool = True,
             step: np.ndarray | None = None) -> Geometry:
    """Geometry of pairs: ``poses`` (P, 3) and ``cells`` (P, 2) row-aligned; or, with ``step``
    (P,), ``poses`` are the horizon's (H, 3) and pair p uses pose ``step[p]`` (the trigonometry
    is then done once per pose, not once per pair)."""
    if step is None:
        px, py = poses[:, 0], poses[:, 1]
        c, s = np.cos(poses[:, 2]), np.sin(poses[:, 2])
    else:
        px, py = poses[step, 0], poses[step, 1]
        c, s = np.cos(poses[:, 2])[step], np.sin(poses[:, 2])[step]
    dx = cells[:, 0] - px
    dy = cells[:, 1] - py
    d = np.sqrt(dx * dx + dy * dy + d0 * d0)
    lon_v = dx * c + dy * s
    lat_v = -dx * s + dy * c
    if not derivatives:
        dist, lon, lat = Jet(d), Jet(lon_v), Jet(lat_v)
        return Geometry(dist=dist, lon=lon, lat=lat, cos_bearing=Jet(lon_v / d))
    n = dx.size
    inv_d = 1.0 / d
    inv_d3 = inv_d * inv_d * inv_d
    # d(dx)/d(p_x) = -1, d(dy)/d(p_y) = -1, theta does not move the cell.
    g = np.zeros((3, n))
    g[0], g[1] = -dx * inv_d, -dy * inv_d
    h = np.zeros((6, n))
    h[0], h[1], h[3] = (dy * dy + d0 * d0) * inv_d3, -dx * dy * inv_d3, (dx * dx + d0 * d0) * inv_d3
    dist = Jet(d, g, h)
    g = np.empty((3, n))
    g[0], g[1], g[2] = -c, -s, lat_v
    h = np.zeros((6, n))
    h[2], h[4], h[5] = s, -c, -lon_v
    lon = Jet(lon_v, g, h)
    g = np.empty((3, n))
    g[0], g[1], g[2] = s, -c, -lon_v
    h = np.zeros((6, n))
    h[2], h[4], h[5] = c, s, -lat_v
    lat = Jet(lat_v, g, h)
    inv = compose(inv_d, lambda: -inv_d * inv_d, lambda: 2.0 * inv_d3, dist)
    return Geometry(dist=dist, lon=lon, lat=lat, cos_bearing=lon * inv)


def sector_alpha(geo: Geometry, range_m: float, half_fov: float, gamma_d: float, gamma_a: float) -> Jet:
    """Soft sector FOV: sigma(gamma_d (R - d)) * sigma(gamma_a (cos phi - cos beta))."""
    in_range = sigmoid_of(geo.dist, -gamma_d, range_m)
    in_angle = sigmoid_of(geo.cos_bearing, gamma_a, float(np.cos(half_fov)))
    return in_range * in_angle


def soft_clamp_range(dist: Jet, range_m: float, gain: float) -> Jet:
    """R - softplus(R - d): equals d well inside the range, saturates smoothly at R beyond it."""
    z = gain * (range_m - dist.val)
    sig = 0.5 * (1.0 + np.tanh(0.5 * z))
    val = range_m - np.logaddexp(0.0, z) / gain
    return compose(val, lambda: sig, lambda: -gain * sig * (1.0 - sig), dist)


def soft_floor(dist: Jet, floor: float) -> Jet:
    """sqrt(d^2 + floor^2): keeps eta(d) finite at the sensor origin."""
    r = np.sqrt(dist.val * dist.val + floor * floor)
    return compose(r, lambda: dist.val / r, lambda: floor * floor / (r * r * r), dist)


def linear_eta(dist: Jet, range_m: float, error_slope: float, gain: float, floor: float = 0.0) -> Jet:
    """Eq. (6) for the linear profiles of Tab. I, as a function of the (smoothed) distance.

    With P_FP = a d/R and P_TP = 1 - a d/R both log terms of Eq. (6) equal
    log((1 - q) / q), q = a d / R < 1/2, so eta(d) = log((1 - q) / q) = log(1 - q) - log(q).
    The profiles are defined up to R only (beyond, q would reach 1/2 and eta 0, then the log of a
    negative number); alpha is ~0 there, so d is clamped softly at R (:func:`soft_clamp_range`).
    """
    if floor > 0.0:
        dist = soft_floor(dist, floor)
    dist = soft_clamp_range(dist, range_m, gain)
    q = error_slope * dist.val / range_m
    k = error_slope / range_m
    f = np.log1p(-q) - np.log(q)
    # d/dd: -k/(1-q) - k/q ;  d2/dd2: -k^2/(1-q)^2 + k^2/q^2
    return compose(f, lambda: -k / (1.0 - q) - k / q, lambda: -(k * k) / (1.0 - q) ** 2 + (k * k) / (q * q), dist)


def _sigmoid3(x: np.ndarray, gain: float, offset: float, derivatives: bool):
    """sigma(gain (x - offset)) and (if asked) its first two derivatives in x."""
    s = 0.5 * (1.0 + np.tanh(0.5 * gain * (x - offset)))
    if not derivatives:
        return s, None, None
    d1 = gain * s * (1.0 - s)
    return s, d1, gain * d1 * (1.0 - 2.0 * s)


def _range_eta3(d: np.ndarray, range_m: float, error_slope: float, gain: float, floor: float, derivatives: bool):
    """F(d) = sigma(gamma_d (R - d)) eta(d) of :func:`sector_alpha` and :func:`linear_eta`, as
    one scalar function of the raw distance, with (if asked) F' and F'' by the chain rule
    through the floor, the soft clamp and the log of Eq. (6)."""
    r = np.sqrt(d * d + floor * floor) if floor > 0.0 else d
    z = gain * (range_m - r)
    c = range_m - np.logaddexp(0.0, z) / gain
    k = error_slope / range_m
    q = k * c
    e = np.log1p(-q) - np.log(q)
    a, a1, a2 = _sigmoid3(d, -gain, range_m, derivatives)
    if not derivatives:
        return a * e, None, None
    r1, r2 = (d / r, floor * floor / (r * r * r)) if floor > 0.0 else (1.0, 0.0)
    c1 = 0.5 * (1.0 + np.tanh(0.5 * z))
    c2 = -gain * c1 * (1.0 - c1)
    f1 = -k / (1.0 - q) - k / q
    f2 = k * k * (1.0 / (q * q) - 1.0 / ((1.0 - q) * (1.0 - q)))
    u1 = c1 * r1
    e1, e2 = f1 * u1, f2 * u1 * u1 + f1 * (c2 * r1 * r1 + c1 * r2)
    return a * e, a1 * e + a * e1, a2 * e + 2.0 * a1 * e1 + a * e2


def scout_jet(geo: Geometry, range_m: float, half_fov: float, error_slope: float, gamma_d: float,
              gamma_a: float, floor: float) -> Jet:
    """alpha(x) eta(d) of a sector sensor (Eqs. 6, 7): ``sector_alpha(geo) * linear_eta(geo.dist)``.

    The same function, written as F(d) B(cos phi) with F, B scalar functions whose derivatives
    are plain arrays, then one two-variable chain rule into the pose jet, using that d does not
    depend on theta (grad d and hess d vanish in the theta entries); a test checks equality with
    the Jet form.
    """
    derivatives = geo.dist.grad is not None
    F, F1, F2 = _range_eta3(geo.dist.val, range_m, error_slope, gamma_d, floor, derivatives)
    B, B1, B2 = _sigmoid3(geo.cos_bearing.val, gamma_a, float(np.cos(half_fov)), derivatives)
    if not derivatives:
        return Jet(F * B)
    gd, gc, hd, hc = geo.dist.grad, geo.cos_bearing.grad, geo.dist.hess, geo.cos_bearing.hess
    wdd, wdc, wcc, wd, wc = F2 * B, F1 * B1, F * B2, F1 * B, F * B1
    grad = np.empty_like(gc)
    grad[0] = gd[0] * wd + gc[0] * wc
    grad[1] = gd[1] * wd + gc[1] * wc
    grad[2] = gc[2] * wc
    hess = np.empty_like(hc)
    for e, (i, j) in enumerate(HESS_INDEX):
        h = gc[i] * gc[j] * wcc + hc[e] * wc
        if j < 2:                         # both spatial: every term
            h += gd[i] * gd[j] * wdd + (gd[i] * gc[j] + gc[i] * gd[j]) * wdc + hd[e] * wd
        elif i < 2:                       # (spatial, theta): d has no theta derivative
            h += gd[i] * gc[j] * wdc
        hess[e] = h
    return Jet(F * B, grad, hess)


def dlc_alpha(geo: Geometry, side: float, eps: float) -> Jet:
    """Eq. (10): product of sigmoids of the smoothed |d_lon| and |d_lat| against L/2."""
    half = side / 2.0
    s2 = (eps / 4.0) ** 2

    def soft_abs(j: Jet) -> Jet:
        r = np.sqrt(j.val * j.val + s2)
        return compose(r, lambda: j.val / r, lambda: s2 / (r * r * r), j)

    return sigmoid_of(soft_abs(geo.lon), -1.0 / eps, half) * sigmoid_of(soft_abs(geo.lat), -1.0 / eps, half)
