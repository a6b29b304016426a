"""The planning context: the scratch data and per-world constants of one planning or checking run.

A :class:`PlanningContext` is built once from a :class:`~taskc.world.World` and handed
to the planner (:class:`~taskc.plan.mrrt.ManipulationRRT`), which hands it to the
shortcutter, and to the plan checker. It holds

* scratch data of its own (:meth:`World.new_data <taskc.world.World.new_data>`): the
  kinematics buffer every :class:`~taskc.plan.path.Leaf` of the run evaluates its
  constraints in, and a geometry buffer for plain whole-configuration collision checks;
* constants of the world the leaves and validators need: the velocity indices of the
  robots' active joints (the unknowns of a leaf projection), the robots' position
  coordinates with finite limits and those limits, the displacement metric
  (:class:`~taskc.plan.validation.MotionMetric`);
* what is worth computing once per world and is looked up again and again: the sphere
  model of the collision geometries (:class:`~taskc.plan.bounds.SphereBounds`, built on
  first use), the motion bound matrix of each leaf (by its grasps), and whether a leaf's
  object rule keeps a constraint constant (by constraint and grasps).

Nothing here is module-level: two contexts on one world share nothing mutable, so two
planners in two threads each with its own context give the plans they give one after
the other. A context itself is not thread-safe (its scratch data is written by every
evaluation): one context per thread.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from taskc.plan.bounds import SphereBounds
from taskc.plan.validation import GraspKey, MotionMetric
from taskc.world import World


class PlanningContext:
    """Scratch data, per-world constants and caches of one planning or checking run (see the
    module docstring)."""

    def __init__(self, world: World):
        self.world = world
        model = world.model
        scratch = world.new_data()
        #: kinematics scratch of every leaf of the run (no state is kept in it between calls)
        self.data = scratch.data
        #: all pairs active: for plain collision checks of whole configurations (start, goal)
        self.collision_scratch = scratch
        robot_v_mask = world.active_v.copy()
        for info in world.objects.values():
            robot_v_mask[info.v_slice] = False
        #: v indices of the robots' active joints: the unknowns of a leaf's Newton projection
        self.robot_v_index = np.flatnonzero(robot_v_mask)
        limited = np.zeros(model.nq, dtype=bool)
        for indices in world.robot_q.values():
            limited[indices] = True
        limited &= world.limited
        #: q indices of the robots' coordinates with finite limits, and those limits
        self.limited_q_index = np.flatnonzero(limited)
        self.lower = world.planning_lower[self.limited_q_index]  # less the planner's joint-limit margin
        self.upper = world.planning_upper[self.limited_q_index]
        self.metric = MotionMetric(world)
        self._sphere_bounds: SphereBounds | None = None
        self._motion: dict[GraspKey, np.ndarray] = {}
        self._preserved: dict[tuple[object, GraspKey], bool] = {}

    def is_collision_free(self, q: np.ndarray) -> bool:
        """Every collision pair of the world free at ``q``, in this context's own geometry data."""
        return self.world.is_collision_free(q, self.collision_scratch)

    def colliding_pairs(self, q: np.ndarray) -> list[tuple[str, str]]:
        """Names of the colliding pairs at ``q`` (every pair of the world), for error messages."""
        return self.world.colliding_pairs(q, self.collision_scratch)

    @property
    def sphere_bounds(self) -> SphereBounds:
        """The sphere model of the world's collision geometries, built on first use (the plan
        checker never needs it)."""
        if self._sphere_bounds is None:
            self._sphere_bounds = SphereBounds(self.world)
        return self._sphere_bounds

    def motion_matrix(self, key: GraspKey, active_pairs: np.ndarray) -> np.ndarray:
        """:meth:`SphereBounds.motion_matrix` of the leaf with grasps ``key``, computed once.

        ``active_pairs`` must be the pairs a validator activates for that leaf (a function of
        the grasps alone, :meth:`~taskc.plan.validation.PathValidator.use_leaf`).
        """
        matrix = self._motion.get(key)
        if matrix is None:
            grasped = None if key is None else dict(key)
            matrix = self._motion[key] = self.sphere_bounds.motion_matrix(grasped, active_pairs)
        return matrix

    def preserved(self, constraint, key: GraspKey, decide: Callable[[], bool]) -> bool:
        """Whether the leaf rule keeps ``constraint`` constant on leaves with grasps ``key``:
        ``decide()`` the first time, the remembered answer afterwards."""
        flag = self._preserved.get((constraint, key))
        if flag is None:
            flag = self._preserved[(constraint, key)] = bool(decide())
        return flag
