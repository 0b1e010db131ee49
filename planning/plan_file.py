"""Plan files: a robot trajectory and the parameters it was planned with, as a numpy ``.npz``.

Format version 2 (docs/design.md, section 8). A zip archive (stored or deflated members) of
``.npy`` arrays:

===================  ===========  ========================================================
key                  shape        content
===================  ===========  ========================================================
``t``                (N,)         sample times [s], strictly increasing
``base_pose``        (N, 3)       base x [m], y [m], heading [rad] (unwrapped) in the sheet frame
``arm_q``            (N, 6)       arm joint angles [rad]
``stone_xy``         (M, 2)       held stone centre [m] at the first M samples, up to the release
``release_time``     ()           release time [s] (= ``t[M-1]``)
``release_state``    (4,)         planned stone x [m], y [m], speed [m/s], heading [rad]
``spin``             ()           the throw's spin omega0 [rad/s], ccw positive seen from above,
                                  ``|spin| <=`` :data:`MAX_SPIN_RAD_S`
``ice``              ()           name of the ice the stone glides on (:func:`sim.ice.get_ice`),
                                  at most :data:`MAX_ICE_NAME_CHARS` characters
``meta``             ()           JSON string: ``format``, ``format_version``, and the parameters
``base_velocity``    (N, 3)       optional: d/dt of ``base_pose``
``arm_dq``           (N, 6)       optional: arm joint velocities [rad/s]
``approach_t``       (A,)         optional: times [s] of the arm-only approach to the grasp
                                  before the push, strictly increasing, ending at ``t[0]``
``approach_arm_q``   (A, 6)       with ``approach_t``: its arm joint angles [rad]
``approach_arm_dq``  (A, 6)       with ``approach_t``: its arm joint velocities [rad/s]
===================  ===========  ========================================================

Member ``key`` is stored as ``key.npy``. Numeric arrays are real floating point (float64 as
written; float16/32 of either byte order are read and widened), ``meta`` and ``ice`` are 0-d
unicode arrays. During the approach (:mod:`planning.approach`) the base stands at rest at
``base_pose[0]`` and the hand is open; the push starts where it ends. A plan's ``meta["throw"]``
and ``meta["ice"]``, where present, must agree with ``spin`` and ``ice``.

Version 1 files (without ``spin``, ``ice`` and the approach) are still read: their plans have
spin 0 on the paper's ice and no approach. Only version 2 is written.

Reading trusts nothing in the file. The zip directory, every member and every ``.npy`` header
are checked against the caps below *before* memory is allocated for what they declare: only the
members of the file's version, each once, stored or deflated, unencrypted; decompression runs in
bounded chunks and stops at the declared size; arrays are built with :func:`numpy.frombuffer`
from the bytes read, after their dtype and shape have been checked. Every failure raises
:class:`~robots.errors.PlanFileError` with one line naming the file and the reason. Nothing is
ever unpickled.

Saving writes a temporary file in the destination folder and renames it over the destination
(:func:`os.replace`), so a failed write never leaves a partial plan file behind. A file that the
reader would refuse is not written.

A loaded plan checks itself against the limits of the robot it was planned for:
:meth:`PlanFile.check` gives the :class:`~planning.plan.PlanCheck` of the plan that was saved
(and verifies the approach, if the file has one, against the robot's; see
:mod:`planning._file_check`).
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import os
import re
import secrets
import stat
import struct
import zipfile
import zlib
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

from robots.errors import InvalidParameter, PlanFileError
from robots.trajectory import ReleaseState, Trajectory
from sim.throw import MAX_SPIN_RAD_S as THROW_MAX_SPIN_RAD_S

if TYPE_CHECKING:
    from planning._segments import PlanCheck
    from planning.retime import RetimedSegment

__all__ = [
    "FORMAT",
    "FORMAT_VERSION",
    "READ_VERSIONS",
    "PlanFile",
    "PlanApproach",
    "save_plan_file",
    "load_plan_file",
    "MAX_FILE_BYTES",
    "MAX_MEMBER_BYTES",
    "MAX_TOTAL_BYTES",
    "MAX_SAMPLES",
    "MAX_APPROACH_SAMPLES",
    "MAX_DURATION_S",
    "MAX_START_TIME_S",
    "MAX_META_CHARS",
    "MAX_META_DEPTH",
    "MAX_RELEASE_SPEED_M_S",
    "MAX_POSITION_M",
    "MAX_HEADING_RAD",
    "MAX_SPIN_RAD_S",
    "MAX_ICE_NAME_CHARS",
    "DEFAULT_ICE",
]

FORMAT = "curlbot-plan"
"""Value of ``meta["format"]`` in every plan file."""
FORMAT_VERSION = 2
"""The plan-file format version this module writes."""
READ_VERSIONS = (1, 2)
"""The plan-file format versions this module reads."""
DEFAULT_ICE = "paper"
"""The ice of a plan whose file names none (every version 1 file): the paper's."""

