"""Parameters of the ice models and the registry that names them.

A stone on curling ice is described here, as in Digital Curling's FCV1 model, by three laws of
its speed ``v`` [m/s] and spin ``w`` [rad/s] (counter-clockwise positive, seen from above):

* the speed falls at ``g * mu(v)`` with ``mu(v) = a / (v + b) + c`` (dimensionless);
* the heading of the velocity turns at ``sgn(w) * k * v**-p`` [rad/s] (the curl), so a stone
  spinning counter-clockwise curls to its left;
* the spin decays at ``sgn(w) * q / max(v, v_min)`` [rad/s^2] and stops at 0, after which the
  stone goes straight.

The paper's ice is the special case ``a = 0``, ``k = 0``; it is kept as its own model
(:class:`PaperIce`), whose friction is the stone's, so that today's results stay exact.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

from robots._validate import non_negative, positive
from robots.errors import InvalidParameter
from sim.params import real

__all__ = ["CurlingIce", "PaperIce", "FCV1_ICE", "ICE_MODELS", "IceModel", "get_ice"]


@dataclass(frozen=True)
class PaperIce:
    """The paper's ice: constant sliding friction (the stone's ``F_s_h``), no curl, no spin.

    Attributes:
        name: Its registry name, ``"paper"`` (a name of a curling ice would label its results
            with an ice they were not simulated on).
    """

    name: str = "paper"

    def __post_init__(self) -> None:
        if self.name != "paper":
            raise InvalidParameter("name", self.name, "'paper' (the paper's ice has one name)")


@dataclass(frozen=True)
class CurlingIce:
    """Speed-dependent friction and a spin-signed curl (the FCV1 family; see module docstring).

    Attributes:
        name: Registry name of the preset.
        friction_a_m_s: ``a`` in ``mu(v) = a / (v + b) + c``, in [m/s].
        friction_b_m_s: ``b`` in [m/s], > 0.
        friction_c: ``c`` (dimensionless).
        curl_gain: ``k`` in the yaw rate ``sgn(w) k v**-p``, in [rad/s (m/s)**p].
        curl_exponent: ``p`` (dimensionless), in [0, 1) so that the heading change to rest is
            finite.
        spin_decay: ``q`` in ``dw/dt = -sgn(w) q / max(v, v_min)``, in [rad/s^2 m/s].
        spin_decay_min_speed_m_s: ``v_min`` in [m/s], > 0.
        gravity_m_s2: ``g`` in [m/s^2].
    """

    name: str
    friction_a_m_s: float
    friction_b_m_s: float
    friction_c: float
    curl_gain: float
    curl_exponent: float
    spin_decay: float
    spin_decay_min_speed_m_s: float
    gravity_m_s2: float = 9.80665

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise InvalidParameter("name", self.name, "a non-empty string")
        for f in fields(self):
            if f.name != "name":
                object.__setattr__(self, f.name, real(f.name, getattr(self, f.name)))
        non_negative("friction_a_m_s", self.friction_a_m_s)
        positive("friction_b_m_s", self.friction_b_m_s)
        non_negative("friction_c", self.friction_c)
        if self.friction_a_m_s == 0.0 and self.friction_c == 0.0:
            raise InvalidParameter("friction_c", self.friction_c, "> 0 when friction_a_m_s = 0")
        non_negative("curl_gain", self.curl_gain)
        if not 0.0 <= self.curl_exponent < 1.0:
            raise InvalidParameter("curl_exponent", self.curl_exponent, "in [0, 1)")
        non_negative("spin_decay", self.spin_decay)
        positive("spin_decay_min_speed_m_s", self.spin_decay_min_speed_m_s)
        positive("gravity_m_s2", self.gravity_m_s2)

    def friction_coefficient(self, speed):
        """``mu(v)`` (dimensionless) at ``speed`` [m/s] >= 0 (scalar or array)."""
        return self.friction_a_m_s / (speed + self.friction_b_m_s) + self.friction_c

    def deceleration(self, speed):
        """``g mu(v)`` in [m/s^2] at ``speed`` [m/s] >= 0."""
        return self.gravity_m_s2 * self.friction_coefficient(speed)


FCV1_ICE = CurlingIce(
    name="fcv1",
    friction_a_m_s=0.00200985,
    friction_b_m_s=0.06385782,
    friction_c=0.00626286,
    curl_gain=0.00820,
    curl_exponent=0.8,
    spin_decay=0.025,
    spin_decay_min_speed_m_s=0.001,
    gravity_m_s2=9.80665,
)
"""Digital Curling's FCV1 ice (Digital Curling 3, ``simulators_simulator_fcv1.cpp``)."""

IceModel = PaperIce | CurlingIce

ICE_MODELS: dict[str, IceModel] = {"paper": PaperIce(), "fcv1": FCV1_ICE}
"""The ice models by name."""


def get_ice(name: str) -> IceModel:
    """The ice model registered as ``name``; ``InvalidParameter`` naming the choices otherwise."""
    if not isinstance(name, str) or name not in ICE_MODELS:
        raise InvalidParameter("ice", name, "one of " + ", ".join(sorted(ICE_MODELS)))
    return ICE_MODELS[name]
