"""The MPC quadratic programme on OSQP, in sparse or condensed form, set up once per run.

Both forms solve the same problem: the tracking cost of :mod:`.model`, plus (optionally)
a convex quadratic model of the risk around a linearisation point,
``sum_k 1/2 p_k' Hr_k p_k + qr_k' p_k`` for the plan positions p_k = (x_k, y_k),
k = 1..N, with Hr_k PSD; subject to the dynamics, road-edge and speed bounds on s_1..s_N,
input bounds on u_0..u_{N-1}, step-to-step change bounds (u_{-1} = the previously
applied command; no change bound on u_0 when there is none) and the heading bound
|v_y,k| <= tan(psi_max) v_j for j = k and j = k + 1 (linear in the variables: four rows per
step with fixed coefficients; only their right-hand side, the current speed in the
condensed form, changes).

The OSQP object is created on the first solve. Afterwards only ``q``, ``l``, ``u`` and the
values of ``P`` change, in a sparsity pattern fixed at setup: the 2x2 risk blocks keep
explicit (possibly zero) entries. ``A`` never changes.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np
import osqp
import scipy.sparse as sp
from numpy.typing import NDArray

from erpf_sumo.control.model import NU, NX, dynamics, stacked, weights
from erpf_sumo.control.params import MPCParams

FloatArray = NDArray[np.float64]
INF = 1e30
_SOLVED = int(osqp.SolverStatus.OSQP_SOLVED)
_SIGINT = int(osqp.SolverStatus.OSQP_SIGINT)


def solved(info: Any) -> bool:
    """Whether OSQP's ``info`` says solved. A solve that a Ctrl-C stopped raises
    KeyboardInterrupt here: OSQP takes SIGINT for itself during a solve and only returns a
    status, which would otherwise look like a failed QP and be driven on from."""
    status = int(info.status_val)
    if status == _SIGINT:
        raise KeyboardInterrupt("OSQP was interrupted (Ctrl-C)")
    return status == _SOLVED


@dataclass
class QPResult:
    """One QP solve.

    Attributes
    ----------
    U : (N, 2) float
        Inputs (a [m/s^2], v_y [m/s]); NaN when the solve failed.
    ok : bool
        OSQP status was "solved".
    status : str
        OSQP status text.
    iterations : int
    """

    U: FloatArray
    ok: bool
    status: str
    iterations: int


@dataclass(frozen=True)
class QPInputs:
    """Per-solve data (everything that may change between solves).

    Attributes
    ----------
    s0 : (3,) current state; s_ref : (N+1, 3) reference; u_prev : (2,) or None
    y_lo, y_hi : float or (N,) [m] bounds on y_1..y_N
    v_hi : (N,) or None [m/s] upper bounds on v_1..v_N (None: v_max)
    risk_H : (N, 2, 2) or None, PSD blocks on (x_k, y_k), k = 1..N (gamma included)
    risk_q : (N, 2) or None, linear term on (x_k, y_k), k = 1..N (gamma included)
    u0_fix : (2,) or None, pins u_0 to this value (the CBF filter re-plans around its u_0)
    prox : float, weight mu of a proximal term mu |U - U_prox|^2 (SQP trust region)
    U_prox : (N, 2) or None, its centre
    """

    s0: FloatArray
    s_ref: FloatArray
    u_prev: FloatArray | None
    y_lo: float
    y_hi: float
    risk_H: FloatArray | None = None
    risk_q: FloatArray | None = None
    u0_fix: FloatArray | None = None
    prox: float = 0.0
    U_prox: FloatArray | None = None
    v_hi: FloatArray | None = None


def _settings(p: MPCParams) -> dict[str, object]:
    return dict(
        eps_abs=p.eps_abs,
        eps_rel=p.eps_rel,
        max_iter=p.max_iter,
        rho=p.rho,
        adaptive_rho=p.adaptive_rho,
        polishing=p.polish,
        scaling=p.scaling,
        check_termination=p.check_termination,
        warm_starting=True,
        verbose=False,
    )


def _pattern_csc(rows: NDArray[np.int64], cols: NDArray[np.int64], shape: tuple[int, int]):
    """CSC matrix with the given (unique) entries and a map entry -> position in ``.data``."""
    tags = np.arange(1, rows.size + 1, dtype=float)
    M = sp.csc_matrix((tags, (rows, cols)), shape=shape)
    M.sort_indices()
    if M.nnz != rows.size:
        raise AssertionError("duplicate entries in a sparsity pattern")
    pos = np.empty(rows.size, dtype=np.int64)
    pos[M.data.astype(np.int64) - 1] = np.arange(M.nnz)
    return M, pos


class _Base:
    n: int
    m: int

    def __init__(self, p: MPCParams) -> None:
        self.p = p
        self.solver: osqp.OSQP | None = None
        self._core = None
        self.Q, self.QN, self.R, self.Rd = weights(p)
        #: Wall time [s] spent in OSQP (setup, data update and solve) since construction;
        #: the controllers take differences of it for their per-step timing.
        self.osqp_s = 0.0

    def reset(self) -> None:
        """Drop the OSQP object (a new run sets it up again on its first solve)."""
        self.solver = None
        self._core = None

    def __getstate__(self) -> dict[str, object]:
        # OSQP objects cannot be copied or pickled: a copy sets up its own on first solve.
        state = dict(self.__dict__)
        state["solver"] = None
        state["_core"] = None
        return state

    def _solve(self, P_data, q, lo, hi) -> tuple[FloatArray, bool, str, int]:
        if (lo > hi).any():
            # OSQP refuses such data (at setup with an exception; an update would be ignored
            # and the previous problem solved): report it as the infeasibility it is.
            return np.full(self.n, np.nan), False, "primal infeasible (crossing bounds)", 0
        t0 = time.perf_counter()
        if self.solver is None:
            self.solver = osqp.OSQP()
            P = self._P_pattern.copy()
            P.data = P_data
            self.solver.setup(P, q, self._A, lo, hi, **_settings(self.p))
            # The wrapper's update()/solve() copy data for OSQP's derivative support and
            # rebuild an info namespace each call (~30 us per QP here); use the extension
            # object they wrap when this osqp version exposes it. Bounds are finite-clipped
            # (+-1e30) by us, as update() would.
            core = getattr(self.solver, "_solver", None)
            self._core = core if all(
                hasattr(core, a) for a in ("update_data_vec", "update_data_mat", "solve",
                                           "info", "solution")) else None
            self._first = True
            self._P_set = P_data.copy()
        # A new P refactorises the KKT matrix: only when its values changed (a QP without
        # a risk term has the same P on every step)
        P_set = self._P_set
        new_P = not self._first and not (P_data.shape == P_set.shape
                                         and bool((P_data == P_set).all()))
        if new_P:
            self._P_set = P_data.copy()
        if self._core is None:
            if not self._first:
                self.solver.update(q=q, l=lo, u=hi, Px=P_data if new_P else None)
            res = self.solver.solve(raise_error=False)
            info, x = res.info, res.x
        else:
            core = self._core
            if not self._first:
                core.update_data_vec(q=q, l=lo, u=hi)
                if new_P:
                    core.update_data_mat(P_x=P_data, P_i=None, A_x=None, A_i=None)
            core.solve()
            info, x = core.info, core.solution.x
        self.osqp_s += time.perf_counter() - t0
        self._first = False
        ok = solved(info)
        return np.array(x), ok, str(info.status), int(info.iter)


def _relative(d: QPInputs, bo: float) -> QPInputs:
    """The same problem with x measured from the current x0 (conditioning: OSQP's relative
    tolerances scale with the largest |value|), and the road-edge bounds tightened by ``bo``
    (so that an inexact solve still meets the true ones). Risk term: p = p' + o,
    o = (x0, 0), so q' = q + H o. The optimal U is unchanged."""
    x0 = float(d.s0[0])
    if x0 == 0.0 and bo == 0.0:
        return d
    s0, s_ref, risk_q = d.s0, d.s_ref, d.risk_q
    if x0 != 0.0:
        s0 = s0.copy()
        s0[0] = 0.0
        s_ref = s_ref.copy()
        s_ref[:, 0] -= x0
        if d.risk_H is not None:
            risk_q = d.risk_q + d.risk_H[:, :, 0] * x0
    y_lo, y_hi = d.y_lo, d.y_hi
    if bo != 0.0:
        y_lo, y_hi = y_lo + bo, y_hi - bo
    return QPInputs(s0, s_ref, d.u_prev, y_lo, y_hi, d.risk_H, risk_q, d.u0_fix, d.prox,
                    d.U_prox, d.v_hi)


