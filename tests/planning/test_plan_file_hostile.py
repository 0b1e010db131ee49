"""Hostile plan files: every malformed, oversized or implausible file is refused with one
PlanFileError line naming the file, in bounded time and memory; saving is atomic.

Each case here was reproduced against the ``np.load``-based reader, where it ended in a
traceback, a huge allocation, a minutes-long Drake run or a silently accepted bad value.
"""

from __future__ import annotations

import io
import json
import os
import struct
import subprocess
import sys
import textwrap
import time
import zipfile
import zlib
from pathlib import Path

import numpy as np
import pytest
from _drake import DRAKE_MISSING

import planning.plan_file as plan_file
from planning.plan_file import (
    MAX_DURATION_S,
    MAX_META_DEPTH,
    MAX_RELEASE_SPEED_M_S,
    MAX_SAMPLES,
    PlanFile,
    load_plan_file,
    save_plan_file,
)
from robots.errors import InvalidParameter, PlanFileError, ResourceLimitExceeded
from robots.trajectory import ReleaseState, Trajectory

REPO = Path(__file__).resolve().parents[2]


def _trajectory(scale: float = 1.0) -> Trajectory:
    """A small valid trajectory (12 samples over 6 s), its times multiplied by ``scale``."""
    rng = np.random.default_rng(3)
    n = 12
    t = np.concatenate([[0.0], np.cumsum(rng.uniform(0.05, 0.2, n - 1))])
    t *= 6.0 * scale / t[-1]  # 6 s, like a real throw
    return Trajectory(
        t=t,
        base_pose=rng.normal(size=(n, 3)) * 0.1,
        arm_q=rng.normal(size=(n, 6)),
        stone_xy=rng.normal(size=(7, 2)),
        release_time_s=t[6],
        release=ReleaseState(3.3, 0.05, 1.1, 0.02),
        base_velocity=rng.normal(size=(n, 3)),
        arm_dq=rng.normal(size=(n, 6)),
    )


META = {"throw": {"x0": 3.3, "y0": 0.05, "speed": 1.1, "heading": 0.02}, "knots": 50}


def _arrays(trajectory: Trajectory | None = None, meta: dict | None = None) -> dict:
    """The members of a valid plan file, as the format defines them."""
    tr = trajectory or _trajectory()
    r = tr.release
    text = json.dumps(
        {**(META if meta is None else meta), "format": "curlbot-plan", "format_version": 1}
    )
    return {
        "t": tr.t,
        "base_pose": tr.base_pose,
        "arm_q": tr.arm_q,
        "stone_xy": tr.stone_xy,
        "release_time": np.float64(tr.release_time_s),
        "release_state": np.array([r.x_m, r.y_m, r.speed_m_s, r.heading_rad]),
        "meta": np.array(text),
        "base_velocity": tr.base_velocity,
        "arm_dq": tr.arm_dq,
    }


def _savez(path: Path, **changes) -> Path:
    """np.savez a valid plan with some members replaced (None: removed)."""
    arrays = {**_arrays(), **changes}
    np.savez(path, **{k: v for k, v in arrays.items() if v is not None})
    return path


def _npy(array) -> bytes:
    buf = io.BytesIO()
    np.save(buf, np.asanyarray(array), allow_pickle=False)
    return buf.getvalue()


def _npy_lying(descr: str, shape: tuple, data: bytes = b"") -> bytes:
    """An npy member whose header declares ``descr`` and ``shape``, followed by ``data``."""
    buf = io.BytesIO()
    np.lib.format.write_array_header_1_0(
        buf, {"descr": descr, "fortran_order": False, "shape": shape}
    )
    return buf.getvalue() + data


def _raw_zip(entries: list[dict]) -> bytes:
    """A zip archive written field by field, so any field can lie.

    Each entry: ``name``, ``data`` (uncompressed bytes) or ``raw`` (the stored stream) with
    ``crc`` and ``size``; optional ``method`` (0 stored, 8 deflate, anything else as given),
    ``flags`` and ``declared`` (the uncompressed size written in the headers).
    """
    out, central = bytearray(), bytearray()
    for e in entries:
        method, flags = e.get("method", 8), e.get("flags", 0)
        if "raw" in e:
            raw, crc, size = e["raw"], e["crc"], e["size"]
        else:
            data = e["data"]
            crc, size = zlib.crc32(data), len(data)
            if method == 0:
                raw = data
            else:
                c = zlib.compressobj(6, zlib.DEFLATED, -15)
                raw = c.compress(data) + c.flush()
        size = e.get("declared", size)
        name = e["name"].encode()
        offset = len(out)
        common = (method, 0, 0x21, crc, len(raw), size, len(name), 0)
        out += struct.pack("<4s5H3L2H", b"PK\x03\x04", 20, flags, *common) + name + raw
        central += struct.pack(
            "<4s6H3L5H2L", b"PK\x01\x02", 20, 20, flags, *common, 0, 0, 0, 0, offset
        )
        central += name
    n = len(entries)
    end = struct.pack("<4s4H2LH", b"PK\x05\x06", 0, 0, n, n, len(central), len(out), 0)
    return bytes(out + central + end)