MAX_SAMPLES = 200_000
"""Most samples (rows of ``t``, ``base_pose``, ...) a plan file may hold. Real plans have a few
hundred to a few thousand; this allows 1.6 kHz sampling over :data:`MAX_DURATION_S`."""
MAX_DURATION_S = 120.0
"""Longest plan, ``t[-1] - t[0]``, in [s]. A real throw (push, release, braking, retraction)
lasts 5-10 s; 120 s is twelve times the longest, and keeps a Drake validation at its 2 ms step
to 60,000 steps (about a minute and a half)."""
MAX_START_TIME_S = 1.0
"""Largest ``|t[0]|`` in [s]: plans start at t = 0; a start far from 0 marks shifted or corrupt
times (and a large offset costs precision in the time differences)."""
MAX_META_CHARS = 1 << 18
"""Longest ``meta`` JSON text in characters (262,144). A real one has ~1,500."""
MAX_META_DEPTH = 32
"""Deepest nesting of arrays and objects in ``meta``. A real one nests 3 deep; the bound keeps
the JSON parser and every consumer far from Python's recursion limit."""
MAX_MEMBER_BYTES = 16 << 20
"""Largest decompressed member in bytes (16 MiB): above the largest legal one, ``arm_q`` of
:data:`MAX_SAMPLES` rows (9.6 MB), or ``meta`` of :data:`MAX_META_CHARS` (1 MiB as UTF-32)."""
MAX_TOTAL_BYTES = 48 << 20
"""Largest sum of the decompressed members in bytes (48 MiB): above the 35 MB of a legal file of
:data:`MAX_SAMPLES` rows and the largest meta. A real plan file holds 20-500 KB."""
MAX_FILE_BYTES = 64 << 20
"""Largest plan file on disk in bytes (64 MiB): its members stored uncompressed plus the zip
structures stay below this."""
MAX_RELEASE_SPEED_M_S = 10.0
"""Largest release speed in [m/s]. Curling throws leave the hand at 1-4 m/s."""
MAX_POSITION_M = 100.0
"""Largest ``|x|``, ``|y|`` in [m] of the release point, the held stone and the base: over
twice the length of a standard 45.7 m sheet, in any direction from the sheet frame's origin."""
MAX_HEADING_RAD = 2.0 * math.pi
"""Largest ``|heading|`` in [rad] of the planned release direction (any direction, either
sign convention)."""
MAX_SPIN_RAD_S = THROW_MAX_SPIN_RAD_S
"""Largest ``|spin|`` in [rad/s] of a plan's throw: :data:`sim.throw.MAX_SPIN_RAD_S` (10 rad/s,
1.6 turns a second; delivered stones turn at 0.2-2 rad/s)."""
MAX_APPROACH_SAMPLES = 20_000
"""Most samples of the approach (``approach_t``, ...). The planned approach has about 300 (0.01 s
apart over 3 s); with it a legal file stays below :data:`MAX_TOTAL_BYTES`."""
MAX_ICE_NAME_CHARS = 64
"""Longest ice name in characters; the registered names (:data:`sim.ice.ICE_MODELS`) have at
most ten."""

_ARM_DOF = 6
_REQUIRED = ("t", "base_pose", "arm_q", "stone_xy", "release_time", "release_state", "meta")
_OPTIONAL = ("base_velocity", "arm_dq")
_APPROACH = ("approach_t", "approach_arm_q", "approach_arm_dq")
_VERSION_MEMBERS: dict[int, tuple[tuple[str, ...], tuple[str, ...]]] = {
    1: (_REQUIRED, _OPTIONAL),
    2: ((*_REQUIRED, "spin", "ice"), (*_OPTIONAL, *_APPROACH)),
}
"""Each version's required and optional members."""
_TEXT = ("meta", "ice")
"""The members that are 0-d unicode arrays; the others are numeric."""
_APPROACH_END_TOL_S = 1e-9
"""Largest distance [s] between the approach's last time and the push's first, ``t[0]``."""
_SHAPES: dict[str, tuple[str | int, ...]] = {
    "t": ("N",),
    "base_pose": ("N", 3),
    "arm_q": ("N", _ARM_DOF),
    "stone_xy": ("M", 2),
    "release_time": (),
    "release_state": (4,),
    "base_velocity": ("N", 3),
    "arm_dq": ("N", _ARM_DOF),
    "spin": (),
    "approach_t": ("A",),
    "approach_arm_q": ("A", _ARM_DOF),
    "approach_arm_dq": ("A", _ARM_DOF),
}
"""Expected shape of each numeric member; a letter is a row count (at most _ROWS[letter])."""
_ROWS = {"N": MAX_SAMPLES, "M": MAX_SAMPLES, "A": MAX_APPROACH_SAMPLES}
_MEMBERS = {
    f"{key}.npy": key
    for required, optional in _VERSION_MEMBERS.values()
    for key in (*required, *optional)
}

_CHUNK_BYTES = 1 << 16
"""Decompressed bytes asked for per read: memory in flight beyond the member's bytes."""
_MAX_DIRECTORY_BYTES = 1 << 16
"""Largest zip central directory (64 KiB); nine plan members take ~600 bytes."""
_MAX_NPY_HEADER_BYTES = 4096
"""Largest ``.npy`` header; numpy writes 128 bytes for every plan member."""
_ZIP_LOCAL = b"PK\x03\x04"
_ZIP_END = b"PK\x05\x06"
_ZIP64_LOCATOR = b"PK\x06\x07"
_ZIP_END_SIZE = 22
_ZIP_FLAG_ENCRYPTED = 0x1
_ZIP_FLAG_STRONG_ENCRYPTION = 0x40
_NPY_MAGIC = b"\x93NUMPY"
_ZIP_ERRORS = (
    zipfile.BadZipFile,
    zipfile.LargeZipFile,
    zlib.error,
    struct.error,
    OSError,
    EOFError,
    ValueError,
    NotImplementedError,
    RuntimeError,
    OverflowError,
)
"""What :mod:`zipfile` raises on malformed archives (all mean: not a readable plan file)."""
_HEADER_ERRORS = (Exception,)
"""What numpy's ``.npy`` header parser may raise on a malformed header: it evaluates the header
text with :mod:`ast` and, failing that, re-tokenizes it (:mod:`tokenize`), so hostile text can
raise ValueError, SyntaxError, tokenize.TokenError, RecursionError, MemoryError and others. The
parser is given at most ``_MAX_NPY_HEADER_BYTES`` of text, and any failure means: not npy."""


