"""Plain-Python loop reference of :meth:`RiskModel.evaluate` (same maths, scalar ``math``).

Written independently of the vectorised code, element by element, for the benchmark
ratio and as a cross-check in the tests. Not for production use.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from erpf_sumo.risk.model import RiskEval, RiskSnapshot
from erpf_sumo.risk.params import RiskParams


def evaluate_loop(
    p: RiskParams,
    snap: RiskSnapshot,
    ego_xy: ArrayLike,
    obs_xy: ArrayLike,
    *,
    use_history: bool = True,
    use_ellipse: bool = True,
) -> RiskEval:
    """Same result as ``RiskModel(p, use_history=..., use_ellipse=...).evaluate(...)``."""
    ego = np.asarray(ego_xy, dtype=float).tolist()
    obs = np.asarray(obs_xy, dtype=float).tolist()
    scale = snap.scale.tolist()
    half_x = snap.half_x.tolist()
    half_y = snap.half_y.tolist()
    dbar = snap.dbar.tolist()
    ax = snap.a.tolist()
    bx = snap.b.tolist()
    n = len(ego)
    m = len(scale)
    grad = [[0.0, 0.0] for _ in range(n)]
    curv = [[[0.0, 0.0], [0.0, 0.0]] for _ in range(n)]
    per_step = [0.0] * n
    per_obs = [0.0] * m
    ds = p.d_safe
    for k in range(n):
        ex_, ey_ = ego[k]
        for i in range(m):
            dx = ex_ - obs[k][i][0]
            dy = ey_ - obs[k][i][1]
            s = scale[i]
            # the RPF's offsets: the gap between the footprints for the "clearance" metric
            gx = math.copysign(max(abs(dx) - half_x[i], 0.0), dx)
            gy = math.copysign(max(abs(dy) - half_y[i], 0.0), dy)
            d = math.sqrt((s * gx) ** 2 + gy**2)
            # RPF and its derivatives in d
            if d < ds:
                phi = 1.0 / max(d, p.epsilon) - 1.0 / ds
                if d > p.epsilon:
                    dphi = -1.0 / d**2
                    ddphi = 2.0 / d**3
                else:
                    dphi = ddphi = 0.0
            else:
                phi = dphi = ddphi = 0.0
            if use_history:
                z = min(max((dbar[i] - d) / ds, -50.0), 50.0)
                sg = 1.0 / (1.0 + math.exp(-z))
                eta = 1.0 + p.lam * sg
                deta = -p.lam * sg * (1.0 - sg) / ds
                ddeta = p.lam * sg * (1.0 - sg) * (1.0 - 2.0 * sg) / ds**2
            else:
                eta, deta, ddeta = 1.0, 0.0, 0.0
            f = p.alpha * eta * phi
            f1 = p.alpha * (deta * phi + eta * dphi)
            f2 = p.alpha * (ddeta * phi + 2.0 * deta * dphi + eta * ddphi)
            if d > 1e-12:
                ux, uy = s * s * gx / d, gy / d
            else:
                ux = uy = 0.0
            gx, gy = f1 * ux, f1 * uy
            c1 = max(f2, 0.0)
            hxx, hxy, hyy = c1 * ux * ux, c1 * ux * uy, c1 * uy * uy
            cost = f
            if use_ellipse:
                a, b = ax[i], bx[i]
                e = math.sqrt((dx / a) ** 2 + (dy / b) ** 2 + p.erf_smooth**2)
                ce = p.w_ellipse * math.exp(-p.alpha_r * (e - 1.0))
                dex, dey = dx / (a * a * e), dy / (b * b * e)
                gx += -p.alpha_r * ce * dex
                gy += -p.alpha_r * ce * dey
                ce2 = p.alpha_r**2 * ce
                hxx += ce2 * dex * dex
                hxy += ce2 * dex * dey
                hyy += ce2 * dey * dey
                cost += ce
            per_step[k] += cost
            if k == 0:
                per_obs[i] = cost
            grad[k][0] += gx
            grad[k][1] += gy
            curv[k][0][0] += hxx
            curv[k][0][1] += hxy
            curv[k][1][0] += hxy
            curv[k][1][1] += hyy
    return RiskEval(
        value=float(sum(per_step)),
        grad=np.array(grad).reshape(n, 2),
        curv=np.array(curv).reshape(n, 2, 2),
        per_step=np.array(per_step),
        per_obstacle=np.array(per_obs),
    )
