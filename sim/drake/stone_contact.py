"""Stone-stone contact in the Drake scenes: the sides of two upright cylinders, in closed form.

Two stones are cylinders of radius r and equal height standing on the same ice, so their sides
touch along a vertical line and the contact normal is horizontal, along the line of centres.
:class:`StoneContact` is a Drake system that computes that contact's force from the plant's
state and feeds it back as generalized forces (the plant's ``applied_generalized_force`` input),
so Drake's integrator resolves it together with the stones' ice contact. Each stone's collision
cylinder is excluded from the other stones' in Drake's own contact query
(:func:`sim.drake.scene.filter_stone_geometry`): a point-contact query between two parallel
cylinder sides has a whole segment of deepest points and resolves it to one jumping point.

The force law is the one the analytic model's impacts are the rigid limit of
(:mod:`sim.cluster_impact`): with overlap delta = 2r - |p_j - p_i| and delta_max its largest
value in the current contact,

* loading (delta >= delta_max): f = k delta;
* unloading (delta < delta_max): f = k / e^2 (delta - delta_max (1 - e^2)), never negative,

so a binary impact has restitution exactly e at any speed (a Hunt & Crossley law's restitution
depends on the impact speed), e = 1 is a linear spring, and as k grows the outcome of any
impact, a touching cluster's included, converges to the analytic one; there is no friction
between stones, in the model either. The force acts at the middle of the line of centres, at
half the stones' height, on both stones (equal and opposite).

delta_max is the contact's memory. It is kept per pair outside the state and updated after
every integrator step (:meth:`StoneContact.update`); within a step the law uses
max(delta_max, delta), so the force is continuous in the state. Pairs with a stone out of play
are skipped (the model removes such a stone from play, and from further impacts).
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from robots._validate import in_range, positive

__all__ = ["StoneContact", "contact_duration_s"]


def contact_duration_s(stiffness_n_m: float, mass_kg: float) -> float:
    """Duration [s] of a head-on loading-unloading of two equal stones, e = 1: half a period of
    the relative motion, pi sqrt(m / (2 k))."""
    return float(np.pi * np.sqrt(mass_kg / (2.0 * positive("stiffness_n_m", stiffness_n_m))))


class StoneContact(LeafSystem):
    """Drake system: plant state in, generalized forces of the stone-stone contacts out.

    Args:
        plant: The finalized MultibodyPlant holding the stones.
        stone_bodies: The stones' rigid bodies (free bodies), in order.
        radius_m: Stone radius [m].
        height_m: Stone height [m] (the force acts at half of it).
        stiffness_n_m: Loading stiffness k [N/m] of one pair.
        restitution: Coefficient of restitution e in [0.05, 1] (the analytic model's floor).
    """

    def __init__(
        self,
        plant,
        stone_bodies,
        radius_m: float,
        height_m: float,
        stiffness_n_m: float,
        restitution: float,
    ) -> None:
        super().__init__()
        self._k = positive("stiffness_n_m", stiffness_n_m)
        e = max(in_range("restitution", restitution, 0.0, 1.0), 0.05)
        self._unload = self._k / (e * e)
        self._permanent = 1.0 - e * e
        self._radius, self._half_height = float(radius_m), 0.5 * float(height_m)
        n = len(stone_bodies)
        self._nq, self._nv = plant.num_positions(), plant.num_velocities()
        self._q = np.array([b.floating_positions_start() for b in stone_bodies], dtype=int)
        self._v = np.array([b.floating_velocities_start_in_v() for b in stone_bodies], dtype=int)
        self._xyz = (self._q[:, None] + np.arange(4, 7)[None, :]).reshape(-1)
        self._i, self._j = np.triu_indices(n, 1)
        self._zero = np.zeros(self._nv)
        self.peak = np.zeros(len(self._i))
        """Per pair: delta_max of the current contact [m] (0: not in contact)."""
        self.active = np.ones(n, dtype=bool)
        """Per stone: False once it is out of play (its pairs are skipped)."""
        self.deepest_m = 0.0
        """Deepest overlap seen at an accepted step [m]."""
        self._state = self.DeclareVectorInputPort("plant_state", self._nq + self._nv)
        self.DeclareVectorOutputPort("generalized_force", BasicVector(self._nv), self._calc)

    @property
    def state_input(self):
        """The input port for the plant's state."""
        return self._state

    def _pair_geometry(self, x: np.ndarray):
        centre = x[self._xyz].reshape(-1, 3)
        d = centre[self._j, :2] - centre[self._i, :2]
        dist = np.hypot(d[:, 0], d[:, 1])
        return centre, d, dist

    def overlaps(self, x: np.ndarray) -> np.ndarray:
        """Per pair: the overlap 2r - |p_j - p_i| [m] at the full plant state ``x``."""
        return 2.0 * self._radius - self._pair_geometry(np.asarray(x))[2]

    def _calc(self, context, output) -> None:
        if not len(self._i):
            output.SetFromVector(self._zero)
            return
        x = np.asarray(self._state.Eval(context), dtype=float)
        tau = np.zeros(self._nv)
        centre, d, dist = self._pair_geometry(x)
        delta = 2.0 * self._radius - dist
        live = (delta > 0.0) & self.active[self._i] & self.active[self._j] & (dist > 0.0)
        if live.any():
            i, j, delta, d, dist = self._i[live], self._j[live], delta[live], d[live], dist[live]
            peak = np.maximum(self.peak[live], delta)
            unloading = self._unload * (delta - self._permanent * peak)
            force = np.where(delta >= peak, self._k * delta, np.maximum(unloading, 0.0))
            normal = d / dist[:, None]
            f = np.zeros((len(i), 3))
            f[:, :2] = force[:, None] * normal
            point = np.zeros((len(i), 3))
            point[:, :2] = 0.5 * (centre[i, :2] + centre[j, :2])
            point[:, 2] = 0.5 * (centre[i, 2] + centre[j, 2]) + self._half_height
            for body, sign in ((j, 1.0), (i, -1.0)):
                arm = point - centre[body]
                torque = np.cross(arm, sign * f)
                for axis in range(3):
                    np.add.at(tau, self._v[body] + axis, torque[:, axis])
                    np.add.at(tau, self._v[body] + 3 + axis, sign * f[:, axis])
        output.SetFromVector(tau)

    def update(self, x: np.ndarray) -> np.ndarray:
        """Record an accepted state ``x``: each pair's delta_max grows to its overlap, a pair
        apart forgets it. Returns the overlaps [m]."""
        if not len(self._i):
            return self.peak
        delta = self.overlaps(x)
        live = self.active[self._i] & self.active[self._j]
        self.peak = np.where((delta > 0.0) & live, np.maximum(self.peak, delta), 0.0)
        if live.any():
            self.deepest_m = max(self.deepest_m, float(delta[live].max()))
        return delta