class PlanApproach(NamedTuple):
    """The arm-only approach to the grasp before the push, as a plan file holds it: the base at
    rest at the plan's first pose, the hand open (:mod:`planning.approach`).

    Attributes:
        t: Times [s], shape (A,), strictly increasing, ending where the push starts.
        arm_q: Arm joint angles [rad], shape (A, 6): the home first, the grasp last.
        arm_dq: Arm joint velocities [rad/s], shape (A, 6): at rest at both ends.
    """

    t: np.ndarray
    arm_q: np.ndarray
    arm_dq: np.ndarray

    @property
    def duration_s(self) -> float:
        """Its duration in [s]."""
        return float(self.t[-1] - self.t[0])

    @classmethod
    def from_segment(cls, segment: Any, end_s: float = 0.0) -> PlanApproach:
        """The samples of a retimed approach (a :class:`~planning.retime.RetimedSegment`, whose
        times run from 0 to its ``duration_s``), shifted to end at ``end_s`` [s]."""
        t = np.asarray(segment.t, dtype=np.float64)
        duration = float(segment.duration_s)
        return cls(
            float(end_s) - (duration - t),
            np.asarray(segment.q, dtype=np.float64),
            np.asarray(segment.dq, dtype=np.float64),
        )


@dataclass(frozen=True, eq=False)
class PlanFile:
    """The content of a plan file.

    Attributes:
        trajectory: The time series the robot executes, with the planned release.
        meta: The parameters it was planned with (a JSON object; includes ``format_version``).
        spin_rad_s: The throw's spin omega0 [rad/s] (0 for a version 1 file).
        ice: The name of the ice the stone glides on (``"paper"`` for a version 1 file).
        approach: The approach to the grasp before the push, or None if the file has none
            (every version 1 file).
    """

    trajectory: Trajectory
    meta: dict[str, Any]
    spin_rad_s: float = 0.0
    ice: str = DEFAULT_ICE
    approach: PlanApproach | None = None

    @property
    def format_version(self) -> int:
        """The format version of the file it was read from (as its meta says)."""
        return int(self.meta.get("format_version", FORMAT_VERSION))

    def check(self, samples_per_segment: int = 2000) -> PlanCheck:
        """Re-sample the saved plan densely and report its limit ratios, release errors and the
        footprint's margin to the side lines: the :class:`~planning.plan.PlanCheck` that
        :meth:`planning.plan.ThrowPlan.check` gives for the plan that was saved.

        The plan's segments are rebuilt from the samples and ``meta`` (the robot, stone, sheet,
        throw and segment times it was planned with): the push and the braking from their
        samples, the retraction from the robot model (:mod:`planning._file_check`). An approach
        in the file must be the robot's approach from its first sample (rebuilt the same way);
        it is not part of the result, as it is not of ``ThrowPlan.check``.

        Args:
            samples_per_segment: Least number of samples per segment (as for ``ThrowPlan``).

        Raises:
            PlanFileError: if the file lacks what the check needs (the velocities; the throw,
                segments, robot, sheet or stone in ``meta``) or its samples are not the motion
                rebuilt from them. Violated limits are reported in the result, not raised.
        """
        from planning._file_check import check_plan_file

        return check_plan_file(self, samples_per_segment)

    def approach_segment(self) -> RetimedSegment:
        """The file's approach rebuilt from the robot model and checked against its samples:
        a :class:`~planning.retime.RetimedSegment` for :meth:`planning.plan.ThrowPlan.series`,
        ``plot`` and ``to_html``.

        Raises:
            PlanFileError: if the file has no approach, its meta no robot, or its samples are
                not the robot's approach (:mod:`planning._file_check`).
        """
        from planning._file_check import plan_file_approach

        return plan_file_approach(self)

    def save(self, path: str | os.PathLike) -> str:
        """Write this plan (trajectory, meta, spin, ice and approach) to ``path`` in the current
        format version (:func:`save_plan_file`); return the path written."""
        meta = {k: v for k, v in self.meta.items() if k not in ("format", "format_version")}
        return save_plan_file(
            path, self.trajectory, meta, spin=self.spin_rad_s, ice=self.ice, approach=self.approach
        )


class _Refused(Exception):
    """A check failed; ``str(e)`` is the reason. Turned into a PlanFileError naming the file."""


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


def _unreadable(name: str, reason: str) -> PlanFileError:
    return PlanFileError(_one_line(f"{name!r} is not a readable plan file: {reason}"))


def _invalid(name: str, reason: str) -> PlanFileError:
    return PlanFileError(_one_line(f"{name!r} holds an invalid trajectory: {reason}"))


# --- meta ---------------------------------------------------------------------------------------

_JSON_SPECIAL = re.compile(r'[\[\]{}"\\]')


def _json_depth_ok(text: str) -> bool:
    """Whether the nesting of ``[`` and ``{`` in the JSON ``text`` stays within MAX_META_DEPTH.

    A scan over the structural characters only (no recursion), skipping those inside strings.
    Malformed JSON is left for the parser to report.
    """
    depth, in_string, skip = 0, False, -1
    for m in _JSON_SPECIAL.finditer(text):
        i = m.start()
        if i == skip:
            continue
        c = text[i]
        if in_string:
            if c == "\\":
                skip = i + 1
            elif c == '"':
                in_string = False
        elif c == '"':
            in_string = True
        elif c in "[{":
            depth += 1
            if depth > MAX_META_DEPTH:
                return False
        elif c in "]}":
            depth -= 1
    return True


