"""curlbot's Drake subsystem: the contact scene, the robot in it, its control and execution of a
plan, the stones-only glide, the validation against the analytic model, the meshcat replay and
drawing on Drake's meshcat.

This package is the only part of curlbot that imports ``pydrake`` (``make test`` checks it with an
import-linter contract); the analytic core of :mod:`sim` works without Drake. Importing it without
Drake installed raises :class:`robots.errors.MissingDependency` naming the install command.

Modules: :mod:`~sim.drake.scene` (plant, ice, stones, contact parameters),
:mod:`~sim.drake.assets` (the arm's meshes converted for Drake), :mod:`~sim.drake.robot` (the
robot model in the plant), :mod:`~sim.drake.control` (base and arm control, grip),
:mod:`~sim.drake.reference` (the reference push), :mod:`~sim.drake.execute` (running a
trajectory), :mod:`~sim.drake.glide` (stones only, to rest), :mod:`~sim.drake.validate` (the
report), :mod:`~sim.drake.replay` (meshcat replay as HTML), :mod:`~sim.drake.meshcat_draw`
(sheet and stones on a meshcat).
"""

from __future__ import annotations

from robots.errors import MissingDependency

INSTALL_COMMAND = "pip install 'curlbot[drake]'"
"""How to install Drake for curlbot (the ``drake`` extra pins a tested version)."""

try:
    import pydrake  # noqa: F401  (the availability check; the modules import what they use)
except ModuleNotFoundError as e:
    if e.name != "pydrake":
        raise
    raise MissingDependency("Drake", INSTALL_COMMAND) from e

__all__ = ["INSTALL_COMMAND"]