class SparseQP(_Base):
    """Non-condensed QP: z = (s_0..s_N, u_0..u_{N-1}); dynamics as equality rows."""

    def __init__(self, p: MPCParams) -> None:
        super().__init__(p)
        N = p.N
        self.ns = NX * (N + 1)
        self.n = self.ns + NU * N
        self._build_P()
        self._build_A()

    # index helpers
    def _sx(self, k, i):
        return NX * k + i

    def _ui(self, k, j):
        return self.ns + NU * k + j

    def _build_P(self) -> None:
        N = self.p.N
        k = np.arange(N + 1)
        diag_states = (NX * k[:, None] + np.arange(NX)).reshape(-1)
        diag_inputs = self.ns + np.arange(NU * N)
        kk = np.arange(1, N + 1)
        xy_r = NX * kk  # x_k (upper triangle: row < col)
        xy_c = NX * kk + 1  # y_k
        kd = np.arange(1, N)
        du_r = (self.ns + NU * (kd[:, None] - 1) + np.arange(NU)).reshape(-1)  # u_{k-1}
        du_c = (self.ns + NU * kd[:, None] + np.arange(NU)).reshape(-1)  # u_k
        rows = np.concatenate([diag_states, diag_inputs, xy_r, du_r])
        cols = np.concatenate([diag_states, diag_inputs, xy_c, du_c])
        self._P_pattern, pos = _pattern_csc(rows, cols, (self.n, self.n))
        a, b = diag_states.size, diag_inputs.size
        self._pos_ds = pos[:a]
        self._pos_di = pos[a : a + b]
        self._pos_xy = pos[a + b : a + b + N]
        self._pos_du = pos[a + b + N :]
        # positions of the x_k and y_k diagonal entries, k = 1..N
        self._pos_xx = self._pos_ds[NX * kk]
        self._pos_yy = self._pos_ds[NX * kk + 1]
        # constant part of the values
        Q, QN, R, Rd = self.Q, self.QN, self.R, self.Rd
        self._ds_vals = 2.0 * np.concatenate([np.tile(Q, N), QN])
        cnt = np.full((N, NU), 2.0)
        cnt[-1] = 1.0  # u_{N-1} appears in one difference (u_{N-1} - u_{N-2})
        di = 2.0 * (np.tile(R, N) + (cnt * Rd).reshape(-1))
        self._di_vals_prev = di.copy()
        di0 = di.copy()
        di0[:NU] -= 2.0 * Rd
        self._di_vals_noprev = di0
        self._du_vals = -2.0 * np.tile(Rd, N - 1)
        self._qw = -2.0 * np.concatenate([np.tile(Q, N), QN])
        P0 = np.zeros(self._P_pattern.nnz)
        P0[self._pos_ds] = self._ds_vals
        P0[self._pos_du] = self._du_vals
        self._P0_prev = P0.copy()
        self._P0_prev[self._pos_di] = self._di_vals_prev
        self._P0_noprev = P0
        self._P0_noprev[self._pos_di] = self._di_vals_noprev

    def _build_A(self) -> None:
        p = self.p
        N = p.N
        A, B = dynamics(p.dt)
        rows: list[np.ndarray] = []
        cols: list[np.ndarray] = []
        vals: list[np.ndarray] = []
        # s_0 = s0
        rows.append(np.arange(NX))
        cols.append(np.arange(NX))
        vals.append(np.ones(NX))
        # s_{k+1} - A s_k - B u_k = 0
        r0 = NX
        k = np.arange(N)
        for i in range(NX):
            rr = r0 + NX * k + i
            rows.append(rr)
            cols.append(NX * (k + 1) + i)
            vals.append(np.ones(N))
            for j in range(NX):
                if A[i, j] != 0.0:
                    rows.append(rr)
                    cols.append(NX * k + j)
                    vals.append(np.full(N, -A[i, j]))
            for j in range(NU):
                if B[i, j] != 0.0:
                    rows.append(rr)
                    cols.append(self.ns + NU * k + j)
                    vals.append(np.full(N, -B[i, j]))
        r = NX * (N + 1)
        self._row_eq = slice(0, r)
        # identity on (y_k, v_k), k = 1..N (x is unbounded: no rows, which also keeps the
        # large x values out of OSQP's relative residuals)
        nsb = 2 * N
        kk = np.arange(1, N + 1)
        rows.append(r + np.arange(nsb))
        cols.append((NX * kk[:, None] + np.array([1, 2])).reshape(-1))
        vals.append(np.ones(nsb))
        self._row_sb = slice(r, r + nsb)
        r += nsb
        # identity on U
        nu = NU * N
        rows.append(r + np.arange(nu))
        cols.append(self.ns + np.arange(nu))
        vals.append(np.ones(nu))
        self._row_ub = slice(r, r + nu)
        r += nu
        # u_0 (change bound against u_prev) and u_k - u_{k-1}
        rows.append(r + np.arange(NU))
        cols.append(self.ns + np.arange(NU))
        vals.append(np.ones(NU))
        rd = r + NU + np.arange(NU * (N - 1))
        rows += [rd, rd]
        cols += [self.ns + NU + np.arange(NU * (N - 1)), self.ns + np.arange(NU * (N - 1))]
        vals += [np.ones(NU * (N - 1)), -np.ones(NU * (N - 1))]
        self._row_du = slice(r, r + NU * N)
        r += NU * N
        # heading bound: +-v_y,k - tan(psi_max) v_j <= 0 for j = k and j = k + 1 (fixed
        # coefficients; with the bound off they are explicit zeros and the rows are free)
        t = p.tan_psi
        tc = t if np.isfinite(t) else 0.0
        rh = r + np.arange(4 * N)
        col_vy = np.tile(self.ns + NU * k + 1, 4)
        col_v = np.concatenate([NX * k + 2, NX * k + 2, NX * (k + 1) + 2, NX * (k + 1) + 2])
        sign = np.repeat([1.0, -1.0, 1.0, -1.0], N)
        rows += [rh, rh]
        cols += [col_vy, col_v]
        vals += [sign, np.full(4 * N, -tc)]
        self._row_psi = slice(r, r + 4 * N)
        r += 4 * N
        self.m = r
        # explicit zeros stay in the pattern (the heading rows with the bound off)
        self._A, pos = _pattern_csc(np.concatenate(rows), np.concatenate(cols),
                                    (self.m, self.n))
        self._A.data[pos] = np.concatenate(vals)
        # constant bounds
        lo = np.full(self.m, -INF)
        hi = np.full(self.m, INF)
        lo[self._row_eq] = 0.0
        hi[self._row_eq] = 0.0
        sb_lo = np.tile([-INF, 0.0], N)
        sb_hi = np.tile([INF, p.v_max - p.bound_backoff], N)
        lo[self._row_sb] = sb_lo
        hi[self._row_sb] = sb_hi
        lo[self._row_ub] = np.tile([p.a_min, -p.vy_max], N)
        hi[self._row_ub] = np.tile([p.a_max, p.vy_max], N)
        dmax = np.array([p.da_max, p.dvy_max]) - p.bound_backoff
        lo[self._row_du] = np.tile(-dmax, N)
        hi[self._row_du] = np.tile(dmax, N)
        hi[self._row_psi] = 0.0 if np.isfinite(t) else INF
        self._lo0, self._hi0 = lo, hi
        # the rows of y_k and v_k, k = 1..N (alternating in _row_sb)
        self._y_rows = slice(self._row_sb.start, self._row_sb.stop, 2)
        self._v_rows = slice(self._row_sb.start + 1, self._row_sb.stop, 2)
        self._Rd2 = 2.0 * self.Rd

    def solve(self, d: QPInputs) -> QPResult:
        p = self.p
        N = p.N
        d = _relative(d, p.bound_backoff)
        P_data = (self._P0_noprev if d.u_prev is None else self._P0_prev).copy()
        q = np.zeros(self.n)
        q[: self.ns] = self._qw * d.s_ref.reshape(-1)
        if d.risk_H is not None:
            P_data[self._pos_xx] += d.risk_H[:, 0, 0]
            P_data[self._pos_yy] += d.risk_H[:, 1, 1]
            P_data[self._pos_xy] = d.risk_H[:, 0, 1]
            q[NX : self.ns : NX] += d.risk_q[:, 0]
            q[NX + 1 : self.ns : NX] += d.risk_q[:, 1]
        if d.prox > 0.0:
            P_data[self._pos_di] += 2.0 * d.prox
            q[self.ns :] -= 2.0 * d.prox * d.U_prox.reshape(-1)
        lo = self._lo0.copy()
        hi = self._hi0.copy()
        lo[:NX] = d.s0
        hi[:NX] = d.s0
        lo[self._y_rows] = d.y_lo
        hi[self._y_rows] = d.y_hi
        if d.v_hi is not None:
            np.subtract(d.v_hi, p.bound_backoff, out=hi[self._v_rows])
        r = self._row_du.start
        if d.u_prev is None:
            lo[r : r + NU] = -INF
            hi[r : r + NU] = INF
        else:
            q[self.ns : self.ns + NU] -= self._Rd2 * d.u_prev
            lo[r : r + NU] += d.u_prev
            hi[r : r + NU] += d.u_prev
        if d.u0_fix is not None:
            r = self._row_ub.start
            lo[r : r + NU] = d.u0_fix
            hi[r : r + NU] = d.u0_fix
        x, ok, status, it = self._solve(P_data, q, lo, hi)
        U = x[self.ns :].reshape(N, NU).copy() if ok else np.full((N, NU), np.nan)
        return QPResult(U, ok, status, it)