def _reject_constant(token: str) -> Any:
    raise _Refused(f"'meta' holds the non-standard JSON constant {token}")


def _finite_float(token: str) -> float:
    x = float(token)
    if not math.isfinite(x):
        raise _Refused(f"'meta' holds the number {token[:40]}, which is not a finite float")
    return x


def _unique_keys(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in pairs:
        if key in out:
            raise _Refused(f"'meta' repeats the key {key[:60]!r}")
        out[key] = value
    return out


def _check_meta_values(meta: Any) -> None:
    """Every number in ``meta`` converts to a finite float (an iterative walk, no recursion)."""
    stack = [meta]
    while stack:
        value = stack.pop()
        if isinstance(value, dict):
            stack.extend(value.values())
        elif isinstance(value, list):
            stack.extend(value)
        elif isinstance(value, int) and not isinstance(value, bool):
            try:
                float(value)
            except OverflowError:
                raise _Refused("'meta' holds an integer beyond the float range") from None


def _check_meta_text(text: str) -> None:
    """Raise _Refused unless ``text`` is within the size and depth caps."""
    if len(text) > MAX_META_CHARS:
        raise _Refused(f"'meta' has {len(text)} characters; at most {MAX_META_CHARS} allowed")
    if not _json_depth_ok(text):
        raise _Refused(f"'meta' nests deeper than {MAX_META_DEPTH} levels")


def _parse_meta(text: str, name: str) -> dict[str, Any]:
    try:
        _check_meta_text(text)
        try:
            meta = json.loads(
                text,
                parse_constant=_reject_constant,
                parse_float=_finite_float,
                object_pairs_hook=_unique_keys,
            )
        except ValueError as e:
            raise _Refused(f"'meta' is not valid JSON: {e}") from e
        _check_meta_values(meta)
    except _Refused as e:
        raise PlanFileError(_one_line(f"{name!r}: {e}")) from e
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        raise PlanFileError(f"{name!r}: 'meta' does not describe a {FORMAT!r} file")
    version = meta.get("format_version")
    if not isinstance(version, int) or isinstance(version, bool):
        raise PlanFileError(
            f"{name!r}: 'meta' format_version must be an integer, got {json.dumps(version)[:40]}"
        )
    if version not in READ_VERSIONS:
        readable = " and ".join(str(v) for v in READ_VERSIONS)
        raise PlanFileError(
            f"{name!r} has plan format version {version!r}; this curlbot reads versions {readable}"
        )
    return meta


# --- the zip archive ----------------------------------------------------------------------------


def _open(path: Any) -> tuple[str, io.BufferedReader, int]:
    """Open ``path`` for reading without blocking; return its name, the file and its size."""
    try:
        raw = os.fspath(path)
    except TypeError as e:
        raise PlanFileError(
            f"a plan file path must be a str or os.PathLike, got {type(path).__name__}"
        ) from e
    name = os.fsdecode(raw)
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_BINARY", 0)
    try:
        fd = os.open(raw, flags)
    except FileNotFoundError as e:
        raise PlanFileError(f"no plan file at {name!r}") from e
    except (OSError, ValueError) as e:
        reason = getattr(e, "strerror", None) or str(e)
        raise PlanFileError(_one_line(f"{name!r} cannot be opened: {reason}")) from e
    try:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode):
            raise _unreadable(
                name, "it is not a regular file (a folder, device or pipe), so not a curlbot plan"
            )
        if info.st_size > MAX_FILE_BYTES:
            raise _unreadable(
                name, f"it has {info.st_size} bytes; a plan file has at most {MAX_FILE_BYTES}"
            )
        f = os.fdopen(fd, "rb")
    except BaseException:
        os.close(fd)
        raise
    return name, f, info.st_size


def _check_archive(f: io.BufferedReader, size: int, name: str) -> None:
    """Check the file's signature and its end-of-archive record before :mod:`zipfile` reads it.

    The record is located as :mod:`zipfile` locates it; the member count and the directory size
    it declares bound what :class:`zipfile.ZipFile` will parse.
    """
    head = f.read(len(_NPY_MAGIC))
    if not head:
        raise _unreadable(name, "the file is empty, not a curlbot plan file")
    if head == _NPY_MAGIC:
        raise PlanFileError(f"{name!r} is a bare .npy array, not a plan (.npz)")
    if not head.startswith(_ZIP_LOCAL):
        raise _unreadable(name, "it is not a curlbot plan file (not a zip archive)")
    if size < _ZIP_END_SIZE:
        raise _unreadable(name, "it is truncated (no end-of-archive record)")
    f.seek(size - _ZIP_END_SIZE)
    tail = f.read(_ZIP_END_SIZE)
    if tail[:4] == _ZIP_END and tail[-2:] == b"\0\0":
        at, record = size - _ZIP_END_SIZE, tail
    else:
        start = max(size - (1 << 16) - _ZIP_END_SIZE, 0)
        f.seek(start)
        data = f.read()
        i = data.rfind(_ZIP_END)
        record = data[i : i + _ZIP_END_SIZE] if i >= 0 else b""
        if len(record) != _ZIP_END_SIZE:
            raise _unreadable(
                name, "it is truncated or not a zip archive (no end-of-archive record)"
            )
        at = start + i
    _, disk, _, _, count, directory_bytes, _, _ = struct.unpack("<4s4H2LH", record)
    if at >= 20:
        f.seek(at - 20)
        if f.read(4) == _ZIP64_LOCATOR:
            raise _unreadable(name, "it is a zip64 archive; plan files are plain zip archives")
    if disk != 0:
        raise _unreadable(name, "it is part of a multi-volume zip archive")
    if count > len(_MEMBERS):
        raise _unreadable(name, f"it has {count} members; a plan file has at most {len(_MEMBERS)}")
    if directory_bytes > _MAX_DIRECTORY_BYTES:
        raise _unreadable(
            name, f"its zip directory has {directory_bytes} bytes; at most {_MAX_DIRECTORY_BYTES}"
        )
    f.seek(0)


