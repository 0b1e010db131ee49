"""The exception hierarchy of curlbot.

Every error curlbot raises on purpose derives from :class:`CurlbotError`, so a caller can catch
the whole family with one clause. Subclasses carry the data needed to debug the failure as
attributes, not only in the message.
"""

from __future__ import annotations

from typing import Any

__all__ = [
    "CurlbotError",
    "InvalidParameter",
    "InfeasibleThrow",
    "UnreachableTarget",
    "OverlappingStones",
    "PlanningFailed",
    "RetimingFailed",
    "UnsupportedJoint",
    "ModelLoadError",
    "PlanFileError",
    "EventLimitExceeded",
]


class CurlbotError(Exception):
    """Root of every error curlbot raises on purpose."""


class InvalidParameter(CurlbotError, ValueError):
    """A parameter is outside its valid range.

    Attributes:
        name: Name of the parameter (a dataclass field or a function argument).
        value: The value that was given.
        bound: Human-readable statement of the bound it violates, e.g. ``"> 0"``.
    """

    def __init__(self, name: str, value: Any, bound: str, detail: str = "") -> None:
        self.name = name
        self.value = value
        self.bound = bound
        message = f"{name} = {value!r} is invalid: expected {bound}"
        if detail:
            message += f" ({detail})"
        super().__init__(message)


class UnreachableTarget(CurlbotError, ValueError):
    """An inverse stone model has no solution for the requested geometry.

    Attributes:
        reason: Short machine-readable reason, e.g. ``"no_contact_geometry"``, ``"blocked"``.
    """

    def __init__(self, reason: str, message: str) -> None:
        self.reason = reason
        super().__init__(message)


class OverlappingStones(CurlbotError, ValueError):
    """Two stones of an initial layout overlap.

    Attributes:
        i, j: Indices of the two stones in the layout.
        distance_m: Distance between their centres in [m].
        minimum_m: Smallest allowed distance (two stone radii) in [m].
    """

    def __init__(self, i: int, j: int, distance_m: float, minimum_m: float) -> None:
        self.i, self.j = i, j
        self.distance_m = distance_m
        self.minimum_m = minimum_m
        super().__init__(
            f"stones {i} and {j} overlap: centre distance {distance_m:.6g} m "
            f"< two radii {minimum_m:.6g} m"
        )


class InfeasibleThrow(CurlbotError, ValueError):
    """A throw violates a necessary condition of the robot or the sheet.

    Attributes:
        bound: Name of the violated bound, e.g. ``"wheel_speed"``.
        value: The value the throw needs.
        limit: The limit it exceeds.
        detail: What the numbers are (may be empty).
    """

    def __init__(self, bound: str, value: float, limit: float, detail: str = "") -> None:
        self.bound = bound
        self.value = value
        self.limit = limit
        self.detail = detail
        message = f"infeasible throw: {bound} needs {value:.6g}, limit is {limit:.6g}"
        if detail:
            message += f" ({detail})"
        super().__init__(message)


class PlanningFailed(CurlbotError, RuntimeError):
    """The trajectory optimiser did not converge.

    Attributes:
        stats: The solver's statistics dictionary.
    """

    def __init__(self, message: str, stats: dict | None = None) -> None:
        self.stats = dict(stats or {})
        super().__init__(message)


class RetimingFailed(CurlbotError, RuntimeError):
    """TOPPRA found no admissible time parameterisation of a path."""


class UnsupportedJoint(CurlbotError, NotImplementedError):
    """A model contains a joint type the CasADi twin does not implement.

    Attributes:
        joint_name: Name of the joint in the model.
        joint_type: Its Pinocchio short name, e.g. ``"JointModelSpherical"``.
    """

    def __init__(self, joint_name: str, joint_type: str) -> None:
        self.joint_name = joint_name
        self.joint_type = joint_type
        super().__init__(f"joint {joint_name!r} has unsupported type {joint_type}")


class ModelLoadError(CurlbotError, RuntimeError):
    """A robot description could not be found or parsed."""


class PlanFileError(CurlbotError, ValueError):
    """A plan file is corrupt, incomplete or of another format version."""


