"""The robot's descriptions for Drake's URDF parser, from the files the Pinocchio model uses.

Drake reads the same two URDFs as :mod:`robots.model` (the base in ``robots/assets``, the arm in
the installed ``example-robot-data``), with three changes made to the text in memory:

* The arm's ``.dae`` meshes, which Drake cannot read, are converted once to ``.obj`` with the
  ``assimp`` command of the ``cmeel-assimp`` wheel (installed with ``pin``) into a cache outside
  the repository (``$CURLBOT_CACHE``, else ``$XDG_CACHE_HOME/curlbot``, else ``~/.cache/curlbot``),
  keyed by the hash of each source file; the y-up rotation assimp applies to ``Z_UP`` files is
  undone. Without ``assimp`` the arm has no visual meshes.
* The arm's inline materials, all named ``carbon_fiber`` with different colours, get unique names
  (Drake rejects a material name defined twice). The arm's ``<collision>`` meshes (the same
  ``.dae`` files as its visuals) are taken out of the text and returned as converted ``.obj``
  paths per link, which :mod:`sim.drake.robot` registers as convex collision shapes with the
  robot-stone contact material; its ``<transmission>`` elements are dropped (the scene adds the
  actuators). The joints' velocity limits are returned with their effort limits.
* The base's wheel joints are placed at ``RobotSpec.wheel_contact_points_in_base`` (as the
  Pinocchio model does) and every collision element of the base is removed and returned: the
  scene gives each wheel a sphere of the wheel radius, whose single contact point lies under the
  wheel centre (a cylinder lying on a plane has a line of deepest points, which point contact
  resolves to one jumping end), and registers the chassis box with the robot-stone material.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import sys
import tempfile
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import NamedTuple

from robots.assets import kinova_package_dir, kinova_urdf_path, scout_mini_urdf_path
from robots.errors import ModelLoadError
from robots.params import PAPER_ROBOT, WHEEL_NAMES, RobotSpec

__all__ = ["RobotDescriptions", "robot_descriptions", "cache_dir"]

_PACKAGE_PREFIX = "package://"
_CONVERSION = "assimp-obj-z-up-1"
"""Tag of the conversion recipe, part of the cache key (change it when the recipe changes)."""


class RobotDescriptions(NamedTuple):
    """URDF texts ready for ``Parser.AddModelsFromString(text, "urdf")``.

    Attributes:
        base_urdf: The base, wheel joints at the spec's positions, no collision geometry.
        arm_urdf: The arm, meshes as cached ``.obj`` files (``file://`` URIs), unique materials,
            no collision geometry, no transmissions.
        wheel_radius_m: Radius of the base's wheels in [m] (from the wheel collision cylinders).
        arm_meshes: True if the arm's visuals carry meshes (``assimp`` was found).
        arm_effort_limits_n_m: Effort limit [N m] of each moving arm joint, from its ``<limit>``.
        arm_velocity_limits_rad_s: Velocity limit [rad/s] of each moving arm joint.
        arm_collision_meshes: Per arm link, the ``.obj`` paths of its collision meshes (in the
            link frame; empty without ``assimp``).
        chassis_boxes: The base's chassis collision boxes: (link, (x, y, z) size [m],
            (x, y, z) origin [m]) each.
    """

    base_urdf: str
    arm_urdf: str
    wheel_radius_m: float
    arm_meshes: bool
    arm_effort_limits_n_m: dict[str, float]
    arm_velocity_limits_rad_s: dict[str, float]
    arm_collision_meshes: dict[str, tuple[str, ...]]
    chassis_boxes: tuple[tuple[str, tuple[float, ...], tuple[float, ...]], ...]


def cache_dir() -> Path:
    """Directory of curlbot's generated files: ``$CURLBOT_CACHE`` or the user cache ``curlbot``."""
    root = os.environ.get("CURLBOT_CACHE")
    if root:
        return Path(root)
    xdg = os.environ.get("XDG_CACHE_HOME")
    return (Path(xdg) if xdg else Path.home() / ".cache") / "curlbot"


def _assimp() -> str | None:
    beside = Path(sys.executable).parent / "assimp"
    if beside.is_file() and os.access(beside, os.X_OK):
        return str(beside)
    return shutil.which("assimp")


