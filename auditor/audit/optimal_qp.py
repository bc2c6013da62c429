"""The optimal cueing's algebra: the horizon's motion, the perceived error on the knots, one window's QP.

Plain functions of arrays, no platform and no flight (:mod:`auditor.audit.optimal` feeds them).

- **The motion** of each of P's six degrees of freedom (x, y, z in m, roll, pitch, yaw in rad, offsets
  from home) is a uniform cubic B-spline on knot steps of ``dt``: at knot k, from its control points
  ``c_{k-1}, c_k, c_{k+1}``::

      q_k   = (c_{k-1} + 4 c_k + c_{k+1}) / 6
      qd_k  = (c_{k+1} - c_{k-1}) / (2 dt)
      qdd_k = (c_{k-1} - 2 c_k + c_{k+1}) / dt^2

  so pose, velocity and acceleration at every knot are linear in the control points, three of them each
  (:func:`knot_maps`: sparse, well scaled rows), the jerk is constant per step, and between knots the
  motion is the spline itself (:func:`spline_at`): the demand's derivatives are the pose's own, not
  differences. Rest is three equal control points.
- **The perceived error** on the knots: each channel's vestibular model discretised at the knot rate
  (bilinear, as :mod:`perception.models` does at the filter rate). Its output is the response to the
  state carried from the knots already kept plus the impulse response (:func:`markov`) times the inputs
  the window chooses, so it is linear in the jerks where the platform's channels are.
- **One window's QP** (:class:`WindowQP`): minimise ``1/2 z'Pz + q'z`` subject to ``l <= Az <= u``
  with daqp or osqp, each warm-started from the caller's guess (the last window's solution, shifted).
"""

from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray
from scipy.linalg import lapack  # loaded with this module: optimal_cue's one-thread limit must find its BLAS

from auditor.core import filter_design
from auditor.core.sosfilter import sosfilt

__all__ = [
    "KNOT_STATE",
    "SOLVERS",
    "MID_STATE",
    "mid_maps",
    "WindowQP",
    "knot_maps",
    "markov",
    "solver_version",
    "spline_at",
    "steady_state",
    "toeplitz_lower",
]


#: A uniform cubic B-spline's state at a knot from its three control points ``c_{k-1}, c_k, c_{k+1}``:
#: pose, velocity (times dt) and acceleration (times dt^2).
KNOT_STATE = np.array([[1.0, 4.0, 1.0], [-0.5, 0.0, 0.5], [1.0, -2.0, 1.0]]) / np.array([[6.0], [1.0], [1.0]])


def knot_maps(dt: float, n: int) -> NDArray:
    """The state at knots ``1..n`` of one degree of freedom as a matrix on the local control points.

    Returns
    -------
    W : ndarray, shape (3, n, n + 3)
        ``state_k[o] = W[o, k - 1] @ c`` with ``c`` the control points ``c_{-1} .. c_{n+1}`` (the first
        three fixed by the state at knot 0, the others the window's variables); o = pose, velocity,
        acceleration. Each row has three non-zeros: the spline is local.
    """
    W = np.zeros((3, n, n + 3))
    scale = np.array([1.0, 1.0 / dt, 1.0 / dt**2])[:, None]
    for k in range(1, n + 1):  # n knots (tens): the window's own matrix, once per flight
        W[:, k - 1, k : k + 3] = KNOT_STATE * scale
    return W


#: The same at the middle of a knot step, from its four control points ``c_{k-1} .. c_{k+2}``.
MID_STATE = np.array([[1.0, 23.0, 23.0, 1.0], [-6.0, -30.0, 30.0, 6.0], [24.0, -24.0, -24.0, 24.0]]) / 48.0

#: The QP solvers (:class:`WindowQP`).
SOLVERS = ("daqp", "osqp")
#: daqp's exits that are a solution: optimal, and optimal with soft constraints.
DAQP_SOLVED = (1, 2)
#: daqp's iteration limit per solve (its default is 1000): a window's QP takes tens to hundreds.
DAQP_ITERATIONS = 5000
#: What daqp's other exits mean (its ``EXIT_*`` codes).
DAQP_EXITS = {
    -1: "infeasible",
    -2: "cycling",
    -3: "unbounded",
    -4: "iteration limit",
    -5: "the Hessian is not positive definite",
    -6: "the initial active set is overdetermined",
}
#: daqp's exit when the rows leave no solution, and its status: the caller's elastic mode answers it.
DAQP_INFEASIBLE_EXIT = -1
DAQP_INFEASIBLE = f"daqp: {DAQP_EXITS[DAQP_INFEASIBLE_EXIT]}"

