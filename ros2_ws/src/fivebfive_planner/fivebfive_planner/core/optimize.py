"""Minimum-jerk choice of 5-B-5's free parameters: the junction states and the NURBS weights.

5-B-5 stays 5-B-5 here: every waypoint is met at its time, the ends are at rest, the trajectory is
C2, the end segments are quintics and the middle is one NURBS. What is free is

* the junction states at t1 and t_{n-2} (velocity, and for degree 5 also acceleration), which the
  default plan takes from the Bessel rule, and
* the NURBS weights, one per control point, shared by all joints.

Notes
-----
**Why the junction states have a closed form.** For fixed weights, the homogeneous control points
``w_i P_i`` solve a linear system whose matrix holds only basis-function values (independent of the
weights and of the data) and whose right-hand side is linear in the data, the end derivatives and
the weights (see :func:`make_interp_nurbs`). So the whole trajectory is linear in the junction
states and ``∫||q'''||^2 dt`` is a quadratic in them: each joint's best states solve a small
least-squares problem (a ``r x r`` system, r = 2 or 4). With shared weights the problems of the
joints share one matrix and are solved together.

**Why the weights are shared.** The paper's curve is one NURBS in joint space (one weight per
control point acting on every joint, its eq. 3 and Fig. 1); per-joint weights would make it ``dof``
unrelated rational curves. Shared weights also keep the search small (n - 3 + degree parameters).

**The search over weights.** ``log w`` within the bounds, by SLSQP with the analytic gradient.
Because ``w -> w P`` is linear, the map from weights to homogeneous control points is assembled
once from n - 2 + degree interpolations; after that one evaluation of the cost and its gradient is
a few small matrix products. The gradient differentiates A4.2 (forward mode over the weights) and
uses the envelope theorem for the junction states (they are optimal, so their own change does not
count).

For degree 5 and unit weights the 5-B-5 family contains the min-jerk interpolant itself (its middle
is then the complete quintic spline, its ends quintics), so the optimum is the min-jerk bound.
"""

from math import comb

import numpy as np
from scipy.interpolate import BSpline
from scipy.optimize import minimize

from .errors import PlanningError
from .fivebfive import build_5b5
from .nurbs_interpolation import make_interp_nurbs
from .quintic import quintic_coefficients

WEIGHT_BOUNDS = (0.2, 5.0)
# Beyond this the weight search (O(n^3)) is skipped and only the junction states are optimised.
WEIGHT_SEARCH_MAX_WAYPOINTS = 20
_NURBS_NODES = 8  # Gauss-Legendre nodes per knot interval of the NURBS (rational: near-exact)
_QUINTIC_NODES = 3  # exact for the square of a quintic's jerk (degree 4)