def _z_up(obj: Path) -> None:
    """Rotate the vertices and normals of ``obj`` from assimp's y-up export back to z-up.

    assimp imports a ``Z_UP`` Collada file into its y-up convention (a rotation of -90 deg about
    x) and bakes that into the exported ``.obj``; (x, y, z) -> (x, -z, y) undoes it, so the
    mesh is in the link frame, as Pinocchio's loader reads the ``.dae``.
    """
    lines = obj.read_text(encoding="utf-8").splitlines()
    for i, line in enumerate(lines):
        if line.startswith(("v ", "vn ")):
            tag, x, y, z = line.split()[:4]
            lines[i] = f"{tag} {x} {-float(z)!r} {y}"
    obj.write_text("\n".join(lines) + "\n", encoding="utf-8")


def _obj_for(dae: Path, assimp: str) -> Path:
    """The cached ``.obj`` conversion of ``dae``, converting it first if needed."""
    source = dae.read_bytes()
    digest = hashlib.sha1(_CONVERSION.encode() + source).hexdigest()[:16]
    target_dir = cache_dir() / "meshes" / f"{dae.stem}-{digest}"
    target = target_dir / f"{dae.stem}.obj"
    if target.is_file():
        return target
    target_dir.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=target_dir) as tmp:
        out = Path(tmp) / target.name
        try:
            subprocess.run(
                [assimp, "export", str(dae), str(out)], check=True, capture_output=True, timeout=120
            )
        except (OSError, subprocess.SubprocessError) as e:
            raise ModelLoadError(f"assimp could not convert {dae} to .obj: {e}") from e
        if not out.is_file():
            raise ModelLoadError(f"assimp wrote no {out.name} for {dae}")
        if b"<up_axis>Z_UP</up_axis>" in source:
            _z_up(out)
        for extra in Path(tmp).iterdir():
            if extra != out:
                os.replace(extra, target_dir / extra.name)
        os.replace(out, target)
    return target


def _resolve_package(uri: str) -> Path:
    if not uri.startswith(_PACKAGE_PREFIX):
        raise ModelLoadError(f"unexpected mesh URI {uri!r} in the arm description")
    return kinova_package_dir() / uri[len(_PACKAGE_PREFIX) :]


class _ArmText(NamedTuple):
    text: str
    meshes: bool
    efforts: dict[str, float]
    velocities: dict[str, float]
    collisions: dict[str, tuple[str, ...]]


def _collision_meshes(link: ET.Element, assimp: str | None) -> tuple[str, ...]:
    """Remove ``link``'s collision elements; their meshes as converted ``.obj`` paths."""
    paths = []
    for collision in link.findall("collision"):
        link.remove(collision)
        mesh = collision.find("geometry/mesh")
        if mesh is None or assimp is None:
            continue
        origin = collision.find("origin")
        if origin is not None and any(
            float(v) != 0.0 for key in ("xyz", "rpy") for v in origin.get(key, "0 0 0").split()
        ):
            raise ModelLoadError(f"collision mesh of {link.get('name')} has an offset origin")
        dae = _resolve_package(mesh.get("filename", ""))
        paths.append(str(_obj_for(dae, assimp)))
    return tuple(paths)


def _arm_text(meshes: bool) -> _ArmText:
    path = kinova_urdf_path()
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as e:
        raise ModelLoadError(f"cannot parse the arm description {path}: {e}") from e
    for transmission in root.findall("transmission"):
        root.remove(transmission)
    assimp = _assimp()
    collisions: dict[str, tuple[str, ...]] = {}
    for link in root.findall("link"):
        found = _collision_meshes(link, assimp)
        if found:
            collisions[str(link.get("name"))] = found
        for k, visual in enumerate(link.findall("visual")):
            material = visual.find("material")
            if material is not None and material.find("color") is not None:
                material.set("name", f"{material.get('name', 'material')}_{link.get('name')}_{k}")
            mesh = visual.find("geometry/mesh")
            if mesh is None:
                continue
            if assimp is None or not meshes:
                link.remove(visual)
                continue
            dae = _resolve_package(mesh.get("filename", ""))
            mesh.set("filename", _obj_for(dae, assimp).as_uri())
    efforts: dict[str, float] = {}
    velocities: dict[str, float] = {}
    for joint in root.findall("joint"):
        limit = joint.find("limit")
        if joint.get("type") not in ("revolute", "continuous") or limit is None:
            continue
        name, effort, speed = joint.get("name"), limit.get("effort"), limit.get("velocity")
        if name is None or effort is None or speed is None:
            raise ModelLoadError(
                f"{path}: a joint's name, effort or velocity limit is missing ({name!r})"
            )
        efforts[name], velocities[name] = float(effort), float(speed)
    text = ET.tostring(root, encoding="unicode")
    return _ArmText(text, assimp is not None and meshes, efforts, velocities, collisions)