def _members(**changes) -> list[dict]:
    """The entries of a valid plan archive for :func:`_raw_zip`, some replaced or extended."""
    entries = {f"{k}.npy": {"name": f"{k}.npy", "data": _npy(v)} for k, v in _arrays().items()}
    for name, entry in changes.items():
        entries[name] = {"name": name, **entry}
    return list(entries.values())


def _refused(path, match: str) -> str:
    """Load ``path``; assert one PlanFileError line naming the file and matching ``match``."""
    with pytest.raises(PlanFileError, match=match) as info:
        load_plan_file(path)
    message = str(info.value)
    assert "\n" not in message
    assert repr(os.fspath(path)) in message
    return message


# --- the eight tracebacks ----------------------------------------------------------------------


def test_bare_npy_file_is_refused(tmp_path):
    """A bare .npy array (np.load returns an ndarray, no context manager) is named as such."""
    path = tmp_path / "plan.npy"
    np.save(path, np.zeros(5))
    _refused(path, r"bare \.npy array, not a plan")


def test_deeply_nested_meta_is_refused(tmp_path):
    """A meta nested 100,000 deep (RecursionError in json.loads) is refused by depth."""
    deep = "[" * 100_000 + "]" * 100_000
    text = '{"format": "curlbot-plan", "format_version": 1, "x": ' + deep + "}"
    _refused(_savez(tmp_path / "p.npz", meta=np.array(text)), f"deeper than {MAX_META_DEPTH}")


def test_meta_at_the_depth_limit_loads(tmp_path):
    """Nesting up to MAX_META_DEPTH (the outer object counts) is accepted, brackets inside
    strings do not count."""
    inner = "[" * (MAX_META_DEPTH - 1) + "]" * (MAX_META_DEPTH - 1)
    text = json.dumps({"format": "curlbot-plan", "format_version": 1, "s": "[[[[" * 50})
    text = text[:-1] + ', "x": ' + inner + "}"
    plan = load_plan_file(_savez(tmp_path / "p.npz", meta=np.array(text)))
    assert plan.meta["s"] == "[[[[" * 50


def test_structured_arm_q_is_refused(tmp_path):
    """A structured-dtype arm_q (TypeError in Trajectory) is refused by its dtype."""
    arm_q = np.zeros(12, dtype=[("q", "<f8", (6,))])
    _refused(_savez(tmp_path / "p.npz", arm_q=arm_q), r"'arm_q' must be float of shape \(N, 6\)")


def test_meta_member_that_is_not_npy_is_refused(tmp_path):
    """A meta.npy member of plain bytes (np.load hands back bytes: AttributeError)."""
    path = tmp_path / "p.npz"
    path.write_bytes(_raw_zip(_members(**{"meta.npy": {"data": b"hello, not npy"}})))
    _refused(path, "member 'meta.npy' is not npy data")


def test_header_declaring_a_huge_shape_is_refused_before_allocating(tmp_path):
    """A member header declaring shape (10**12,) (MemoryError, 7.28 TiB) is refused by the
    sample cap, from the header alone."""
    path = tmp_path / "p.npz"
    member = _npy_lying("<f8", (10**12,), bytes(96))
    path.write_bytes(_raw_zip(_members(**{"t.npy": {"data": member}})))
    _refused(path, f"'t' has 1000000000000 samples; a plan file has at most {MAX_SAMPLES}")


def test_unknown_compression_method_is_refused(tmp_path):
    """Zip compression method 99 (NotImplementedError in zipfile) is refused."""
    path = tmp_path / "p.npz"
    path.write_bytes(_raw_zip(_members(**{"t.npy": {"data": _npy(np.zeros(12)), "method": 99}})))
    _refused(path, "compression method 99")


def test_encrypted_members_are_refused(tmp_path):
    """A member flagged as encrypted (RuntimeError: password required) is refused."""
    path = tmp_path / "p.npz"
    entry = {"data": _npy(_arrays()["arm_q"]), "flags": 0x1}
    path.write_bytes(_raw_zip(_members(**{"arm_q.npy": entry})))
    _refused(path, "'arm_q.npy' is encrypted")