class JerkProblem:
    """``∫||q'''||^2 dt`` of 5-B-5 as a function of the weights, minimised over junction states.

    Parameters
    ----------
    times : ndarray, shape (n,), n >= 3
    positions : ndarray, shape (n, dof)
    degree : {3, 5}

    Notes
    -----
    The trajectory is evaluated for ``dof + r`` columns at once: the joints with zero junction
    states and ``r`` unit responses (zero waypoints, one junction state set to 1). Its jerk at
    quadrature nodes gives the Gram matrix ``G`` of those columns; joint j's least cost is
    ``G_jj - g_j^T H^-1 g_j`` with ``H`` the responses' block and ``g_j`` their coupling to joint
    j.
    """

    def __init__(self, times, positions, degree):
        self.times = times
        self.positions = positions
        self.degree = degree
        n, dof = positions.shape
        self.dof = dof
        # Free junction parameters: (end, order) pairs; n = 3 has a single junction at t1.
        ends = (0,) if n == 3 else (0, 1)
        orders = (1, 2) if (degree == 5 or n == 3) else (1,)
        self.parameters = [(end, order) for end in ends for order in orders]
        columns = dof + len(self.parameters)
        self.columns_positions = np.concatenate(
            [positions, np.zeros((n, len(self.parameters)))], axis=1
        )
        self.junction_inputs = np.zeros((2, 2, columns))  # (order - 1, end, column)
        for k, (end, order) in enumerate(self.parameters):
            self.junction_inputs[order - 1, end, dof + k] = 1.0
            if n == 3:
                self.junction_inputs[order - 1, 1, dof + k] = 1.0
        self.weight_count = n - 3 + degree if n >= 4 else 0
        self._quintic_nodes, quintic_quadrature = np.polynomial.legendre.leggauss(_QUINTIC_NODES)
        self._quadrature = np.concatenate(
            [
                (times[1] - times[0]) / 2 * quintic_quadrature,
                (times[-1] - times[-2]) / 2 * quintic_quadrature,
            ]
        )
        self._weight_map = None

    def solve_fixed(self, weights):
        """Least cost over junction states for fixed weights, in O(n) time and memory.

        Builds the 5-B-5 trajectory of every column once (banded solves) and integrates its jerk
        with Gauss-Legendre nodes per piece: exact for polynomial pieces, near-exact for rational
        ones.

        Returns
        -------
        cost : float
        parameters : ndarray, shape (r, dof)
        """
        trajectory = build_5b5(
            self.times,
            self.columns_positions,
            self.degree,
            weights,
            junction_states=(self.junction_inputs[0], self.junction_inputs[1]),
        )
        nodes, quadrature = np.polynomial.legendre.leggauss(_NURBS_NODES)
        x = trajectory.breakpoints
        half = np.diff(x)[:, None] / 2
        times = (x[:-1, None] + half * (nodes + 1)).reshape(-1)
        return self._least_squares(
            trajectory.evaluate_inside(times, 3), (half * quadrature).reshape(-1)
        )

    def prepare_weight_search(self):
        """The linear map weights -> homogeneous control points, and basis matrices at the nodes.

        Dense in the number of control points (O(n^2) memory, n + 1 interpolations): for the
        search over weights only, which :func:`optimize_jerk` limits to small problems.
        """
        u = self.times[1:-1]
        orders = 1 if self.degree == 3 else 2
        end_derivatives = np.moveaxis(self.junction_inputs[:orders], 0, 1)  # (2, r, columns)
        count = self.weight_count

        def homogeneous(weights):
            curve = make_interp_nurbs(
                u,
                self.columns_positions[1:-1],
                degree=self.degree,
                weights=weights,
                end_derivatives=end_derivatives,
            )
            return curve, curve.control_points * curve.weights[:, None]

        curve, at_ones = homogeneous(np.ones(count))
        responses = np.stack(
            [homogeneous(1.0 + np.eye(count)[k])[1] - at_ones for k in range(count)]
        )
        self._weight_map = responses  # (count, n_ctrl, columns)
        knots = curve.knots
        breaks = np.unique(knots[self.degree : len(knots) - self.degree])
        nodes, quadrature = np.polynomial.legendre.leggauss(_NURBS_NODES)
        half = np.diff(breaks)[:, None] / 2
        self._nurbs_nodes = (breaks[:-1, None] + half * (nodes + 1)).reshape(-1)
        self._nurbs_quadrature = (half * quadrature).reshape(-1)
        basis = BSpline(knots, np.eye(count), self.degree, extrapolate=False)
        self._node_basis = [basis(self._nurbs_nodes, nu) for nu in range(4)]  # (nodes, count)
        self._end_basis = [basis(u[[0, -1]], nu) for nu in range(3)]  # (2, count)
        self._quadrature = np.concatenate([self._quadrature, self._nurbs_quadrature])

    def _nurbs(self, weights, bases, nu):
        """Derivatives 0..nu of the NURBS columns at the points of ``bases``.

        With their weight tangents.

        Returns
        -------
        values : list of ndarray, shape (points, columns)
        tangents : list of ndarray, shape (weights, points, columns)
            ``d values[d] / d w_k``: A4.2 differentiated (homogeneous points are linear in ``w``).
        """
        homogeneous = np.tensordot(weights, self._weight_map, axes=1)  # (n_ctrl, columns)
        values, tangents = [], []
        for d in range(nu + 1):
            numerator = bases[d] @ homogeneous
            numerator_tangent = np.matmul(bases[d][None], self._weight_map)  # (K, points, columns)
            for i in range(1, d + 1):
                weight_i = (bases[i] @ weights)[:, None]
                weight_i_tangent = bases[i].T[:, :, None]
                numerator = numerator - comb(d, i) * weight_i * values[d - i]
                numerator_tangent = numerator_tangent - comb(d, i) * (
                    weight_i_tangent * values[d - i] + weight_i * tangents[d - i]
                )
            weight = (bases[0] @ weights)[:, None]
            value = numerator / weight
            values.append(value)
            tangents.append((numerator_tangent - bases[0].T[:, :, None] * value) / weight)
        return values, tangents

    def _quintic_jerks(self, velocities, accelerations):
        """Jerk of the two end quintics at their quadrature nodes.

        Each shape (..., nodes, columns). Linear in the junction states, so the same call with zero
        positions gives the tangents.
        """
        zeros = np.zeros_like(velocities[..., 0, :])
        t, q = self.times, self.columns_positions
        linear = velocities.ndim == 3  # tangents: leading axis over weights, no positions
        first_q = (zeros, zeros) if linear else (q[0], q[1])
        last_q = (zeros, zeros) if linear else (q[-2], q[-1])
        jerks = []
        for qa, va, aa, qb, vb, ab, duration in (
            (
                first_q[0],
                zeros,
                zeros,
                first_q[1],
                velocities[..., 0, :],
                accelerations[..., 0, :],
                t[1] - t[0],
            ),
            (
                last_q[0],
                velocities[..., 1, :],
                accelerations[..., 1, :],
                last_q[1],
                zeros,
                zeros,
                t[-1] - t[-2],
            ),
        ):
            c5, c4, c3 = quintic_coefficients(qa, va, aa, qb, vb, ab, duration)[:3, 0]
            tau = (duration / 2 * (self._quintic_nodes + 1))[:, None]
            jerks.append(
                6 * c3[..., None, :] + 24 * c4[..., None, :] * tau + 60 * c5[..., None, :] * tau**2
            )
        return jerks

    def _jerk(self, weights, gradient):
        """Jerk of every column at all quadrature nodes, its quadrature weights and tangents.

        The jerk has shape (nodes, columns), its quadrature weights (nodes,), and with ``gradient``
        its tangents (weights, nodes, columns).
        """
        if not self.weight_count:
            jerks = self._quintic_jerks(self.junction_inputs[0], self.junction_inputs[1])
            return np.concatenate(jerks), self._quadrature, None
        ends, end_tangents = self._nurbs(weights, self._end_basis, 2)
        velocities, accelerations = ends[1], ends[2]
        nodes, node_tangents = self._nurbs(weights, self._node_basis, 3)
        jerk = np.concatenate(self._quintic_jerks(velocities, accelerations) + [nodes[3]])
        if not gradient:
            return jerk, self._quadrature, None
        quintic_tangents = self._quintic_jerks(end_tangents[1], end_tangents[2])
        return (
            jerk,
            self._quadrature,
            np.concatenate(quintic_tangents + [node_tangents[3]], axis=1),
        )

    def solve(self, weights, gradient=False):
        """Least cost over junction states for these weights.

        Returns
        -------
        cost : float
            ``∫||q'''||^2 dt`` summed over joints (rad^2/s^5).
        parameters : ndarray, shape (r, dof)
            The best junction parameters of each joint, in the order of ``self.parameters``.
        cost_gradient : ndarray, shape (weights,)
            Only with ``gradient``: d cost / d w, by the envelope theorem (the parameters are
            optimal, so only the explicit dependence on the weights counts).
        """
        if self.weight_count and self._weight_map is None:
            self.prepare_weight_search()
        jerk, quadrature, tangents = self._jerk(weights, gradient)
        cost, parameters = self._least_squares(jerk, quadrature)
        if not gradient:
            return cost, parameters
        dof = self.dof
        combination = np.concatenate([np.eye(dof), parameters])  # (columns, dof)
        joint_jerk = jerk @ combination  # (nodes, dof)
        cost_gradient = 2 * np.einsum(
            'n,nj,knj->k', quadrature, joint_jerk, tangents @ combination
        )
        return cost, parameters, cost_gradient

    def _least_squares(self, jerk, quadrature):
        """Each joint's best junction parameters from the columns' jerk at quadrature nodes."""
        gram = jerk.T @ (quadrature[:, None] * jerk)
        dof = self.dof
        coupling = gram[dof:, :dof]
        try:
            parameters = -np.linalg.solve(gram[dof:, dof:], coupling)
        except np.linalg.LinAlgError as error:
            raise PlanningError(
                f"jerk optimisation: singular junction system ({error})"
            ) from error
        return float(np.trace(gram[:dof, :dof]) + np.sum(coupling * parameters)), parameters

    def states(self, parameters):
        """Junction (velocities, accelerations) from the least-squares parameters.

        Each shape (2, dof).
        """
        states = np.zeros((2, 2, self.dof))  # (order - 1, end, joint)
        for k, (end, order) in enumerate(self.parameters):
            states[order - 1, end] = parameters[k]
            if len(self.times) == 3:
                states[order - 1, 1] = parameters[k]
        return states[0], states[1]