def _check_members(infos: list[zipfile.ZipInfo], name: str) -> None:
    seen: set[str] = set()
    total = 0
    for info in infos:
        member = info.filename
        if member not in _MEMBERS:
            raise _unreadable(name, f"it holds the unknown member {member[:80]!r}")
        if member in seen:
            raise _unreadable(name, f"it holds the member {member!r} twice")
        seen.add(member)
        if info.compress_type not in (zipfile.ZIP_STORED, zipfile.ZIP_DEFLATED):
            raise _unreadable(
                name,
                f"member {member!r} uses zip compression method {info.compress_type}; "
                "plan files are stored or deflated",
            )
        if info.flag_bits & (_ZIP_FLAG_ENCRYPTED | _ZIP_FLAG_STRONG_ENCRYPTION):
            raise _unreadable(name, f"member {member!r} is encrypted")
        if info.file_size > MAX_MEMBER_BYTES:
            raise _unreadable(
                name,
                f"member {member!r} declares {info.file_size} bytes; at most {MAX_MEMBER_BYTES}",
            )
        total += info.file_size
    if total > MAX_TOTAL_BYTES:
        raise _unreadable(
            name, f"its members declare {total} bytes in all; at most {MAX_TOTAL_BYTES}"
        )


def _read_member(archive: zipfile.ZipFile, info: zipfile.ZipInfo) -> bytearray:
    """The member's bytes, read in bounded chunks, never more than it declares."""
    limit = info.file_size
    data = bytearray()
    with archive.open(info) as member:
        while len(data) <= limit:
            chunk = member.read(min(_CHUNK_BYTES, limit + 1 - len(data)))
            if not chunk:
                break
            data += chunk
    if len(data) != limit:
        raise _Refused(f"member {info.filename!r} holds {len(data)} bytes but declares {limit}")
    return data


def _read_members(path: Any) -> tuple[str, dict[str, bytearray]]:
    name, f, size = _open(path)
    with f:
        _check_archive(f, size, name)
        try:
            with zipfile.ZipFile(f) as archive:
                infos = archive.infolist()
                _check_members(infos, name)
                return name, {_MEMBERS[i.filename]: _read_member(archive, i) for i in infos}
        except PlanFileError:
            raise
        except _Refused as e:
            raise _unreadable(name, str(e)) from e
        except _ZIP_ERRORS as e:
            raise _unreadable(name, f"{type(e).__name__}: {e}") from e


# --- npy members --------------------------------------------------------------------------------


def _shape_text(spec: tuple[str | int, ...]) -> str:
    return "(" + ", ".join(str(d) for d in spec) + ("," if len(spec) == 1 else "") + ")"


def _npy_header(data: bytearray, key: str) -> tuple[tuple[int, ...], bool, np.dtype, int]:
    """Parse the ``.npy`` header at the start of ``data``: shape, Fortran order, dtype, offset."""
    fp = io.BytesIO(bytes(data[: _MAX_NPY_HEADER_BYTES + 16]))
    try:
        version = np.lib.format.read_magic(fp)
    except _HEADER_ERRORS as e:
        raise _Refused(f"member '{key}.npy' is not npy data") from e
    readers = {
        (1, 0): np.lib.format.read_array_header_1_0,
        (2, 0): np.lib.format.read_array_header_2_0,
    }
    if version not in readers:
        raise _Refused(f"member '{key}.npy' has npy format version {version}; plans use 1.0 or 2.0")
    try:
        shape, fortran, dtype = readers[version](fp, max_header_size=_MAX_NPY_HEADER_BYTES)
    except _HEADER_ERRORS as e:
        raise _Refused(f"member '{key}.npy' has a malformed npy header: {e}") from e
    if not all(isinstance(d, int) and not isinstance(d, bool) and d >= 0 for d in shape):
        raise _Refused(f"member '{key}.npy' declares the shape {shape}")
    return tuple(shape), bool(fortran), dtype, fp.tell()


def _numeric(data: bytearray, key: str, name: str) -> np.ndarray:
    """Build member ``key``'s float64 array after checking its header against the caps."""
    try:
        shape, fortran, dtype, offset = _npy_header(data, key)
    except _Refused as e:
        raise _unreadable(name, str(e)) from e
    if dtype.hasobject:
        raise _unreadable(name, f"member '{key}.npy' holds pickled Python objects")
    spec = _SHAPES[key]
    real_float = (
        dtype.kind == "f"
        and dtype.itemsize <= 8
        and dtype.fields is None
        and dtype.subdtype is None
    )
    ok = real_float and len(shape) == len(spec)
    ok = ok and all(d == s for d, s in zip(shape, spec, strict=False) if isinstance(s, int))
    if not ok:
        raise _invalid(
            name, f"{key!r} must be float of shape {_shape_text(spec)}, got {dtype.str} {shape}"
        )
    if spec and isinstance(spec[0], str) and shape[0] > _ROWS[spec[0]]:
        raise _invalid(
            name, f"{key!r} has {shape[0]} samples; a plan file has at most {_ROWS[spec[0]]}"
        )
    count = math.prod(shape)
    if count * dtype.itemsize != len(data) - offset:
        raise _unreadable(
            name,
            f"member '{key}.npy' holds {len(data) - offset} data bytes but its header declares "
            f"{count * dtype.itemsize}",
        )
    a = np.frombuffer(data, dtype=dtype, count=count, offset=offset)
    a = a.reshape(shape[::-1]).T if fortran else a.reshape(shape)
    a = a.astype(np.float64, copy=False)
    if not np.all(np.isfinite(a)):
        raise _invalid(name, f"{key!r} holds NaN or inf")
    return a