def test_times_scaled_by_1e9_are_refused_at_load(tmp_path):
    """A well-formed plan with its times x 1e9 (25.4 TiB allocated later in Drake) exceeds
    the duration cap at load."""
    path = tmp_path / "p.npz"
    np.savez(path, **_arrays(_trajectory(scale=1e9)))
    _refused(path, f"at most {MAX_DURATION_S:g} s")


def test_drake_execute_refuses_a_long_trajectory_before_building(monkeypatch):
    """execute() refuses a trajectory longer than its cap with ResourceLimitExceeded before it
    builds a scene or allocates a step array (the scene builder here fails the test)."""
    pytest.importorskip("pydrake", reason=DRAKE_MISSING)
    import sim.drake.execute as drake_execute

    def no_scene(*args, **kwargs):
        raise AssertionError("the scene was built")

    monkeypatch.setattr(drake_execute, "build_robot_scene", no_scene)
    start = time.perf_counter()
    with pytest.raises(ResourceLimitExceeded, match="trajectory duration") as info:
        drake_execute.execute(_trajectory(scale=1e9))
    assert info.value.limit == drake_execute.MAX_DURATION_S and info.value.unit == "s"
    # A 100 x stretch (600 s) is also beyond the cap.
    with pytest.raises(ResourceLimitExceeded, match="trajectory duration"):
        drake_execute.execute(_trajectory(scale=100.0))
    assert time.perf_counter() - start < 5.0  # no work beyond the checks (imports aside)


def test_drake_execute_refuses_too_many_steps_before_building(monkeypatch):
    """A short trajectory at a tiny plant step would need more than MAX_STEPS steps: refused
    with the step bound before anything is built."""
    pytest.importorskip("pydrake", reason=DRAKE_MISSING)
    import sim.drake.execute as drake_execute
    from sim.drake.scene import ContactParams

    monkeypatch.setattr(drake_execute, "build_robot_scene", lambda *a, **k: 1 / 0)
    with pytest.raises(ResourceLimitExceeded, match="simulation steps") as info:
        drake_execute.execute(_trajectory(), contact=ContactParams(time_step_s=1e-6))
    assert info.value.limit == drake_execute.MAX_STEPS


# --- caps on duration and samples ---------------------------------------------------------------


def test_plan_stretched_100_times_is_refused_with_the_bound(tmp_path):
    """A valid plan stretched x 100 in time (600 s) is refused, the message stating the
    120 s bound."""
    path = tmp_path / "p.npz"
    np.savez(path, **_arrays(_trajectory(scale=100.0)))
    message = _refused(path, "lasts")
    assert f"{MAX_DURATION_S:g} s" in message


def test_too_many_samples_are_refused(tmp_path):
    """MAX_SAMPLES + 1 samples over 10 s are refused by the sample cap, naming it."""
    n = MAX_SAMPLES + 1
    t = np.linspace(0.0, 10.0, n)
    path = tmp_path / "p.npz"
    _savez(
        path,
        t=t,
        base_pose=np.zeros((n, 3)),
        arm_q=np.zeros((n, 6)),
        base_velocity=None,
        arm_dq=None,
    )
    _refused(path, f"at most {MAX_SAMPLES}")


def test_save_refuses_what_load_would_refuse(tmp_path):
    """save_plan_file does not write a plan beyond the duration cap (which load refuses)."""
    with pytest.raises(PlanFileError, match=f"at most {MAX_DURATION_S:g} s"):
        save_plan_file(tmp_path / "long", _trajectory(scale=100.0), META)
    assert list(tmp_path.iterdir()) == []


# --- silently accepted values -------------------------------------------------------------------


@pytest.mark.parametrize("version", [True, 1.0, "1", None])
def test_format_version_must_be_an_int(tmp_path, version):
    """format_version true (bool == 1 in Python), 1.0, "1" and null are refused."""
    text = json.dumps({"format": "curlbot-plan", "format_version": version})
    _refused(_savez(tmp_path / "p.npz", meta=np.array(text)), "format_version must be an integer")


def test_times_stored_as_strings_are_refused(tmp_path):
    """Times as decimal strings (which float() would convert) are refused by dtype."""
    t = np.array([repr(x) for x in _trajectory().t])
    _refused(_savez(tmp_path / "p.npz", t=t), r"'t' must be float of shape \(N,\), got <U")


def test_complex_joint_angles_are_refused(tmp_path):
    """Complex arm angles (imaginary part dropped with a warning) are refused by dtype."""
    arm_q = _arrays()["arm_q"] + 1e-3j
    _refused(_savez(tmp_path / "p.npz", arm_q=arm_q), "'arm_q' must be float of shape")