class EventLimitExceeded(CurlbotError, RuntimeError):
    """An event-driven simulation exceeded its cap on events (e.g. endless inelastic impacts).

    Attributes:
        limit: The cap on event steps of one simulation.
        time_s: Simulated time reached in [s].
        lane: Index of the simulation (the throw, in a batch) that reached the cap.
        argument: The argument that sets the cap (``"max_events"``; a stepped simulation's
            is ``"max_steps"``, its cap on time steps).
    """

    def __init__(
        self, limit: int, time_s: float, lane: int = 0, argument: str = "max_events"
    ) -> None:
        self.limit = limit
        self.time_s = time_s
        self.lane = lane
        self.argument = argument
        if argument == "max_events":
            message = (
                f"event limit exceeded: more than {limit} events by t = {time_s:.6g} s in "
                f"simulation {lane}; raise max_events or check for a cluster of inelastic "
                "impacts"
            )
        else:
            message = (
                f"step limit exceeded: simulation {lane} is not at rest after {limit} steps "
                f"(t = {time_s:.6g} s); raise {argument}"
            )
        super().__init__(message)


class IKFailed(CurlbotError, ValueError):
    """Inverse kinematics did not reach a target pose (out of reach or blocked by joint limits).

    Attributes:
        frame: Name of the frame that was to reach the target.
        position_residual_m: Distance in [m] between the frame and the target at the best
            configuration found.
        rotation_residual_rad: Angle in [rad] of the remaining rotation at that configuration.
        iterations: Iterations run over all attempts.
    """

    def __init__(
        self,
        frame: str,
        position_residual_m: float,
        rotation_residual_rad: float,
        iterations: int,
        detail: str = "",
    ) -> None:
        self.frame = frame
        self.position_residual_m = position_residual_m
        self.rotation_residual_rad = rotation_residual_rad
        self.iterations = iterations
        message = (
            f"inverse kinematics failed: {frame!r} stays {position_residual_m:.6g} m and "
            f"{rotation_residual_rad:.6g} rad from the target after {iterations} iterations"
        )
        if detail:
            message += f" ({detail})"
        super().__init__(message)


__all__.append("IKFailed")


class SimulationFailed(CurlbotError, RuntimeError):
    """A physics simulation diverged or broke one of its sanity checks.

    Attributes:
        check: Name of the failed check, e.g. ``"penetration"`` or ``"time_limit"``.
        value: The measured value.
        limit: The bound it violates.
    """

    def __init__(self, check: str, value: float, limit: float, detail: str = "") -> None:
        self.check = check
        self.value = value
        self.limit = limit
        message = f"simulation failed: {check} = {value:.6g}, limit {limit:.6g}"
        if detail:
            message += f" ({detail})"
        super().__init__(message)


__all__.append("SimulationFailed")


class ResourceLimitExceeded(CurlbotError, ValueError):
    """A request would need more time or memory than a stated bound allows.

    Raised before the work starts wherever the cost can be estimated (a batch's memory, a
    search's sample count, a plan's duration), so a careless argument fails in milliseconds
    instead of exhausting the machine.

    Attributes:
        resource: What is bounded, e.g. ``"batch memory"`` or ``"plan duration"``.
        value: The amount the request needs (in ``unit``).
        limit: The bound (in ``unit``).
        unit: Unit of ``value`` and ``limit``, e.g. ``"MB"`` or ``"s"``.
        hint: How to raise the bound or reduce the request.
    """

    def __init__(
        self, resource: str, value: float, limit: float, unit: str, hint: str = ""
    ) -> None:
        self.resource = resource
        self.value = value
        self.limit = limit
        self.unit = unit
        self.hint = hint
        message = f"{resource} {value:.6g} {unit} exceeds the limit of {limit:.6g} {unit}"
        if hint:
            message += f"; {hint}"
        super().__init__(message)


class OutputError(CurlbotError, OSError):
    """An output file cannot be written: its folder is missing or not writable, or it exists
    and overwriting was not asked for.

    Attributes:
        path: The output path.
        reason: Why it cannot be written.
    """

    def __init__(self, path: str, reason: str) -> None:
        self.path = path
        self.reason = reason
        super().__init__(f"cannot write {path!r}: {reason}")


class UsageError(CurlbotError, ValueError):
    """A command-line request that contradicts itself or asks for something impossible, said in
    the user's terms (options and their values, stones numbered as given)."""


class MissingDependency(CurlbotError, ImportError):
    """An optional dependency that a feature needs is not installed.

    Attributes:
        package: The missing package, e.g. ``"Drake"``.
        install: The command that installs it.
    """

    def __init__(self, package: str, install: str) -> None:
        self.package = package
        self.install = install
        super().__init__(f"{package} is not installed; install it with: {install}")


__all__ += ["ResourceLimitExceeded", "OutputError", "UsageError", "MissingDependency"]
