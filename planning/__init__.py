"""curlbot's decisions: aiming, the robot's states at the lines (section III), whole-body
trajectory optimisation, TOPPRA retiming, the plan file, best-shot search, the studio, the CLI.

The public names below load their modules on first use, so ``import planning`` (and the CLI's
start-up) does not pay for CasADi, Pinocchio or Drake until they are needed.
"""

from __future__ import annotations

from robots._lazy import lazy_exports
from robots._version import __version__ as __version__

_EXPORTS = {
    "planning.states": (
        "LineState",
        "throw_line_state",
        "start_line_state",
        "stone_start_xy",
        "push_length_m",
    ),
    "planning.feasibility": ("RobotLimits", "PushRequirements", "push_requirements", "check_throw"),
    "planning.optimize": ("OptimizerOptions", "SolverStats", "PushSolution", "PushOptimizer"),
    "planning.retime": ("JointLimits", "LimitRatios", "RetimedSegment", "retime_path"),
    "planning.plan": ("ThrowPlan", "ThrowPlanner", "PlanCheck", "plan_throw"),
    "planning.plan_file": ("PlanFile", "save_plan_file", "load_plan_file", "FORMAT_VERSION"),
    "planning.best": ("SearchOptions", "Candidate", "BestShot", "best_shot"),
    "planning.studio": ("Studio", "StudioState"),
}
__all__, __getattr__, __dir__ = lazy_exports("planning", _EXPORTS, globals())