@pytest.mark.parametrize(
    "index, value, label",
    [
        (2, 1e300, "release speed"),
        (2, MAX_RELEASE_SPEED_M_S * 1.01, "release speed"),
        (2, -0.1, "release speed"),
        (0, 1e6, "release x"),
        (1, -1e6, "release y"),
        (3, 100.0, "release heading"),
        (2, np.nan, "'release_state' holds NaN or inf"),
        (0, np.inf, "'release_state' holds NaN or inf"),
    ],
)
def test_release_state_out_of_range_is_refused(tmp_path, index, value, label):
    """Release speed in [0, 10] m/s, position within 100 m, heading within 2 pi, all finite."""
    state = _arrays()["release_state"].copy()
    state[index] = value
    _refused(_savez(tmp_path / "p.npz", release_state=state), label)


@pytest.mark.parametrize("key", ["t", "base_pose", "arm_q", "stone_xy", "arm_dq"])
def test_non_finite_arrays_are_refused(tmp_path, key):
    """A NaN in any numeric member is refused, naming the member."""
    a = _arrays()[key].copy()
    a.flat[3] = np.nan
    _refused(_savez(tmp_path / "p.npz", **{key: a}), f"{key!r} holds NaN or inf")


def test_non_finite_or_huge_numbers_in_meta_are_refused(tmp_path):
    """NaN, Infinity, 1e999 (inf as a float) and integers beyond the float range in the meta
    JSON are refused."""
    head = '{"format": "curlbot-plan", "format_version": 1, "x": '
    for value, match in (
        ("NaN", "non-standard JSON constant NaN"),
        ("-Infinity", "non-standard JSON constant -Infinity"),
        ("1e999", "not a finite float"),
        ("9" * 400, "integer beyond the float range"),
    ):
        _refused(_savez(tmp_path / "p.npz", meta=np.array(head + value + "}")), match)


def test_duplicate_meta_keys_are_refused(tmp_path):
    """A meta naming format_version twice is ambiguous and refused."""
    text = '{"format": "curlbot-plan", "format_version": 2, "format_version": 1}'
    _refused(_savez(tmp_path / "p.npz", meta=np.array(text)), "repeats the key 'format_version'")


def test_trajectory_refuses_complex_and_text_arrays():
    """Trajectory itself refuses complex angles and string times instead of converting them."""
    tr = _trajectory()
    fields = dict(
        t=tr.t,
        base_pose=tr.base_pose,
        arm_q=tr.arm_q,
        stone_xy=tr.stone_xy,
        release_time_s=tr.release_time_s,
        release=tr.release,
    )
    with pytest.raises(InvalidParameter, match="arm_q"):
        Trajectory(**{**fields, "arm_q": tr.arm_q + 1e-3j})
    with pytest.raises(InvalidParameter, match="t = "):
        Trajectory(**{**fields, "t": np.array([repr(x) for x in tr.t])})


# --- the zip container --------------------------------------------------------------------------


@pytest.mark.parametrize(
    "content",
    [
        pytest.param(np.random.default_rng(7).bytes(4096), id="random-bytes"),
        pytest.param(b"t,x,y\n0.0,1.0,2.0\n" * 20, id="text"),
        pytest.param(b"", id="empty"),
        pytest.param(b"PK", id="two-bytes"),
    ],
)
def test_non_plan_files_are_named_not_a_curlbot_plan(tmp_path, content):
    """Random bytes, text and an empty file are 'not a curlbot plan file', with no advice to
    load them with pickle."""
    path = tmp_path / "plan.npz"
    path.write_bytes(content)
    message = _refused(path, "not a curlbot plan file|not a zip archive")
    assert "pickle" not in message


def test_dev_zero_pipes_and_folders_are_not_plan_files(tmp_path):
    """/dev/zero (endless zeros), a named pipe (no writer: a plain open() would block) and a
    folder are refused as not regular files, without reading from them."""
    fifo = tmp_path / "pipe.npz"
    if hasattr(os, "mkfifo"):
        os.mkfifo(fifo)
    for path in (Path("/dev/zero"), fifo, tmp_path):
        if path.exists():
            message = _refused(path, "not a regular file")
            assert "not a curlbot plan" in message and "pickle" not in message


def test_unknown_and_duplicate_members_are_refused(tmp_path):
    """Only the format's member names are accepted, each once."""
    path = tmp_path / "p.npz"
    entries = [e for e in _members() if e["name"] != "arm_dq.npy"]
    path.write_bytes(_raw_zip([*entries, {"name": "evil.py", "data": b"import os"}]))
    _refused(path, "unknown member 'evil.py'")
    path.write_bytes(_raw_zip([*entries, {"name": "t.npy", "data": _npy(np.arange(12.0))}]))
    _refused(path, "member 't.npy' twice")