def _chassis_boxes(path, root: ET.Element, wheels: set[str]):
    """Remove the collision boxes of the base's links other than ``wheels``; return them."""
    boxes = []
    for link in root.findall("link"):
        name = str(link.get("name"))
        if name in wheels:
            continue
        for collision in link.findall("collision"):
            box = collision.find("geometry/box")
            if box is None:
                raise ModelLoadError(f"{path}: {name}'s collision is not a box")
            origin = collision.find("origin")
            xyz = "0 0 0" if origin is None else origin.get("xyz", "0 0 0")
            if origin is not None and any(float(v) for v in origin.get("rpy", "0 0 0").split()):
                raise ModelLoadError(f"{path}: {name}'s collision box is rotated")
            size = tuple(float(v) for v in box.get("size", "").split())
            if len(size) != 3:
                raise ModelLoadError(f"{path}: {name}'s collision box has no size")
            boxes.append((name, size, tuple(float(v) for v in xyz.split())))
            link.remove(collision)
    return tuple(boxes)


def _base_text(spec: RobotSpec) -> tuple[str, float, tuple]:
    path = scout_mini_urdf_path()
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as e:
        raise ModelLoadError(f"cannot parse the base description {path}: {e}") from e
    links = {link.get("name"): link for link in root.findall("link")}
    joints = {joint.get("name"): joint for joint in root.findall("joint")}
    radii = []
    for name, contact in zip(WHEEL_NAMES, spec.wheel_contact_points_in_base, strict=True):
        link, joint = links.get(f"wheel_{name}"), joints.get(f"wheel_{name}_joint")
        if link is None or joint is None:
            raise ModelLoadError(
                f"{path} has no link 'wheel_{name}' with joint 'wheel_{name}_joint'"
            )
        cylinder = link.find("collision/geometry/cylinder")
        if cylinder is None:
            raise ModelLoadError(f"{path}: wheel_{name} has no collision cylinder (its radius)")
        radius = cylinder.get("radius")
        if radius is None:
            raise ModelLoadError(f"{path}: wheel_{name}'s collision cylinder has no radius")
        radii.append(float(radius))
        for collision in link.findall("collision"):
            link.remove(collision)
        origin = joint.find("origin")
        xyz = None if origin is None else origin.get("xyz")
        if origin is None or xyz is None:
            raise ModelLoadError(f"{path}: wheel_{name}_joint has no origin xyz")
        z = float(xyz.split()[2])
        origin.set("xyz", f"{float(contact[0])!r} {float(contact[1])!r} {z!r}")
    if max(radii) - min(radii) > 1e-12:
        raise ModelLoadError(f"{path}: the four wheels differ in radius: {radii}")
    boxes = _chassis_boxes(path, root, {f"wheel_{name}" for name in WHEEL_NAMES})
    return ET.tostring(root, encoding="unicode"), radii[0], boxes


def robot_descriptions(spec: RobotSpec = PAPER_ROBOT, *, meshes: bool = True) -> RobotDescriptions:
    """The base and arm URDFs prepared for Drake (see the module docstring).

    Args:
        spec: Platform parameters (wheel positions).
        meshes: Reference the arm's visual meshes; False drops them (faster, for runs without
            a viewer). The collision meshes are converted either way.

    Raises:
        ModelLoadError: A description is missing or malformed, or a mesh conversion failed.
    """
    base, radius, boxes = _base_text(spec)
    arm = _arm_text(meshes)
    return RobotDescriptions(
        base,
        arm.text,
        radius,
        arm.meshes,
        arm.efforts,
        arm.velocities,
        arm.collisions,
        boxes,
    )
