"""RRT* (Karaman & Frazzoli 2011) over Dubins-airplane states: anytime within a wall-time
budget, goal-biased sampling from a seeded numpy Generator, rewiring within the shrinking radius
gamma (log n / n)^(1/d), every edge sampled densely and checked; the best solution is kept.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from services.planner.dubins import AirplanePath
from services.planner.space import StateSpace
from services.planner.validity import Validity

DIMENSIONS = 4  # north, east, depth, heading
# Volume of the unit ball in 4 dimensions, zeta_d in the paper's bound.
UNIT_BALL_4 = math.pi**2 / 2.0
# gamma = GAMMA_FACTOR * gamma*, gamma* = (2 (1 + 1/d))^(1/d) (mu(X_free) / zeta_d)^(1/d): the
# paper's lower bound for asymptotic optimality (Theorem 38), with some head-room because the
# Dubins-airplane ball is much thinner than a Euclidean ball of the same radius.
GAMMA_FACTOR = 2.0
GOAL_BIAS = 0.05  # chance a sample is the goal itself (as in OMPL's default)
SAMPLE_BATCH = 64  # candidate samples drawn at once, then filtered
GOAL_TRIES = 8  # vertices tried, best lower bound first, when the goal is sampled
COST_EPS_M = 1e-9


@dataclass
class Solution:
    """The best path found: its edges from start to goal, and how the search went."""

    edges: list[AirplanePath]
    length_m: float
    iterations: int
    vertices: int
    first_solution_s: float
    elapsed_s: float
    improvements: int
    optimal: bool  # the path's length is the Dubins-airplane lower bound: nothing can beat it


@dataclass
class _Tree:
    states: np.ndarray
    cost: np.ndarray
    to_goal: np.ndarray  # lower bound of the distance from each vertex to the goal
    parent: np.ndarray
    edge: list[AirplanePath | None] = field(default_factory=list)
    children: list[list[int]] = field(default_factory=list)
    size: int = 0

    def grow(self) -> None:
        cap = 2 * len(self.cost)
        for name in ("states", "cost", "to_goal", "parent"):
            old = getattr(self, name)
            new = np.empty((cap, *old.shape[1:]), dtype=old.dtype)
            new[: self.size] = old[: self.size]
            setattr(self, name, new)


class RRTStar:
    """One query. `lower`/`upper` bound the sampled [north, east, depth]; heading is free."""

    def __init__(self, space: StateSpace, validity: Validity, start: np.ndarray,
                 goal: np.ndarray, lower: np.ndarray, upper: np.ndarray,
                 rng: np.random.Generator, *, max_step_m: float | None = None,
                 check_step_m: float = 0.5, goal_bias: float = GOAL_BIAS) -> None:
        self.space = space
        self.validity = validity
        self.start = np.asarray(start, float)
        self.goal = np.asarray(goal, float)
        self.lower = np.asarray(lower, float)
        self.upper = np.asarray(upper, float)
        self.rng = rng
        self.goal_bias = goal_bias
        self.check_step_m = check_step_m
        r = space.turn_radius_m
        self.max_step_m = max_step_m if max_step_m is not None else 5.0 * r
        # mu(X_free) over-estimated by the sampling box, heading measured as arc length r psi.
        extent = np.maximum(self.upper - self.lower, 1.0)
        mu = float(np.prod(extent)) * 2.0 * math.pi * r
        d = DIMENSIONS
        gamma_star = (2.0 * (1.0 + 1.0 / d)) ** (1.0 / d) * (mu / UNIT_BALL_4) ** (1.0 / d)
        self.gamma = GAMMA_FACTOR * gamma_star
        self.lower_bound_m = space.distance(self.start, self.goal)
        self.edge_checks = 0

        cap = 1024
        self.tree = _Tree(np.empty((cap, 4)), np.empty(cap), np.empty(cap),
                          np.empty(cap, dtype=np.int64))
        self._add(self.start, 0.0, -1, None)
        self.goal_parent = -1
        self.goal_edge: AirplanePath | None = None
        self.goal_cost = math.inf
        self.improvements = 0
        self.first_solution_s = math.nan

    # -- the tree --------------------------------------------------------------------------

    def _add(self, x: np.ndarray, cost: float, parent: int, edge: AirplanePath | None) -> int:
        t = self.tree
        if t.size == len(t.cost):
            t.grow()
        i = t.size
        t.states[i] = x
        t.cost[i] = cost
        t.to_goal[i] = self.space.distance(x, self.goal)
        t.parent[i] = parent
        t.edge.append(edge)
        t.children.append([])
        if parent >= 0:
            t.children[parent].append(i)
        t.size += 1
        return i

    def _reparent(self, v: int, parent: int, edge: AirplanePath, cost: float) -> None:
        t = self.tree
        t.children[int(t.parent[v])].remove(v)
        t.children[parent].append(v)
        t.parent[v] = parent
        t.edge[v] = edge
        delta = cost - t.cost[v]
        stack = [v]
        while stack:  # the whole subtree gets cheaper by the same amount
            u = stack.pop()
            t.cost[u] += delta
            stack.extend(t.children[u])
        if self.goal_parent >= 0:
            self.goal_cost = t.cost[self.goal_parent] + self.goal_edge.length_m

    def radius(self) -> float:
        """The rewiring radius gamma (log n / n)^(1/d), capped at the steering step."""
        n = self.tree.size + 1
        return min(self.gamma * (math.log(n) / n) ** (1.0 / DIMENSIONS), self.max_step_m)

    # -- checks ----------------------------------------------------------------------------

    def edge_points(self, edge: AirplanePath) -> np.ndarray:
        """The edge sampled at the check step (an even number of intervals, so every second
        point is at most twice the step apart: the returned path is a subset of what was
        checked)."""
        count = 2 * max(1, math.ceil(edge.length_m / (2.0 * self.check_step_m) - 1e-9))
        return edge.sample_count(count)

    def edge_ok(self, edge: AirplanePath) -> bool:
        self.edge_checks += 1
        return self.validity.valid(self.edge_points(edge)[:, :3])

    # -- sampling --------------------------------------------------------------------------

    def sample(self) -> np.ndarray | None:
        """A random valid state that could still shorten the best path; None if none found.

        Once a path is known, positions come from the prolate spheroid of points whose
        straight-line detour via them is shorter than it (Gammell et al. 2014), and are kept
        only if the Dubins-airplane detour (a tighter lower bound) is shorter too.
        """
        if self.rng.random() < self.goal_bias:
            return self.goal
        for _ in range(4):
            informed = math.isfinite(self.goal_cost)
            pts = self._informed(SAMPLE_BATCH) if informed else self.rng.uniform(
                self.lower, self.upper, size=(SAMPLE_BATCH, 3))
            psi = self.rng.uniform(-math.pi, math.pi, size=SAMPLE_BATCH)
            xs = np.column_stack([pts, psi])
            keep = np.all((pts >= self.lower) & (pts <= self.upper), axis=1)
            keep &= self.validity.valid_points(pts)
            if informed and keep.any():
                via = (self.space.distances_from(self.start, xs[keep])
                       + self.space.distances_to(xs[keep], self.goal))
                keep[keep] = via < self.goal_cost - COST_EPS_M
            hits = np.nonzero(keep)[0]
            if hits.size:
                return xs[hits[0]]
        return None

    def _informed(self, count: int) -> np.ndarray:
        """Uniform points in {x : |x - start| + |x - goal| < best cost} (3D, Euclidean)."""
        a, b = self.start[:3], self.goal[:3]
        c_min = float(np.linalg.norm(b - a))
        c_best = self.goal_cost
        axis = (b - a) / c_min if c_min > 1e-9 else np.array([1.0, 0.0, 0.0])
        # An orthonormal frame whose first axis runs from start to goal.
        q, _ = np.linalg.qr(np.column_stack([axis, np.eye(3)[:, np.argsort(np.abs(axis))[:2]]]))
        frame = q * np.sign(q[:, 0] @ axis)
        radii = np.array([c_best / 2.0, *(2 * [math.sqrt(max(c_best**2 - c_min**2, 0.0)) / 2.0])])
        ball = self.rng.normal(size=(count, 3))
        ball *= (self.rng.random(count) ** (1.0 / 3.0) / np.linalg.norm(ball, axis=1))[:, None]
        return 0.5 * (a + b) + (ball * radii) @ frame.T

    # -- the search ------------------------------------------------------------------------

    def _try_goal(self, candidates: np.ndarray, deadline: float, started: float) -> None:
        """Connect the goal to the best of the candidate vertices that can improve it (trying
        the GOAL_TRIES most promising at most)."""
        t = self.tree
        order = candidates[np.argsort(t.cost[candidates] + t.to_goal[candidates])]
        for v in order[:GOAL_TRIES]:
            if t.cost[v] + t.to_goal[v] >= self.goal_cost - COST_EPS_M:
                break
            if time.perf_counter() > deadline:
                break
            edge = self.space.path(t.states[v], self.goal)
            cost = t.cost[v] + edge.length_m
            if cost < self.goal_cost - COST_EPS_M and self.edge_ok(edge):
                if not math.isfinite(self.goal_cost):
                    self.first_solution_s = time.perf_counter() - started
                self.goal_parent, self.goal_edge, self.goal_cost = int(v), edge, cost
                self.improvements += 1
                break

    def is_optimal(self) -> bool:
        return self.goal_cost <= self.lower_bound_m * (1.0 + 1e-9) + 1e-9

    def solve(self, budget_s: float, iterations: int | None = None) -> Solution | None:
        """Search until the budget ends (or the path provably cannot be shortened). With
        `iterations`, draw that many samples instead, however long they take: the same
        answer on any machine, however busy (tests, benchmarks)."""
        started = time.perf_counter()
        deadline = started + budget_s if iterations is None else math.inf
        most = math.inf if iterations is None else iterations
        t = self.tree
        iterations = 0
        # The straight Dubins-airplane path first: in open water it is the answer.
        self._try_goal(np.array([0]), deadline, started)
        while not self.is_optimal() and time.perf_counter() < deadline and iterations < most:
            iterations += 1
            x_rand = self.sample()
            if x_rand is None:
                continue
            n = t.size
            if x_rand is self.goal:
                self._try_goal(np.arange(n), deadline, started)
                continue
            d_near = self.space.distances_to(t.states[:n], x_rand)
            nearest = int(np.argmin(d_near))
            x_new = self.space.steer(t.states[nearest], x_rand, self.max_step_m)
            if not self.validity.valid(x_new[None, :3]):
                continue
            r = self.radius()
            if x_new is x_rand:  # reached: the distances are known
                d_in = d_near
                d_out = self.space.distances_from(x_new, t.states[:n])
            else:
                d_in, d_out = self.space.distances_both(t.states[:n], x_new)
            near = np.nonzero(d_in <= max(r, d_in[nearest]))[0]
            # Choose the parent: cheapest lower-bound cost first, stop at the first valid edge
            # that no remaining candidate can beat.
            best = (math.inf, -1, None)
            for v in near[np.argsort(t.cost[near] + d_in[near])]:
                if t.cost[v] + d_in[v] >= best[0] - COST_EPS_M or time.perf_counter() > deadline:
                    break
                edge = self.space.path(t.states[v], x_new)
                cost = t.cost[v] + edge.length_m
                if cost < best[0] and self.edge_ok(edge):
                    best = (cost, int(v), edge)
            if best[1] < 0:
                continue
            cost_new, parent, edge = best
            new = self._add(x_new, cost_new, parent, edge)
            # Rewire: vertices the new one reaches more cheaply get it as their parent.
            gain = t.cost[:n] - (cost_new + d_out)
            near = np.nonzero((d_out <= r) & (gain > COST_EPS_M))[0]
            for v in near[np.argsort(-gain[near])]:
                if time.perf_counter() > deadline:
                    break
                if v == 0:
                    continue
                edge = self.space.path(x_new, t.states[v])
                cost = t.cost[new] + edge.length_m
                if cost < t.cost[v] - COST_EPS_M and self.edge_ok(edge):
                    self._reparent(int(v), new, edge, cost)
            self._try_goal(np.array([new]), deadline, started)
        if self.goal_parent < 0:
            return None
        edges = [self.goal_edge]
        v = self.goal_parent
        while v > 0:
            edges.append(t.edge[v])
            v = int(t.parent[v])
        edges.reverse()
        return Solution(edges, float(self.goal_cost), iterations, t.size, self.first_solution_s,
                        time.perf_counter() - started, self.improvements, self.is_optimal())