def test_declared_sizes_over_the_caps_are_refused_before_reading(tmp_path):
    """A member declaring more than MAX_MEMBER_BYTES, or members declaring more than
    MAX_TOTAL_BYTES together, are refused from the zip directory alone."""
    path = tmp_path / "p.npz"
    big = plan_file.MAX_MEMBER_BYTES + 1
    path.write_bytes(_raw_zip(_members(**{"t.npy": {"data": b"x", "declared": big}})))
    _refused(path, f"declares {big} bytes")
    each = plan_file.MAX_MEMBER_BYTES
    changes = {
        f"{k}.npy": {"data": b"x", "declared": each} for k in ("t", "arm_q", "arm_dq", "base_pose")
    }
    path.write_bytes(_raw_zip(_members(**changes)))
    _refused(path, "bytes in all")


def test_member_shorter_than_declared_is_refused(tmp_path):
    """A member that decompresses to fewer bytes than its header says is corrupt."""
    path = tmp_path / "p.npz"
    data = _npy(np.zeros(12))
    raw = zlib.compress(data)[2:-4]
    entry = {"raw": raw, "crc": zlib.crc32(data), "size": len(data), "declared": len(data) + 100}
    path.write_bytes(_raw_zip(_members(**{"t.npy": entry})))
    _refused(path, "not a readable plan file")


@pytest.mark.parametrize(
    "header",
    [b"{", b"{'descr': '<f8', 'fortran_order': False, 'shape': (12,)", b"((((" * 300, b"\xff\xfe"],
)
def test_malformed_npy_headers_are_refused(tmp_path, header):
    """Header text numpy's parser chokes on (unclosed, deeply nested, not latin-1 text; the
    first raised tokenize.TokenError, not a ValueError) is refused as malformed."""
    member = b"\x93NUMPY\x01\x00" + len(header).to_bytes(2, "little") + header
    path = tmp_path / "p.npz"
    path.write_bytes(_raw_zip(_members(**{"t.npy": {"data": member}})))
    _refused(path, "member 't.npy' (has a malformed npy header|is not npy data)")


def test_npy_data_length_must_match_its_header(tmp_path):
    """Header shape (12,) with 10 values of data is refused, not padded or read past."""
    path = tmp_path / "p.npz"
    member = _npy_lying("<f8", (12,), bytes(80))
    path.write_bytes(_raw_zip(_members(**{"t.npy": {"data": member}})))
    _refused(path, "holds 80 data bytes but its header declares 96")


def test_a_zip_comment_and_stored_members_are_fine(tmp_path):
    """A valid archive with stored (uncompressed) members and an archive comment loads."""
    path = tmp_path / "p.npz"
    with zipfile.ZipFile(path, "w", zipfile.ZIP_STORED) as z:
        for key, value in _arrays().items():
            z.writestr(f"{key}.npy", _npy(value))
        z.comment = b"made by hand"
    assert isinstance(load_plan_file(path), PlanFile)


# --- the zip bomb, in a fresh process -----------------------------------------------------------

_BOMB_GIB = 1.5
"""Uncompressed size of the bomb in GiB: it compresses to ~1.6 MB (deflate of zeros, ~1030:1)."""


