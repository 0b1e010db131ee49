"""Drawing the sheet, stones and paths into a Drake ``Meshcat`` (used by the studio).

Drake is imported inside the functions so ``import sim`` stays fast. Meshcat paths used:
``/sheet/...`` for the ice, lines and house, and whatever the caller gives for stones and paths.
All positions are in the sheet frame S [m]; z is up, the ice surface is z = 0.
"""

from __future__ import annotations

import numpy as np

from sim.drake._eigen import vec
from sim.params import PAPER_SHEET, PAPER_STONE, Sheet, Stone
from sim.plot import TEAM_COLOURS

__all__ = ["TEAM_RGBA", "start_meshcat", "draw_sheet", "draw_stone", "draw_path", "draw_box"]


def _rgba(hex_colour: str) -> tuple[float, float, float, float]:
    red, green, blue = (int(hex_colour[k : k + 2], 16) / 255.0 for k in (1, 3, 5))
    return (red, green, blue, 1.0)


TEAM_RGBA = {team: _rgba(colour) for team, colour in TEAM_COLOURS.items()}
"""Stone colours by team, the same as the sheet plot's (:data:`sim.plot.TEAM_COLOURS`)."""

STONE_HEIGHT_M = 0.11
"""Height of the drawn stone body [m] (a curling stone is about 0.114 m tall)."""


def start_meshcat(host: str = "127.0.0.1", port: int = 0, web_url_pattern: str | None = None):
    """A new Drake ``Meshcat`` server on ``host``; ``port`` 0 takes a free port.

    Args:
        host: Interface to listen on (loopback by default: nothing outside the machine reaches it).
        port: TCP port; 0 lets the system pick a free one.
        web_url_pattern: The URL meshcat reports for itself (e.g. a checking front's address).
    """
    from pydrake.geometry import Meshcat, MeshcatParams

    params = MeshcatParams()
    params.host = host
    params.port = port
    if web_url_pattern is not None:
        params.web_url_pattern = web_url_pattern
    return Meshcat(params)


def _pose(x: float, y: float, z: float, yaw: float = 0.0):
    from pydrake.math import RigidTransform, RotationMatrix

    return RigidTransform(RotationMatrix.MakeZRotation(yaw), vec([x, y, z]))


def _disc(meshcat, path: str, x: float, y: float, radius: float, z: float, rgba) -> None:
    from pydrake.geometry import Cylinder, Rgba
    from pydrake.math import RigidTransform

    meshcat.SetObject(path, Cylinder(radius, 0.002), Rgba(*rgba))
    meshcat.SetTransform(path, RigidTransform(vec([x, y, z])))


def draw_sheet(meshcat, sheet: Sheet = PAPER_SHEET) -> None:
    """Draw the ice (a thin box below z = 0), the start/throw/tee/back lines, the centre line
    and the house rings (at 1, 2/3, 1/3 and 0.1 of the house radius)."""
    from pydrake.geometry import Box, Rgba

    meshcat.SetObject(
        "/sheet/ice", Box(sheet.length_m, sheet.width_m, 0.02), Rgba(0.93, 0.97, 1.0, 1)
    )
    meshcat.SetTransform("/sheet/ice", _pose(sheet.length_m / 2, 0.0, -0.0105))
    cx, cy = sheet.house_center
    rings = (
        (1.0, (0.12, 0.37, 0.75, 1)),
        (2 / 3, (1, 1, 1, 1)),
        (1 / 3, (0.75, 0.22, 0.17, 1)),
        (0.1, (1, 1, 1, 1)),
    )
    for k, (frac, rgba) in enumerate(rings):
        _disc(
            meshcat,
            f"/sheet/house/ring{k}",
            cx,
            cy,
            frac * sheet.house_radius_m,
            0.0005 + 0.0005 * k,
            rgba,
        )
    hw = sheet.half_width_m
    for name, x in (
        ("start", sheet.start_line_m),
        ("throw", sheet.throw_line_m),
        ("tee", sheet.house_center_m),
        ("back", sheet.back_line_m),
    ):
        draw_box(
            meshcat,
            f"/sheet/lines/{name}",
            (x, 0.0, 0.003),
            (0.01, sheet.width_m, 0.002),
            (0.2, 0.2, 0.2, 1),
        )
    draw_box(
        meshcat,
        "/sheet/lines/centre",
        (sheet.length_m / 2, 0.0, 0.003),
        (sheet.length_m, 0.006, 0.002),
        (0.45, 0.45, 0.45, 1),
    )
    for side in (-1, 1):
        draw_box(
            meshcat,
            f"/sheet/lines/side{side:+d}",
            (sheet.length_m / 2, side * hw, 0.01),
            (sheet.length_m, 0.02, 0.02),
            (0.3, 0.3, 0.35, 1),
        )


def draw_box(meshcat, path: str, centre, size, rgba, yaw: float = 0.0) -> None:
    """A box of ``size`` (x, y, z) [m] centred at ``centre`` [m], turned by ``yaw`` [rad]."""
    from pydrake.geometry import Box, Rgba

    meshcat.SetObject(path, Box(*size), Rgba(*rgba))
    x, y, z = centre
    meshcat.SetTransform(path, _pose(x, y, z, yaw))


def draw_stone(
    meshcat,
    path: str,
    xy,
    team: str | None = None,
    stone: Stone = PAPER_STONE,
    visible: bool = True,
) -> None:
    """A stone (cylinder body and a handle) of ``team``'s colour centred at ``xy`` [m]."""
    from pydrake.geometry import Box, Cylinder, Rgba

    meshcat.SetObject(
        f"{path}/body", Cylinder(stone.radius_m, STONE_HEIGHT_M), Rgba(*TEAM_RGBA[team])
    )
    meshcat.SetTransform(f"{path}/body", _pose(0.0, 0.0, STONE_HEIGHT_M / 2))
    meshcat.SetObject(f"{path}/handle", Box(0.12, 0.03, 0.03), Rgba(0.15, 0.15, 0.15, 1))
    meshcat.SetTransform(f"{path}/handle", _pose(0.0, 0.0, STONE_HEIGHT_M + 0.015))
    meshcat.SetTransform(path, _pose(float(xy[0]), float(xy[1]), 0.0))
    meshcat.SetProperty(path, "visible", bool(visible))


def draw_path(
    meshcat,
    path: str,
    xy: np.ndarray,
    rgba=(0.1, 0.1, 0.1, 1.0),
    z: float = 0.004,
    width: float = 2.0,
) -> None:
    """A polyline through the points ``xy`` (N, 2) [m], just above the ice."""
    from pydrake.geometry import Rgba

    xy = np.asarray(xy, dtype=float).reshape(-1, 2)
    if len(xy) < 2:
        xy = np.vstack([xy, xy])
    vertices = np.vstack([xy.T, np.full(len(xy), z)])
    meshcat.SetLine(path, np.asfortranarray(vertices), width, Rgba(*rgba))