def _text(data: bytearray, key: str, name: str, max_chars: int) -> str:
    """The 0-d unicode array of member ``key`` as text, after checking its header."""
    try:
        shape, _, dtype, offset = _npy_header(data, key)
    except _Refused as e:
        raise _unreadable(name, str(e)) from e
    what = "a JSON string" if key == "meta" else "a text string"
    if shape != () or dtype.kind != "U" or dtype.fields is not None:
        raise PlanFileError(f"{name!r}: {key!r} must be {what}, got {dtype.str} {shape}")
    if dtype.itemsize > 4 * max_chars:
        raise PlanFileError(
            f"{name!r}: {key!r} has {dtype.itemsize // 4} characters; at most {max_chars}"
        )
    if len(data) - offset != dtype.itemsize:
        raise _unreadable(
            name,
            f"member '{key}.npy' holds {len(data) - offset} data bytes but its header declares "
            f"{dtype.itemsize}",
        )
    codec = "utf-32-be" if dtype.byteorder == ">" else "utf-32-le"
    try:
        return bytes(data[offset:]).decode(codec).rstrip("\0")
    except UnicodeDecodeError as e:
        raise PlanFileError(f"{name!r}: {key!r} is not valid unicode text") from e


# --- content ------------------------------------------------------------------------------------


def _check_content(arrays: Mapping[str, np.ndarray], name: str) -> None:
    """Range checks on finite float arrays of the right shapes, beyond what Trajectory checks."""
    t = arrays["t"]
    n = t.shape[0]
    for key in ("base_pose", "arm_q", "base_velocity", "arm_dq"):
        if key in arrays and arrays[key].shape[0] != n:
            raise _invalid(name, f"{key!r} has {arrays[key].shape[0]} rows, 't' has {n}")
    if n < 2:
        raise _invalid(name, f"'t' has {n} samples; a plan has at least 2")
    if np.any(np.diff(t) <= 0.0):
        raise _invalid(name, "'t' is not strictly increasing")
    duration = float(t[-1] - t[0])
    if duration > MAX_DURATION_S:
        raise _invalid(
            name, f"the plan lasts {duration:.6g} s; a plan file lasts at most {MAX_DURATION_S:g} s"
        )
    if abs(t[0]) > MAX_START_TIME_S:
        raise _invalid(
            name, f"'t' starts at {t[0]:.6g} s; plans start within {MAX_START_TIME_S:g} s of 0"
        )
    for key, columns in (("base_pose", slice(0, 2)), ("stone_xy", slice(0, 2))):
        extent = float(np.max(np.abs(arrays[key][:, columns]), initial=0.0))
        if extent > MAX_POSITION_M:
            raise _invalid(
                name,
                f"{key!r} reaches {extent:.6g} m from the origin; at most {MAX_POSITION_M:g} m",
            )
    x, y, speed, heading = (float(v) for v in arrays["release_state"])
    bounds = (
        ("release x", x, -MAX_POSITION_M, MAX_POSITION_M, "m"),
        ("release y", y, -MAX_POSITION_M, MAX_POSITION_M, "m"),
        ("release speed", speed, 0.0, MAX_RELEASE_SPEED_M_S, "m/s"),
        ("release heading", heading, -MAX_HEADING_RAD, MAX_HEADING_RAD, "rad"),
    )
    for label, value, low, high, unit in bounds:
        if not low <= value <= high:
            raise _invalid(
                name, f"{label} {value:.6g} {unit} is outside [{low:g}, {high:g}] {unit}"
            )
    _check_approach(arrays, name)


def _check_approach(arrays: Mapping[str, np.ndarray], name: str) -> None:
    """The approach's members: all or none, rows that agree, times that end at ``t[0]``."""
    present = [key for key in _APPROACH if key in arrays]
    if not present:
        return
    if len(present) != len(_APPROACH):
        missing = ", ".join(key for key in _APPROACH if key not in arrays)
        raise _invalid(name, f"the approach lacks {missing} (it has {', '.join(present)})")
    ta = arrays["approach_t"]
    for key in _APPROACH[1:]:
        if arrays[key].shape[0] != ta.shape[0]:
            raise _invalid(
                name, f"{key!r} has {arrays[key].shape[0]} rows, 'approach_t' has {ta.shape[0]}"
            )
    if ta.shape[0] < 2:
        raise _invalid(name, f"'approach_t' has {ta.shape[0]} samples; an approach has at least 2")
    if np.any(np.diff(ta) <= 0.0):
        raise _invalid(name, "'approach_t' is not strictly increasing")
    duration = float(ta[-1] - ta[0])
    if duration > MAX_DURATION_S:
        raise _invalid(
            name,
            f"the approach lasts {duration:.6g} s; a plan file's lasts at most "
            f"{MAX_DURATION_S:g} s",
        )
    end, start = float(ta[-1]), float(arrays["t"][0])
    if abs(end - start) > _APPROACH_END_TOL_S:
        raise _invalid(
            name,
            f"the approach ends at {end:.9g} s, not where the push starts ('t' starts at "
            f"{start:.9g} s)",
        )