@pytest.fixture(scope="module")
def zip_bomb(tmp_path_factory) -> tuple[Path, Path]:
    """A plan whose t.npy deflates from 1.6 MB to 1.5 GiB of zeros, its header declaring that
    many samples; once with honest sizes, once declaring 8 MiB (a lying zip directory)."""
    folder = tmp_path_factory.mktemp("bomb")
    chunk = bytes(1 << 20)
    chunks = int(_BOMB_GIB * 1024)
    header = _npy_lying("<f8", ((chunks << 20) // 8,))
    c = zlib.compressobj(9, zlib.DEFLATED, -15)
    first = c.compress(header) + c.flush(zlib.Z_FULL_FLUSH)
    block = c.compress(chunk) + c.flush(zlib.Z_FULL_FLUSH)
    raw = first + block * chunks + c.flush()
    crc = zlib.crc32(header)
    for _ in range(chunks):
        crc = zlib.crc32(chunk, crc)
    size = len(header) + (chunks << 20)
    paths = []
    for label, declared in (("honest", size), ("lying", 8 << 20)):
        entry = {"raw": raw, "crc": crc, "size": size, "declared": declared}
        path = folder / f"bomb-{label}.npz"
        path.write_bytes(_raw_zip(_members(**{"t.npy": entry})))
        paths.append(path)
    return paths[0], paths[1]


_PROBE = textwrap.dedent(
    """
    import json, resource, sys, time
    from planning.plan_file import load_plan_file
    from robots.errors import PlanFileError

    def status_kb(field):
        with open("/proc/self/status") as f:
            return next(int(line.split()[1]) for line in f if line.startswith(field + ":"))

    # Fail fast instead of swapping if the reader allocates what the file declares.
    limit = (status_kb("VmSize") << 10) + (1 << 30)
    resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
    try:  # reset the peak RSS (VmHWM) to the current RSS (Linux >= 4.0)
        with open("/proc/self/clear_refs", "w") as f:
            f.write("5")
    except OSError:
        pass  # then the peak of the imports counts too: an upper bound
    before = status_kb("VmRSS")
    start = time.perf_counter()
    try:
        load_plan_file(sys.argv[1])
        outcome = "loaded"
    except PlanFileError as e:
        outcome = "PlanFileError: " + str(e)
    except BaseException as e:
        outcome = type(e).__name__ + ": " + str(e)
    seconds = time.perf_counter() - start
    growth_mb = (status_kb("VmHWM") - before) / 1024
    print(json.dumps({"outcome": outcome, "seconds": seconds, "growth_mb": growth_mb}))
    """
)


def _probe(path: Path) -> dict:
    """Load ``path`` in a fresh interpreter (address space capped at +1 GiB); return the
    outcome, the wall time of the call and its peak RSS growth in MB (peak RSS during the call
    minus the RSS just before it)."""
    done = subprocess.run(
        [sys.executable, "-c", _PROBE, str(path)],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=REPO,
        env={
            **os.environ,
            "PYTHONPATH": os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")]),
        },
    )
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout.strip().splitlines()[-1])


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc for the RSS")
@pytest.mark.parametrize("which", [0, 1], ids=["honest-sizes", "lying-sizes"])
def test_zip_bomb_is_refused_quickly_in_little_memory(zip_bomb, which):
    """The 1.6 MB bomb (1.5 GiB inflated) is refused with a PlanFileError within 1 s and
    100 MB of memory: the honest one from its declared size, the lying one after at most its
    declared 8 MiB are inflated (bounded chunks; zipfile stops at the declared size)."""
    path = zip_bomb[which]
    assert path.stat().st_size < 2_000_000
    result = _probe(path)
    assert result["outcome"].startswith("PlanFileError: "), result
    assert result["seconds"] <= 1.0, result
    assert result["growth_mb"] <= 100.0, result


# --- the API ------------------------------------------------------------------------------------


@pytest.mark.parametrize("path", [None, 3, object()])
def test_load_with_a_non_path_is_a_plan_file_error(path):
    """load_plan_file(None) and other non-paths raise PlanFileError, not TypeError."""
    with pytest.raises(PlanFileError, match="must be a str or os.PathLike"):
        load_plan_file(path)


def test_save_to_a_missing_folder_is_a_plan_file_error(tmp_path):
    """Saving into a folder that does not exist raises PlanFileError (as documented)."""
    target = tmp_path / "no" / "such" / "plan.npz"
    with pytest.raises(PlanFileError, match="does not exist"):
        save_plan_file(target, _trajectory(), META)


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), [float("-inf")]])
def test_save_refuses_non_finite_meta(tmp_path, bad):
    """NaN and inf in meta would be written as non-standard JSON: refused, nothing written."""
    with pytest.raises(PlanFileError, match="not JSON-serialisable"):
        save_plan_file(tmp_path / "plan.npz", _trajectory(), {"x": bad})
    assert list(tmp_path.iterdir()) == []


def test_failed_save_leaves_no_partial_file(tmp_path, monkeypatch):
    """A write that fails half-way leaves neither a partial plan nor a temporary file, and an
    existing plan file untouched."""
    good = save_plan_file(tmp_path / "plan.npz", _trajectory(), META)
    before = Path(good).read_bytes()

    def disk_full(file, **arrays):
        if isinstance(file, str | os.PathLike):
            file = open(file, "wb")  # noqa: SIM115 - left open like a crashed writer
        file.write(b"PK\x03\x04 half a plan")
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(plan_file.np, "savez_compressed", disk_full)
    with pytest.raises(PlanFileError, match="No space left on device"):
        save_plan_file(tmp_path / "plan.npz", _trajectory(), META)
    with pytest.raises(PlanFileError):
        save_plan_file(tmp_path / "new.npz", _trajectory(), META)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["plan.npz"]
    assert Path(good).read_bytes() == before


def test_saved_file_has_ordinary_permissions(tmp_path):
    """The atomically written file gets the mode a plain open() would give it (umask)."""
    umask = os.umask(0o022)
    os.umask(umask)
    path = save_plan_file(tmp_path / "plan", _trajectory(), META)
    assert os.stat(path).st_mode & 0o777 == 0o666 & ~umask