def optimize_jerk(times, positions, degree, initial_weights=None, bounds=WEIGHT_BOUNDS):
    """Weights and junction states of 5-B-5 that minimise ``∫||q'''||^2 dt``.

    Parameters
    ----------
    times : ndarray, shape (n,), n >= 3
    positions : ndarray, shape (n, dof)
    degree : {3, 5}
    initial_weights : ndarray, shape (n - 3 + degree,), optional
        Start of the search (default ones), clipped into ``bounds``.
    bounds : (float, float)
        Lower and upper bound of every weight.

    Returns
    -------
    weights : ndarray or None
        None for n = 3 (no NURBS).
    junction_states : (velocities, accelerations), each ndarray shape (2, dof)
    report : dict
        ``jerk_integral``, ``initial_jerk_integral`` (the best junction states at the initial
        weights), ``weight_search`` (``'done'`` or why it was skipped), ``iterations``,
        ``evaluations``, ``converged``.

    Notes
    -----
    The junction states are always optimal (closed form, O(n)). The weight search runs when it can
    pay and stays affordable:

    * degree 5 from equal weights: skipped, because the result is then already the min-jerk
      interpolant, the global lower bound (module Notes);
    * more than ``WEIGHT_SEARCH_MAX_WAYPOINTS`` waypoints: skipped, because its cost grows as n^3
      (dense weight map and quasi-Newton updates; 40 waypoints take seconds). The weights stay as
      given; the trajectory is still the best 5-B-5 for them.
    """
    problem = JerkProblem(times, positions, degree)
    n = positions.shape[0]
    start = (
        np.ones(problem.weight_count) if initial_weights is None else np.asarray(initial_weights)
    )
    if problem.weight_count:
        log_bounds = np.log(bounds)
        start = np.exp(np.clip(np.log(start), *log_bounds))
    skip = None
    if not problem.weight_count:
        skip = 'no NURBS (n = 3)'
    elif degree == 5 and np.ptp(start) == 0:
        skip = 'not needed: degree 5 with equal weights is the min-jerk interpolant'
    elif n > WEIGHT_SEARCH_MAX_WAYPOINTS:
        skip = f'too large: n = {n} > {WEIGHT_SEARCH_MAX_WAYPOINTS} waypoints'
    if skip is not None:
        cost, parameters = problem.solve_fixed(start if problem.weight_count else None)
        return (
            (start if problem.weight_count else None),
            problem.states(parameters),
            {
                'jerk_integral': cost,
                'initial_jerk_integral': cost,
                'weight_search': f'skipped: {skip}',
                'iterations': 0,
                'evaluations': 1,
                'converged': True,
            },
        )
    initial_cost, _ = problem.solve(start)
    scale = initial_cost if initial_cost > 0 else 1.0

    def objective(log_weights):
        weights = np.exp(log_weights)
        cost, _, cost_gradient = problem.solve(weights, gradient=True)
        return cost / scale, cost_gradient * weights / scale

    # SLSQP: bounded quasi-Newton; on these smooth, bounded problems it reaches the optimum in
    # fewer cost evaluations than L-BFGS-B or TNC.
    result = minimize(
        objective,
        np.log(start),
        jac=True,
        method='SLSQP',
        bounds=[tuple(log_bounds)] * problem.weight_count,
        options={'ftol': 1e-10, 'maxiter': 200},
    )
    weights = np.exp(result.x)
    cost, parameters = problem.solve(weights)
    if cost > initial_cost:  # never return worse than where the search started
        weights, (cost, parameters) = start, problem.solve(start)
    return (
        weights,
        problem.states(parameters),
        {
            'jerk_integral': cost,
            'initial_jerk_integral': initial_cost,
            'weight_search': 'done',
            'iterations': int(result.nit),
            'evaluations': int(result.nfev),
            'converged': bool(result.success),
        },
    )