def _throw_spin(meta: Mapping[str, Any]) -> float | None:
    """``meta["throw"]["spin"]`` if it is a number, else None."""
    throw = meta.get("throw")
    spin = throw.get("spin") if isinstance(throw, dict) else None
    if isinstance(spin, int | float) and not isinstance(spin, bool):
        return float(spin)
    return None


def _check_throw_members(spin: float, ice: str, meta: Mapping[str, Any]) -> None:
    """Raise _Refused unless ``spin`` and ``ice`` are in range and agree with ``meta``."""
    if not -MAX_SPIN_RAD_S <= spin <= MAX_SPIN_RAD_S:
        raise _Refused(
            f"spin {spin:.6g} rad/s is outside [{-MAX_SPIN_RAD_S:g}, {MAX_SPIN_RAD_S:g}] rad/s"
        )
    if len(ice) > MAX_ICE_NAME_CHARS:
        raise _Refused(f"'ice' has {len(ice)} characters; at most {MAX_ICE_NAME_CHARS}")
    from sim.ice import ICE_MODELS

    if ice not in ICE_MODELS:
        raise _Refused(
            f"the ice {ice[:MAX_ICE_NAME_CHARS]!r} is none of the known ices "
            f"({', '.join(sorted(ICE_MODELS))})"
        )
    planned = _throw_spin(meta)
    if planned is not None and planned != spin:
        raise _Refused(f"spin {spin!r} rad/s is not the spin {planned!r} of its meta's throw")
    if "ice" in meta and meta["ice"] != ice:
        raise _Refused(
            f"its ice {ice!r} is not its meta's ice {json.dumps(meta['ice'])[:MAX_ICE_NAME_CHARS]}"
        )


def _approach(arrays: Mapping[str, np.ndarray]) -> PlanApproach | None:
    if "approach_t" not in arrays:
        return None
    return PlanApproach(arrays["approach_t"], arrays["approach_arm_q"], arrays["approach_arm_dq"])


def _trajectory(arrays: Mapping[str, np.ndarray], name: str) -> Trajectory:
    x, y, speed, heading = (float(v) for v in arrays["release_state"])
    try:
        return Trajectory(
            t=arrays["t"],
            base_pose=arrays["base_pose"],
            arm_q=arrays["arm_q"],
            stone_xy=arrays["stone_xy"],
            release_time_s=float(arrays["release_time"]),
            release=ReleaseState(x, y, speed, heading),
            base_velocity=arrays.get("base_velocity"),
            arm_dq=arrays.get("arm_dq"),
        )
    except InvalidParameter as e:
        raise _invalid(name, str(e)) from e


# --- public API ---------------------------------------------------------------------------------


def save_plan_file(
    path: str | os.PathLike,
    trajectory: Trajectory,
    meta: dict[str, Any],
    *,
    spin: float | None = None,
    ice: str | None = None,
    approach: PlanApproach | RetimedSegment | None = None,
) -> str:
    """Write ``trajectory`` and ``meta`` to ``path`` (``.npz`` appended if missing), format
    version :data:`FORMAT_VERSION`.

    The file appears complete or not at all: it is written to a temporary file in the same
    folder, which then replaces ``path``.

    Args:
        path: Destination file name.
        trajectory: A trajectory with six arm joints, within the caps of this module.
        meta: JSON-serialisable planning parameters (finite numbers only); ``format`` and
            ``format_version`` are set.
        spin: The throw's spin omega0 [rad/s]; default ``meta["throw"]["spin"]``, else 0.
        ice: The ice's name (:func:`sim.ice.get_ice`); default ``meta["ice"]``, else
            ``"paper"``.
        approach: The approach before the push: its samples, or the retimed segment of
            :func:`planning.approach.approach_segment` (times from 0), placed to end at
            ``trajectory.t[0]``; None (the default) writes none.

    Returns:
        The path written.

    Raises:
        PlanFileError: if the trajectory does not have six arm joints or exceeds a cap,
            ``meta`` is not JSON (or holds NaN or inf, or exceeds a cap), the spin, ice or
            approach is invalid or disagrees with ``meta``, or the file cannot be written
            (e.g. its folder does not exist).
    """
    try:
        path = os.fsdecode(os.fspath(path))
    except TypeError as e:
        raise PlanFileError(
            f"a plan file path must be a str or os.PathLike, got {type(path).__name__}"
        ) from e
    if not path.endswith(".npz"):
        path += ".npz"
    if trajectory.n_arm_joints != _ARM_DOF:
        raise PlanFileError(f"a plan has {_ARM_DOF} arm joints, got {trajectory.n_arm_joints}")
    if not isinstance(meta, Mapping):
        raise PlanFileError(f"meta must be a mapping, got {type(meta).__name__}")
    try:
        text = json.dumps(
            {**meta, "format": FORMAT, "format_version": FORMAT_VERSION}, allow_nan=False
        )
    except (TypeError, ValueError, RecursionError) as e:
        raise PlanFileError(_one_line(f"meta is not JSON-serialisable: {e}")) from e
    parsed = _parse_meta(text, path)
    arrays = _arrays_to_save(trajectory, text)
    arrays.update(_throw_members(path, parsed, spin, ice))
    if approach is not None:
        if not isinstance(approach, PlanApproach):
            approach = PlanApproach.from_segment(approach, float(trajectory.t[0]))
        for key, values in zip(_APPROACH, approach, strict=True):
            arrays[key] = np.asarray(values, dtype=np.float64)
    for key, cap in (("t", MAX_SAMPLES), ("approach_t", MAX_APPROACH_SAMPLES)):
        if key in arrays and arrays[key].shape[0] > cap:
            raise PlanFileError(
                f"{path!r}: {key!r} has {arrays[key].shape[0]} samples; a plan file has at "
                f"most {cap}"
            )
    _check_content(arrays, path)
    _write_atomically(path, arrays)
    return path