#: The cost's weight in an elastic solve's first stage (the least crossing of the elastic rows): small, so
#: the crossing decides, not zero, so the first stage's solution is unique.
ELASTIC_REGULARISATION = 1e-6
#: How much further than the first stage reached an elastic row may go in the second (utilisation): room
#: for the cost to move in, so the second stage is not a feasible set of one point, which ADMM crawls to.
ELASTIC_ROOM = 1e-3


def mid_maps(dt: float, n: int) -> NDArray:
    """The state at the middle of knot steps ``1..n`` (between knots k - 1 and k) on the local control
    points ``c_{-1} .. c_{n+1}``, as :func:`knot_maps`: (3, n, n + 3), four non-zeros a row."""
    W = np.zeros((3, n, n + 3))
    scale = np.array([1.0, 1.0 / dt, 1.0 / dt**2])[:, None]
    for k in range(1, n + 1):  # n knots: once per flight
        W[:, k - 1, k - 1 : k + 3] = MID_STATE * scale
    return W


def spline_at(c: NDArray, dt: float, s: NDArray, k: NDArray) -> tuple[NDArray, NDArray, NDArray]:
    """Pose, velocity and acceleration of a uniform cubic B-spline at fractions ``s`` of knot step ``k``.

    Parameters
    ----------
    c : ndarray, shape (K + 3, d)
        Control points ``c_{-1} .. c_{K+1}`` (row ``i`` is ``c_{i-1}``).
    dt : float
        Knot step, s.
    s : ndarray, shape (m,)
        Fraction of the step, ``[0, 1]``.
    k : ndarray of int, shape (m,)
        Each time's knot step, ``0..K-1``: the segment from knot k to k + 1, on ``c_{k-1} .. c_{k+2}``.

    Returns
    -------
    q, qd, qdd : ndarray, shape (m, d)
        In the units of ``c``, per s and per s^2: the spline's own derivatives, not differences.
    """
    s1 = s[:, None]
    b = [(1 - s1) ** 3 / 6, (3 * s1**3 - 6 * s1**2 + 4) / 6, (-3 * s1**3 + 3 * s1**2 + 3 * s1 + 1) / 6, s1**3 / 6]
    db = [-((1 - s1) ** 2) / 2, (3 * s1**2 - 4 * s1) / 2, (-3 * s1**2 + 2 * s1 + 1) / 2, s1**2 / 2]
    ddb = [1 - s1, 3 * s1 - 2, 1 - 3 * s1, s1]
    pts = [c[k + i] for i in range(4)]
    q = sum(bi * p for bi, p in zip(b, pts))
    qd = sum(bi * p for bi, p in zip(db, pts)) / dt
    qdd = sum(bi * p for bi, p in zip(ddb, pts)) / dt**2
    return q, qd, qdd


def markov(sos: NDArray, n: int) -> NDArray:
    """The impulse response ``h_0..h_{n-1}`` of a discrete filter in second-order sections."""
    impulse = np.zeros((n, 1))
    impulse[0] = 1.0
    return sosfilt(sos, impulse, np.zeros((sos.shape[0], 2, 1)))[:, 0]


def steady_state(sos: NDArray, value: float) -> NDArray:
    """The sections' state, (sections, 2), after ``value`` held for ever."""
    return filter_design.sosfilt_zi(sos) * value


def toeplitz_lower(h: NDArray) -> NDArray:
    """``T[k, j] = h[k - j]`` for ``j <= k``, else 0: a causal filter's response as a matrix."""
    n = h.shape[0]
    d = np.arange(n)[:, None] - np.arange(n)[None, :]
    return np.where(d >= 0, h[np.clip(d, 0, n - 1)], 0.0)


def factor(P: NDArray) -> tuple[NDArray, NDArray]:
    """``R`` and ``R^-1`` with ``P = R'R``, ``R`` upper triangular: LAPACK's Cholesky and triangular
    inverse (``dpotrf``, ``dtrtri``; ``P`` symmetric positive definite, its upper triangle read). A
    general solve for the inverse, as first written, was a third of a window's set-up.

    Raises
    ------
    numpy.linalg.LinAlgError
        If ``P`` is not positive definite.
    """
    R, info = lapack.dpotrf(P, lower=0, clean=1)
    if info == 0:
        Ri, info = lapack.dtrtri(R, lower=0)
    if info != 0:
        raise np.linalg.LinAlgError(f"a window's Hessian is not positive definite (LAPACK info {info})")
    return R, Ri


