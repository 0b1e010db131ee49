"""curlbot's world: the sheet and the stones (Table I), the paper's analytic stone model (section
II), the exact multi-stone simulator, scoring, batch evaluation and drawings.

Heavy engines (Drake, meshcat, matplotlib) are imported inside the functions that use them, so
``import sim`` stays fast.
"""

from robots._version import __version__ as __version__
from sim.batch import BatchResult, simulate_batch
from sim.inverse import HitSolution, aim_draw, aim_hit
from sim.model import (
    Contact,
    GlideEnd,
    SingleCollision,
    collide,
    collides,
    first_contact,
    forward_single_collision,
    glide_end,
)
from sim.multistone import CollisionEvent, OutEvent, SimulationResult, simulate, simulate_throw
from sim.params import GRAVITY, PAPER_SHEET, PAPER_STONE, WCF_SHEET, WCF_STONE, Sheet, Stone
from sim.scoring import Score, score
from sim.throw import Throw

__all__ = [
    "BatchResult",
    "CollisionEvent",
    "Contact",
    "GRAVITY",
    "GlideEnd",
    "HitSolution",
    "OutEvent",
    "PAPER_SHEET",
    "PAPER_STONE",
    "Score",
    "Sheet",
    "SimulationResult",
    "SingleCollision",
    "Stone",
    "Throw",
    "WCF_SHEET",
    "WCF_STONE",
    "aim_draw",
    "aim_hit",
    "collide",
    "collides",
    "first_contact",
    "forward_single_collision",
    "glide_end",
    "score",
    "simulate",
    "simulate_batch",
    "simulate_throw",
]