def _arrays_to_save(trajectory: Trajectory, meta_text: str) -> dict[str, np.ndarray]:
    r = trajectory.release
    arrays: dict[str, np.ndarray] = {
        "t": trajectory.t,
        "base_pose": trajectory.base_pose,
        "arm_q": trajectory.arm_q,
        "stone_xy": trajectory.stone_xy,
        "release_time": np.array(trajectory.release_time_s, dtype=np.float64),
        "release_state": np.array([r.x_m, r.y_m, r.speed_m_s, r.heading_rad]),
        "meta": np.array(meta_text),
    }
    if trajectory.base_velocity is not None and trajectory.arm_dq is not None:  # both or neither
        arrays["base_velocity"] = trajectory.base_velocity
        arrays["arm_dq"] = trajectory.arm_dq
    return arrays


def _throw_members(
    path: str, meta: Mapping[str, Any], spin: Any, ice: Any
) -> dict[str, np.ndarray]:
    """The ``spin`` and ``ice`` members to write (defaults from ``meta``), checked."""
    if spin is None:
        spin = _throw_spin(meta) or 0.0
    if ice is None:
        ice = meta["ice"] if isinstance(meta.get("ice"), str) else DEFAULT_ICE
    if isinstance(spin, bool) or not isinstance(spin, int | float | np.floating | np.integer):
        raise PlanFileError(f"spin must be a real number [rad/s], got {type(spin).__name__}")
    spin = float(spin)
    if not math.isfinite(spin):
        raise PlanFileError(
            f"spin must be finite, in [-{MAX_SPIN_RAD_S:g}, {MAX_SPIN_RAD_S:g}] rad/s, got {spin!r}"
        )
    if not isinstance(ice, str):
        raise PlanFileError(f"ice must be an ice's name (a str), got {type(ice).__name__}")
    try:
        _check_throw_members(spin, ice, meta)
    except _Refused as e:
        raise PlanFileError(_one_line(f"cannot write {path!r}: {e}")) from e
    return {"spin": np.array(spin, dtype=np.float64), "ice": np.array(ice)}


def _write_atomically(path: str, arrays: dict[str, np.ndarray]) -> None:
    folder = os.path.dirname(path) or "."
    if not os.path.isdir(folder):
        raise PlanFileError(f"cannot write {path!r}: the folder {folder!r} does not exist")
    flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_BINARY", 0)
    for _ in range(100):
        temporary = os.path.join(folder, f".{os.path.basename(path)}.{secrets.token_hex(6)}.tmp")
        try:
            fd = os.open(temporary, flags, 0o666)
            break
        except FileExistsError:
            continue
        except OSError as e:
            raise PlanFileError(_one_line(f"cannot write {path!r}: {e.strerror or e}")) from e
    else:
        raise PlanFileError(f"cannot write {path!r}: no free temporary name in {folder!r}")
    try:
        with os.fdopen(fd, "wb") as f:
            np.savez_compressed(f, allow_pickle=False, **arrays)
            f.flush()
            os.fsync(f.fileno())
        os.replace(temporary, path)
    except BaseException as e:
        with contextlib.suppress(OSError):
            os.unlink(temporary)
        if isinstance(e, OSError):
            raise PlanFileError(_one_line(f"cannot write {path!r}: {e.strerror or e}")) from e
        raise


def load_plan_file(path: str | os.PathLike) -> PlanFile:
    """Read a plan file written by :func:`save_plan_file` (format version 2) or a version 1
    file, trusting nothing in it.

    Raises:
        PlanFileError: if ``path`` is not a path, the file is missing, not a plan file, corrupt,
            exceeds a cap of this module, lacks a member, holds an unknown one (or one its
            version has not), has a wrong dtype or shape, a non-finite value, a value out of its
            physical range (a spin beyond :data:`MAX_SPIN_RAD_S`, an unknown ice), bad meta,
            a spin or ice that its meta contradicts, or another format version. The message is
            one line naming the file.
    """
    name, members = _read_members(path)
    missing = [key for key in _REQUIRED if key not in members]
    if missing:
        raise PlanFileError(f"{name!r} lacks the key(s) {', '.join(missing)}")
    meta = _parse_meta(_text(members.pop("meta"), "meta", name, MAX_META_CHARS), name)
    version = meta["format_version"]
    required, optional = _VERSION_MEMBERS[version]
    for key in members:
        if key not in required and key not in optional:
            raise _unreadable(
                name, f"it holds the member '{key}.npy', which format version {version} has not"
            )
    missing = [key for key in required if key not in members and key != "meta"]
    if missing:
        raise PlanFileError(
            f"{name!r} lacks the key(s) {', '.join(missing)} of format version {version}"
        )
    ice = DEFAULT_ICE
    if "ice" in members:
        ice = _text(members.pop("ice"), "ice", name, MAX_ICE_NAME_CHARS)
    arrays = {key: _numeric(data, key, name) for key, data in members.items()}
    spin = float(arrays.pop("spin", 0.0))
    _check_content(arrays, name)
    try:
        _check_throw_members(spin, ice, meta)
    except _Refused as e:
        raise PlanFileError(_one_line(f"{name!r}: {e}")) from e
    return PlanFile(_trajectory(arrays, name), meta, spin, ice, _approach(arrays))