def whitened(
    q: NDArray, A: NDArray, warm: NDArray | None, factors: tuple[NDArray, NDArray]
) -> tuple[NDArray, NDArray, NDArray | None]:
    """The problem ``min 1/2 z'Pz + q'z, lo <= Az <= hi`` in ``w = R z``, with ``factors = (R, R^-1)``
    of ``P = R'R`` (:func:`factor`): ``min 1/2 w'w + q2'w, lo <= A2 w <= hi``, the same objective.
    Returns ``q2 = R^-T q``, ``A2 = A R^-1`` and the guess in ``w`` (None stays None); ``z = R^-1 w``."""
    R, Ri = factors
    return Ri.T @ q, A @ Ri, None if warm is None else R @ warm


@dataclass
class Solved:
    """One window's solution: the control points ``z`` (6 n, degree-of-freedom major), osqp's status text, its
    objective (``1/2 z'Pz + q'z``, without the constant) and its iterations."""

    z: NDArray
    status: str
    objective: float
    iterations: int


class WindowQP:
    """The QP of one window, solved with daqp or osqp.

    **daqp** (the default; a dual active-set method for the dense QPs of model-predictive control, its
    authors' ``daqp`` package) solves the problem's active set exactly: on the sample's windows it reaches
    osqp's objective (to osqp's tolerance) in a thirtieth of the time. It is handed the problem in ``w = R
    z`` (below): an identity Hessian, which daqp takes as diagonal, so its set-up skips its own Cholesky
    and the O(m n^2) product ``A R^-1`` in plain C loops, done here in LAPACK and BLAS instead, the
    factor once for the solves of a window that share ``P`` (that
    set-up was 38 % of daqp's time on the aggressive flight's windows and 54 % on its elastic stages). It
    starts from the working set of the rows the caller's guess nearly meets with equality
    (``primal_start``), and again from an empty one if that set is overdetermined or the solve from it
    stops short.

    **osqp** (ADMM) is slowed by this problem's conditioning: the cost's Hessian is badly conditioned in
    the control points (the specific force is their second difference over ``dt^2``, weighted by one
    over a threshold squared: condition numbers of 1e7). So the problem is solved in ``w = R z`` with
    ``P = R'R`` (Cholesky, :func:`whitened`): the Hessian is the identity, the constraint matrix ``A
    R^-1`` is dense but well scaled; ``z = R^-1 w``, and the objective is the same. Even so it takes thousands of
    iterations a window. Each osqp solve starts from the caller's guess (the last window's solution,
    shifted).

    The rows passed are the ones that may bind (the caller screens the others and checks them after), so
    the dense problem stays small.

    Parameters
    ----------
    n_vars : int
    tolerance : float
        daqp's primal tolerance (how far a row may be crossed, in the row's units), or osqp's
        ``eps_abs`` and ``eps_rel`` (on the transformed problem).
    solver : {"daqp", "osqp"}
    """

    def __init__(self, n_vars: int, tolerance: float, solver: str = "daqp"):
        if solver not in SOLVERS:
            raise ValueError(f"expected a solver among {', '.join(SOLVERS)}, got {solver!r}")
        self.n = n_vars
        self.tolerance = tolerance
        self.solver = solver
        #: daqp solves that stopped short and were solved with osqp instead
        self.fallbacks = 0
        self._factored: tuple[NDArray, NDArray, NDArray] | None = None  # the last P and its factor()
        self._osqp: Any = None  # loaded when first used (:meth:`_osqp_module`): osqp's solves, daqp's fallbacks
        if solver == "daqp":
            import daqp  # the QP solvers are loaded only by the optimal cueing

            self._daqp_module: Any = daqp

    def solve(
        self,
        P: NDArray,
        q: NDArray,
        A: NDArray,
        lo: NDArray,
        hi: NDArray,
        warm: NDArray | None,
        elastic: int | None = None,
    ) -> Solved:
        """Minimise ``1/2 z'Pz + q'z`` with ``lo <= Az <= hi`` (``P`` symmetric positive definite, dense;
        ``A`` dense). Returns the solution whatever the solver's status: the caller judges it. With
        daqp, a solve that stops short (its iteration limit, cycling) is solved with osqp instead.

        ``elastic = m``: the first ``m`` rows may be crossed, as little as they can be (elastic mode, in
        two solves): first the least crossing, ``sum(s**2)`` over one slack a row (a strongly convex QP,
        which both solvers solve well, where the L1 sum is an LP osqp struggles with), the cost all but
        absent; then the cost, with those rows widened to what the first solve reached. A problem whose
        rows leave no solution (a fixed start they cannot reach) still has one, as close to them as it
        gets, whatever the size of the cost: a penalty weight, however large, loses to a violent enough
        flight's perceived error.
        """
        factors = self._factor(P)
        q2, A2, w0 = whitened(q, A, warm, factors)  # both solvers take it in w = R z (the class's doc)
        if self.solver == "daqp":
            w, status, iterations = self._daqp(q2, A2, lo, hi, w0, elastic)
            if status not in ("solved", DAQP_INFEASIBLE):
                # daqp stopped short (its iteration limit, cycling: an elastic stage's nearly singular
                # Hessian): the same problem with osqp, the other solver, counted in :attr:`fallbacks`
                self.fallbacks += 1
                w, status, iterations = self._admm(q2, A2, lo, hi, w0, elastic)
        else:
            w, status, iterations = self._admm(q2, A2, lo, hi, w0, elastic)
        return Solved(factors[1] @ w, status, float(0.5 * w @ w + q2 @ w), iterations)

    def _admm(
        self, q2: NDArray, A2: NDArray, lo: NDArray, hi: NDArray, x0: NDArray | None, elastic: int | None
    ) -> tuple[NDArray, str, int]:
        """:meth:`solve` with osqp, of the whitened problem (an identity Hessian): ``w`` (NaN where osqp
        gave none), osqp's status and its iterations."""
        eye = sp.identity(self.n, format="csc")
        lo, hi = np.maximum(lo, -1e30), np.minimum(hi, 1e30)
        iterations = 0
        if elastic:
            m, n = elastic, self.n
            # [soft -I; soft I; hard 0; 0 I] as a sparse matrix: the slacks' identity blocks stay sparse in
            # osqp's KKT factorisation (dense, they made each solve 20 times slower)
            soft, hard = sp.csc_matrix(A2[:m]), sp.csc_matrix(A2[m:])
            slack = sp.identity(m, format="csc")
            inf = np.full(m, 1e30)
            first = self._osqp_solve(
                sp.block_diag([ELASTIC_REGULARISATION * eye, slack], format="csc"),
                np.concatenate([ELASTIC_REGULARISATION * q2, np.zeros(m)]),
                sp.bmat([[soft, -slack], [soft, slack], [hard, None], [None, slack]], format="csc"),
                np.concatenate([-inf, lo[:m], lo[m:], np.zeros(m)]),
                np.concatenate([hi[:m], inf, hi[m:], inf]),
                None if x0 is None else np.concatenate([x0, np.zeros(m)]),
            )
            iterations += int(first.info.iter)
            # a first stage short of its tolerance still says how far the rows must give; the second judges
            if first.x is None or not np.all(np.isfinite(first.x)):
                return np.full(n, np.nan), str(first.info.status), iterations
            reached = A2[:m] @ first.x[:n]
            room = ELASTIC_ROOM * (1.0 + np.abs(reached))
            lo = np.concatenate([np.minimum(lo[:m], reached - room), lo[m:]])
            hi = np.concatenate([np.maximum(hi[:m], reached + room), hi[m:]])
            x0 = first.x[:n]
        res = self._osqp_solve(eye, q2, sp.csc_matrix(A2), lo, hi, x0)
        iterations += int(res.info.iter)
        status = str(res.info.status)
        if elastic and (res.x is None or status not in ("solved", "solved inaccurate")):
            # the cost's stage found nothing in the widened rows: the least crossing itself is the answer
            res, status = first, str(first.info.status)
        w = res.x[: self.n] if res.x is not None else np.full(self.n, np.nan)
        return np.asarray(w, dtype=float), status, iterations

    def _osqp_module(self) -> Any:
        """osqp, imported on first use."""
        if self._osqp is None:
            import osqp

            self._osqp = osqp
        return self._osqp

    def _osqp_solve(
        self, P: sp.csc_matrix, q: NDArray, A: sp.csc_matrix, lo: NDArray, hi: NDArray, x0: NDArray | None
    ) -> Any:
        """One osqp solve (a fresh solver: the rows differ from one call to the next), warm-started at ``x0``."""
        solver = self._osqp_module().OSQP()
        solver.setup(
            P,
            q,
            A,
            lo,
            hi,
            verbose=False,
            eps_abs=self.tolerance,
            eps_rel=self.tolerance,
            polishing=True,
            max_iter=20000,
        )
        if x0 is not None:
            solver.warm_start(x=x0)
        return solver.solve(raise_error=False)

    def _daqp(
        self, q: NDArray, A: NDArray, lo: NDArray, hi: NDArray, warm: NDArray | None, elastic: int | None
    ) -> tuple[NDArray, str, int]:
        """:meth:`solve` with daqp, of the whitened problem (an identity Hessian, which daqp takes as
        diagonal): the elastic mode's two stages as there; the plain problem (or the second stage) starts
        from ``warm``'s working set. ``w`` (NaN where daqp gave none), the status and daqp's iterations."""
        n = self.n
        iterations = 0
        eye = np.eye(n)
        if elastic:
            m = elastic
            # variables [w; s], one free slack a soft row: minimise eps (1/2 w'w + q'w) + 1/2 s's with
            # lo <= A w + s <= hi on the soft rows, the hard rows as they are. The least |s| that brings a
            # row within its bounds is the row's distance from them, so this is osqp's form (two rows and a
            # sign a slack) in half the rows: a quarter less of daqp's time, measured
            H = np.diag(np.concatenate([np.full(n, ELASTIC_REGULARISATION), np.ones(m)]))
            g = np.concatenate([ELASTIC_REGULARISATION * q, np.zeros(m)])
            soft, hard = A[:m], A[m:]
            AA = np.block([[soft, np.eye(m)], [hard, np.zeros((hard.shape[0], m))]])
            x, status, iterations = self._daqp_solve(H, g, AA, lo, hi)
            if x is None:
                return np.full(n, np.nan), status, iterations
            first = x[:n]
            reached = soft @ first
            room = ELASTIC_ROOM * (1.0 + np.abs(reached))
            lo = np.concatenate([np.minimum(lo[:m], reached - room), lo[m:]])
            hi = np.concatenate([np.maximum(hi[:m], reached + room), hi[m:]])
        w, status, more = self._daqp_solve(eye, q, A, lo, hi, warm)
        iterations += more
        if w is None and elastic:
            w, status = first, "solved"  # the cost found nothing in the widened rows: the least crossing
        return (np.full(n, np.nan) if w is None else w), status, iterations

    def _daqp_solve(
        self, H: NDArray, g: NDArray, A: NDArray, lo: NDArray, hi: NDArray, start: NDArray | None = None
    ) -> tuple[NDArray | None, str, int]:
        """One daqp solve of ``lo <= A x <= hi`` (dense, the variables unbounded), from ``start``'s working
        set or, without one, an empty set: the solution, "solved" and daqp's iterations, or None, daqp's
        exit and its iterations."""
        if start is not None and not np.all(np.isfinite(start)):
            start = None
        x, _, code, info = self._daqp_module.solve(
            np.ascontiguousarray(H),
            np.ascontiguousarray(g),
            np.ascontiguousarray(A),
            np.ascontiguousarray(hi, dtype=float),  # daqp takes the upper bounds first
            np.ascontiguousarray(lo, dtype=float),
            np.zeros(A.shape[0], dtype=np.int32),
            primal_tol=self.tolerance,
            iter_limit=DAQP_ITERATIONS,
            **({} if start is None else {"primal_start": np.ascontiguousarray(start, dtype=float)}),
        )
        iterations = int(info.get("iterations", 0))
        if start is not None and code not in DAQP_SOLVED and code != DAQP_INFEASIBLE_EXIT:
            # the start's working set was overdetermined, or the solve from it stopped short (cycling, the
            # iteration limit): once more from an empty set, before the caller turns to osqp. Infeasible
            # rows are the problem's, whatever the start.
            again, status, more = self._daqp_solve(H, g, A, lo, hi)
            return again, status, iterations + more
        if code not in DAQP_SOLVED:
            return None, f"daqp: {DAQP_EXITS.get(int(code), 'exit ' + str(code))}", iterations
        x = np.asarray(x, dtype=float).ravel()
        if not np.all(np.isfinite(x)):
            return None, "daqp: a non-finite solution", iterations
        return x, "solved", iterations

    def _factor(self, P: NDArray) -> tuple[NDArray, NDArray]:
        """:func:`factor` of ``P``, kept for the next solve: a window's screened and elastic solves share
        their ``P`` (a Cholesky and an inverse of 6 n, a millisecond or two each time)."""
        kept = self._factored
        if kept is None or kept[0].shape != P.shape or not np.array_equal(kept[0], P):
            kept = (P.copy(), *factor(P))
            self._factored = kept
        return kept[1], kept[2]

    def version(self) -> str:
        """The solver's version (:func:`solver_version`)."""
        return solver_version(self.solver)


def solver_version(solver: str) -> str:
    """A solver's version: osqp's, or daqp's (the package's own metadata: daqp has no ``__version__``)."""
    if solver == "osqp":
        import osqp

        return str(osqp.__version__)
    from importlib.metadata import version

    return version("daqp")