class CondensedQP(_Base):
    """The paper's condensed QP over U only: 1/2 U'HU + g'U, states eliminated."""

    def __init__(self, p: MPCParams) -> None:
        super().__init__(p)
        N = p.N
        self.n = NU * N
        calA, calB = stacked(N, p.dt)
        self.calA, self.calB = calA, calB
        qdiag = np.concatenate([np.tile(self.Q, N), self.QN])
        self._qdiag = qdiag
        D = np.eye(self.n) - np.eye(self.n, k=-NU)
        rd = np.tile(self.Rd, N)
        self._H_core = 2.0 * (calB.T @ (qdiag[:, None] * calB) + np.diag(np.tile(self.R, N)))
        self._H_core += 2.0 * D.T @ (rd[:, None] * D)
        self._H_d0 = np.zeros(self.n)  # diag correction when u_prev is None
        self._H_d0[:NU] = -2.0 * self.Rd
        # position rows of k = 1..N
        pos_rows = (NX * np.arange(1, N + 1)[:, None] + np.arange(2)).reshape(-1)
        self.Bp = calB[pos_rows]  # (2N, 2N)
        self.Ap = calA[pos_rows]  # (2N, 3)
        iu, ju = np.triu_indices(self.n)
        self._triu = (iu, ju)
        self._P_pattern, pos = _pattern_csc(iu, ju, (self.n, self.n))
        self._P_pos = pos
        # constraints: U box, change rows, y_k, v_k rows (k = 1..N)
        y_rows = NX * np.arange(1, N + 1) + 1
        v_rows = NX * np.arange(1, N + 1) + 2
        self.By, self.Ay = calB[y_rows], calA[y_rows]
        self.Bv, self.Av = calB[v_rows], calA[v_rows]
        Dfull = np.eye(self.n) - np.eye(self.n, k=-NU)
        # heading bound: +-v_y,k - tan(psi_max) v_j <= tan(psi_max) v0 - ..., j = k, k + 1,
        # with v_j = v0 + (Bv_j U): rows Evy -+ ... over U (v_0 has no U term)
        t = p.tan_psi
        self._tan = t if np.isfinite(t) else 0.0
        Evy = np.zeros((N, self.n))
        Evy[np.arange(N), NU * np.arange(N) + 1] = 1.0
        Vk = np.vstack([np.zeros((1, self.n)), self.Bv[:-1]])  # v_k - v0, k = 0..N-1
        Vk1 = self.Bv  # v_{k+1} - v0
        tc = self._tan
        Apsi = np.vstack([Evy - tc * Vk, -Evy - tc * Vk, Evy - tc * Vk1, -Evy - tc * Vk1])
        self._psi_on = bool(np.isfinite(t))
        Acon = np.vstack([np.eye(self.n), Dfull, self.By, self.Bv, Apsi])
        # keep the structural pattern (Acon's exact zeros in By/Bv stay zero forever)
        self._A = sp.csc_matrix(Acon)
        self.m = Acon.shape[0]

    def solve(self, d: QPInputs) -> QPResult:
        p = self.p
        N = p.N
        d = _relative(d, p.bound_backoff)
        e0 = self.calA @ d.s0 - d.s_ref.reshape(-1)
        H = self._H_core.copy()
        g = 2.0 * self.calB.T @ (self._qdiag * e0)
        if d.u_prev is None:
            H[np.arange(NU), np.arange(NU)] += self._H_d0[:NU]
        else:
            g[:NU] -= 2.0 * self.Rd * d.u_prev
        if d.risk_H is not None:
            Bp3 = self.Bp.reshape(N, 2, self.n)
            CB = np.matmul(d.risk_H, Bp3).reshape(2 * N, self.n)
            H += self.Bp.T @ CB
            pos0 = (self.Ap @ d.s0).reshape(N, 2)
            lin = np.matmul(d.risk_H, pos0[:, :, None])[:, :, 0] + d.risk_q
            g += self.Bp.T @ lin.reshape(-1)
        if d.prox > 0.0:
            H[np.arange(self.n), np.arange(self.n)] += 2.0 * d.prox
            g -= 2.0 * d.prox * d.U_prox.reshape(-1)
        P_data = np.empty(self._P_pattern.nnz)
        P_data[self._P_pos] = H[self._triu]
        dmax = np.tile([p.da_max, p.dvy_max], N) - p.bound_backoff
        lo_d, hi_d = -dmax.copy(), dmax.copy()
        if d.u_prev is None:
            lo_d[:NU], hi_d[:NU] = -INF, INF
        else:
            lo_d[:NU] += d.u_prev
            hi_d[:NU] += d.u_prev
        y0 = self.Ay @ d.s0
        v0 = self.Av @ d.s0
        psi_hi = np.full(4 * N, self._tan * float(d.s0[2]) if self._psi_on else INF)
        lo = np.concatenate(
            [np.tile([p.a_min, -p.vy_max], N), lo_d, d.y_lo - y0, -v0, np.full(4 * N, -INF)]
        )
        hi = np.concatenate(
            [np.tile([p.a_max, p.vy_max], N), hi_d, d.y_hi - y0,
             (p.v_max if d.v_hi is None else d.v_hi) - p.bound_backoff - v0, psi_hi]
        )
        if d.u0_fix is not None:
            lo[:NU] = d.u0_fix
            hi[:NU] = d.u0_fix
        x, ok, status, it = self._solve(P_data, g, lo, hi)
        U = x.reshape(N, NU).copy() if ok else np.full((N, NU), np.nan)
        return QPResult(U, ok, status, it)


def make_qp(p: MPCParams) -> SparseQP | CondensedQP:
    """The QP of ``p.formulation``."""
    return SparseQP(p) if p.formulation == "sparse" else CondensedQP(p)