def test_files_written_the_old_way_load_bit_identical(tmp_path):
    """A file written by np.savez_compressed / np.savez with a path (the former writer) loads
    with every array bit-identical."""
    arrays = _arrays()
    for writer in (np.savez_compressed, np.savez):
        path = tmp_path / f"{writer.__name__}.npz"
        writer(str(path), **arrays)
        plan = load_plan_file(path)
        for key in ("t", "base_pose", "arm_q", "stone_xy", "base_velocity", "arm_dq"):
            got = getattr(plan.trajectory, key)
            assert got.dtype == np.float64 and got.tobytes() == arrays[key].tobytes()
        assert plan.trajectory.release_time_s == arrays["release_time"]


def test_other_float_layouts_load_to_the_same_values(tmp_path):
    """Fortran-ordered, big-endian and float32 arrays are real floats too: they load (widened
    to float64) with the same values."""
    arrays = _arrays()
    f32 = arrays["arm_q"].astype(np.float32)
    path = _savez(
        tmp_path / "p.npz",
        base_pose=np.asfortranarray(arrays["base_pose"]),
        arm_dq=arrays["arm_dq"].astype(">f8"),
        arm_q=f32,
    )
    plan = load_plan_file(path)
    assert np.array_equal(plan.trajectory.base_pose, arrays["base_pose"])
    assert np.array_equal(plan.trajectory.arm_dq, arrays["arm_dq"])
    assert np.array_equal(plan.trajectory.arm_q, f32.astype(np.float64))


# --- format version 2: spin, ice, approach -----------------------------------------------------


def _arrays_v2(**meta) -> dict:
    """The members of a valid version 2 plan file: version 1's, the spin, the ice and an
    approach of five samples ending at the push's start."""
    tr = _trajectory()
    arrays = _arrays(tr)
    text = json.dumps({**META, **meta, "format": "curlbot-plan", "format_version": 2})
    rng = np.random.default_rng(5)
    return {
        **arrays,
        "meta": np.array(text),
        "spin": np.float64(0.5),
        "ice": np.array("wcf"),
        "approach_t": tr.t[0] - np.array([2.0, 1.5, 1.0, 0.5, 0.0]),
        "approach_arm_q": rng.normal(size=(5, 6)),
        "approach_arm_dq": rng.normal(size=(5, 6)),
    }


def _savez_v2(path: Path, meta: dict | None = None, **changes) -> Path:
    """np.savez a valid version 2 plan with some members replaced (None: removed)."""
    arrays = {**_arrays_v2(**(meta or {})), **changes}
    np.savez(path, **{k: v for k, v in arrays.items() if v is not None})
    return path


def test_valid_version_2_file_loads(tmp_path):
    """The version 2 members load: the spin, the ice, the approach's samples bit for bit."""
    arrays = _arrays_v2()
    plan = load_plan_file(_savez_v2(tmp_path / "p.npz"))
    assert plan.format_version == 2 and plan.spin_rad_s == 0.5 and plan.ice == "wcf"
    assert plan.approach is not None
    keys = ("approach_t", "approach_arm_q", "approach_arm_dq")
    for key, got in zip(keys, plan.approach, strict=True):
        assert got.tobytes() == arrays[key].tobytes(), key
    without = load_plan_file(
        _savez_v2(tmp_path / "q.npz", approach_t=None, approach_arm_q=None, approach_arm_dq=None)
    )
    assert without.approach is None


_A = 5
_BAD_V2 = {
    "NaN spin": (dict(spin=np.float64(np.nan)), {}, "'spin' holds NaN or inf"),
    "inf spin": (dict(spin=np.float64(-np.inf)), {}, "'spin' holds NaN or inf"),
    "spin beyond 10 rad/s": (
        dict(spin=np.float64(10.001)),
        {},
        r"spin 10.001 rad/s is outside \[-10, 10\] rad/s",
    ),
    "spin below -10 rad/s": (dict(spin=np.float64(-1e300)), {}, "spin -1e.300 rad/s is outside"),
    "spin as a vector": (dict(spin=np.zeros(1)), {}, r"'spin' must be float of shape \(\)"),
    "spin as text": (dict(spin=np.array("0.5")), {}, r"'spin' must be float of shape \(\)"),
    "complex spin": (dict(spin=np.complex128(0.5)), {}, "'spin' must be float"),
    "spin unlike the throw's": (
        {},
        {"throw": {"spin": 0.25}},
        "spin 0.5 rad/s is not the spin 0.25 of its meta's throw",
    ),
    "unknown ice": (dict(ice=np.array("glass")), {}, "the ice 'glass' is none of the known ices"),
    "empty ice name": (dict(ice=np.array("")), {}, "the ice '' is none of the known ices"),
    "long ice name": (dict(ice=np.array("w" * 5000)), {}, "'ice' has 5000 characters; at most 64"),
    "ice as a number": (dict(ice=np.float64(1.0)), {}, "'ice' must be a text string"),
    "ice as a list": (dict(ice=np.array(["wcf"])), {}, "'ice' must be a text string"),
    "ice unlike meta's": (dict(), {"ice": "fcv1"}, "its ice 'wcf' is not its meta's ice"),
    "no spin": (dict(spin=None), {}, "lacks the key.s. spin of format version 2"),
    "no ice": (dict(ice=None), {}, "lacks the key.s. ice of format version 2"),
    "half an approach": (dict(approach_arm_dq=None), {}, "the approach lacks approach_arm_dq"),
    "approach rows disagree": (
        dict(approach_arm_q=np.zeros((_A - 1, 6))),
        {},
        "'approach_arm_q' has 4 rows, 'approach_t' has 5",
    ),
    "approach of one sample": (
        dict(
            approach_t=np.zeros(1),
            approach_arm_q=np.zeros((1, 6)),
            approach_arm_dq=np.zeros((1, 6)),
        ),
        {},
        "'approach_t' has 1 samples; an approach has at least 2",
    ),
    "approach going back in time": (
        dict(approach_t=np.array([-2.0, -1.0, -1.5, -0.5, 0.0])),
        {},
        "'approach_t' is not strictly increasing",
    ),
    "approach ending before the push": (
        dict(approach_t=np.array([-2.0, -1.5, -1.0, -0.5, -1e-6])),
        {},
        "the approach ends at -1e-06 s, not where the push starts",
    ),
    "approach lasting 200 s": (
        dict(approach_t=np.array([-200.0, -1.5, -1.0, -0.5, 0.0])),
        {},
        f"the approach lasts 200 s; a plan file's lasts at most {MAX_DURATION_S:g} s",
    ),
    "NaN in the approach": (
        dict(approach_arm_q=np.full((_A, 6), np.nan)),
        {},
        "'approach_arm_q' holds NaN or inf",
    ),
    "approach of 5 columns": (
        dict(approach_arm_dq=np.zeros((_A, 5))),
        {},
        r"'approach_arm_dq' must be float of shape \(A, 6\)",
    ),
}


@pytest.mark.parametrize("case", sorted(_BAD_V2))
def test_bad_version_2_members_are_refused(tmp_path, case):
    """Every version 2 member is checked: a non-finite, out-of-range or mis-shaped spin, an
    unknown or malformed ice, spin and ice against meta, and the approach's members (all or
    none, rows, times that increase and end at the push's start, finite values)."""
    changes, meta, match = _BAD_V2[case]
    _refused(_savez_v2(tmp_path / "p.npz", meta, **changes), match)


@pytest.mark.parametrize("key", ["spin", "ice", "approach_t"])
def test_version_2_members_in_a_version_1_file_are_refused(tmp_path, key):
    """A version 1 file holding a member of version 2 is refused, naming it."""
    _refused(
        _savez(tmp_path / "p.npz", **{key: _arrays_v2()[key]}),
        f"member '{key}.npy', which format version 1 has not",
    )


def test_approach_declaring_a_huge_shape_is_refused_before_allocating(tmp_path):
    """An approach header declaring more than MAX_APPROACH_SAMPLES rows is refused from the
    header alone."""
    path = tmp_path / "p.npz"
    entries = [
        {"name": f"{k}.npy", "data": _npy(v)}
        for k, v in _arrays_v2().items()
        if k != "approach_arm_q"
    ]
    member = _npy_lying("<f8", (10**9, 6), bytes(96))
    path.write_bytes(_raw_zip([*entries, {"name": "approach_arm_q.npy", "data": member}]))
    cap = plan_file.MAX_APPROACH_SAMPLES
    _refused(path, f"'approach_arm_q' has 1000000000 samples; a plan file has at most {cap}")


def test_ice_header_declaring_a_huge_text_is_refused_before_reading(tmp_path):
    """An ice member declaring 100,000 characters (and holding none) is refused from its
    header, before its data is read."""
    path = tmp_path / "p.npz"
    entries = [{"name": f"{k}.npy", "data": _npy(v)} for k, v in _arrays_v2().items() if k != "ice"]
    member = _npy_lying("<U100000", (), b"")
    path.write_bytes(_raw_zip([*entries, {"name": "ice.npy", "data": member}]))
    _refused(path, "'ice' has 100000 characters; at most 64")
