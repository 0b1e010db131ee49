"""Fuzzing the plan-file reader with hypothesis-generated hostile files.

The contract under test, for every file: ``load_plan_file`` returns a valid :class:`PlanFile` or
raises :class:`PlanFileError` (one line naming the file), never any other exception, within
:data:`TIME_BOUND_S` and :data:`MEMORY_BOUND_B`; and ``curlbot validate`` on a file the reader
refuses exits with status 2 and one ``error:`` line, without a traceback.

The examples are derandomised (tests/conftest.py) and few, so the file runs in seconds.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import time
import tracemalloc
import zipfile

import numpy as np
import pytest
from _drake import DRAKE_MISSING
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from planning.cli import main
from planning.plan_file import FORMAT, PlanFile, load_plan_file, save_plan_file
from robots.errors import PlanFileError
from robots.trajectory import ReleaseState, Trajectory

TIME_BOUND_S = 2.0
"""Longest load of one fuzzed file [s]. A valid plan of this size loads in ~2 ms; the inputs
are below 100 KB, so anything near a second means work proportional to what a header declares
rather than to the bytes present (the margin absorbs a busy shared machine)."""
MEMORY_BOUND_B = 50 << 20
"""Most memory one load may allocate (tracemalloc peak, 50 MB): the inputs are tiny, so only an
allocation sized from a lying header could come near it."""

N = 12
KNOWN = (
    "t",
    "base_pose",
    "arm_q",
    "stone_xy",
    "release_time",
    "release_state",
    "meta",
    "base_velocity",
    "arm_dq",
    "spin",
    "ice",
    "approach_t",
    "approach_arm_q",
    "approach_arm_dq",
)


def _arrays() -> dict[str, np.ndarray]:
    """The members of a small valid plan (12 samples over 6 s)."""
    rng = np.random.default_rng(11)
    t = np.concatenate([[0.0], np.cumsum(rng.uniform(0.05, 0.2, N - 1))])
    t *= 6.0 / t[-1]
    meta = {"throw": {"x0": 3.3, "speed": 1.1}, "format": FORMAT, "format_version": 1}
    return {
        "t": t,
        "base_pose": rng.normal(size=(N, 3)) * 0.1,
        "arm_q": rng.normal(size=(N, 6)),
        "stone_xy": rng.normal(size=(7, 2)),
        "release_time": np.float64(t[6]),
        "release_state": np.array([3.3, 0.05, 1.1, 0.02]),
        "meta": np.array(json.dumps(meta)),
        "base_velocity": rng.normal(size=(N, 3)),
        "arm_dq": rng.normal(size=(N, 6)),
    }


def _arrays_v2() -> dict[str, np.ndarray]:
    """The members of a small valid version 2 plan: version 1's, spin, ice and an approach."""
    rng = np.random.default_rng(13)
    arrays = _arrays()
    meta = {"throw": {"x0": 3.3, "speed": 1.1, "spin": -1.5}, "format": FORMAT}
    return {
        **arrays,
        "meta": np.array(json.dumps({**meta, "format_version": 2})),
        "spin": np.float64(-1.5),
        "ice": np.array("fcv1"),
        "approach_t": arrays["t"][0] - np.array([1.2, 0.8, 0.4, 0.0]),
        "approach_arm_q": rng.normal(size=(4, 6)),
        "approach_arm_dq": rng.normal(size=(4, 6)),
    }


ARRAYS = _arrays()
ARRAYS_V2 = _arrays_v2()


def _npy(array: np.ndarray, allow_pickle: bool = False) -> bytes:
    buf = io.BytesIO()
    np.save(buf, array, allow_pickle=allow_pickle)
    return buf.getvalue()


def _zip(members: dict[str, bytes], compression: int = zipfile.ZIP_DEFLATED) -> bytes:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", compression) as z:
        for name, data in members.items():
            z.writestr(name, data)
    return buf.getvalue()


VALID_MEMBERS = {f"{k}.npy": _npy(v) for k, v in ARRAYS.items()}
VALID_MEMBERS_V2 = {f"{k}.npy": _npy(v) for k, v in ARRAYS_V2.items()}
MEMBERS_OF = {1: VALID_MEMBERS, 2: VALID_MEMBERS_V2}
"""The valid members of each format version."""
VALID_FILES = {
    "deflated": _zip(VALID_MEMBERS),
    "stored": _zip(VALID_MEMBERS, zipfile.ZIP_STORED),
    "v2 deflated": _zip(VALID_MEMBERS_V2),
    "v2 stored": _zip(VALID_MEMBERS_V2, zipfile.ZIP_STORED),
}


@pytest.fixture(scope="module")
def target(tmp_path_factory):
    """The path every example writes its file to."""
    return tmp_path_factory.mktemp("fuzz") / "plan.npz"


def _contract(path, data: bytes) -> PlanFile | PlanFileError:
    """Write ``data`` to ``path``, load it, and assert the reader's contract; return the outcome.

    Any exception other than PlanFileError propagates and fails the example.
    """
    path.write_bytes(data)
    tracemalloc.start()
    start = time.perf_counter()
    try:
        outcome: PlanFile | PlanFileError = load_plan_file(path)
    except PlanFileError as e:
        outcome = e
    finally:
        elapsed = time.perf_counter() - start
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
    assert elapsed <= TIME_BOUND_S, elapsed
    assert peak <= MEMORY_BOUND_B, peak
    if isinstance(outcome, PlanFileError):
        message = str(outcome)
        assert "\n" not in message and repr(os.fspath(path)) in message
    else:
        _assert_valid(outcome)
    return outcome


def _assert_valid(plan: PlanFile) -> None:
    """What a loaded plan guarantees: a Trajectory (validated on construction) of six finite
    float64 arm joints, a JSON meta of a version it reads (an int, not a bool), a finite spin
    within 10 rad/s, a known ice, and an approach (if any) that ends where the push starts."""
    from sim.ice import ICE_MODELS

    assert isinstance(plan.trajectory, Trajectory)
    tr = plan.trajectory
    assert tr.n_arm_joints == 6
    for a in (tr.t, tr.base_pose, tr.arm_q, tr.stone_xy):
        assert a.dtype == np.float64 and np.all(np.isfinite(a))
    assert plan.meta["format"] == FORMAT
    version = plan.meta["format_version"]
    assert type(version) is int and version in (1, 2)
    assert 0.0 <= tr.release.speed_m_s <= 10.0
    assert isinstance(plan.spin_rad_s, float) and abs(plan.spin_rad_s) <= 10.0
    assert plan.ice in ICE_MODELS
    if version == 1:
        assert plan.spin_rad_s == 0.0 and plan.ice == "paper" and plan.approach is None
    if plan.approach is not None:
        a = plan.approach
        assert a.t.shape[0] >= 2 and a.arm_q.shape == a.arm_dq.shape == (a.t.shape[0], 6)
        assert np.all(np.diff(a.t) > 0.0) and abs(a.t[-1] - tr.t[0]) <= 1e-9
        assert all(np.all(np.isfinite(x)) for x in a)


def _cli_reports_one_error_line(path) -> None:
    """``curlbot validate`` on a refused file: exit status 2, one ``error:`` line, no traceback."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(["validate", str(path)])
    lines = err.getvalue().splitlines()
    assert code == 2
    assert len(lines) == 1 and lines[0].startswith("error: "), lines
    assert "Traceback" not in err.getvalue() and out.getvalue() == ""


# --- byte-level mutations -----------------------------------------------------------------------


@settings(max_examples=150, suppress_health_check=[HealthCheck.too_slow])
@given(
    kind=st.sampled_from(sorted(VALID_FILES)),
    edits=st.lists(st.tuples(st.floats(0.0, 1.0), st.integers(0, 255)), min_size=1, max_size=6),
    cut=st.none() | st.floats(0.0, 1.0),
)
def test_mutated_bytes_meet_the_contract(target, kind, edits, cut):
    """A valid file (deflated or stored) with up to six bytes overwritten at random positions
    and possibly truncated: a PlanFile or one PlanFileError line, in bounded time and memory."""
    data = bytearray(VALID_FILES[kind])
    for where, value in edits:
        data[min(int(where * len(data)), len(data) - 1)] = value
    if cut is not None:
        data = data[: int(cut * len(data))]
    _contract(target, bytes(data))


@settings(max_examples=60)
@given(kind=st.sampled_from(sorted(VALID_FILES)), data=st.data())
def test_truncated_files_are_refused(target, kind, data):
    """Every proper prefix of a valid file is refused (the end-of-archive record is missing or
    points past the data)."""
    whole = VALID_FILES[kind]
    cut = data.draw(st.integers(0, len(whole) - 1), label="length")
    assert isinstance(_contract(target, whole[:cut]), PlanFileError)


# --- members, headers, shapes, dtypes -----------------------------------------------------------

_DESCRS = st.sampled_from(
    ["<f8", ">f8", "<f4", "<f2", "<f16", "<i8", "|b1", "<c16", "<U8", "|S4", "|O", "|V8",
     "<M8[s]", "[('a', '<f8')]", "'<f8'", "<f8)(", "", "<U99999999999999999999"]
)  # fmt: skip
_SHAPES = st.lists(st.integers(-2, 10**13), max_size=4).map(tuple) | st.sampled_from(
    [(N,), (N, 3), (N, 6), (7, 2), (4,), (), (0,), (N + 1, 6)]
)


@st.composite
def _lying_npy(draw) -> bytes:
    """An npy member with any header (dtype, shape, order, version) and any data after it."""
    header = {"descr": draw(_DESCRS), "fortran_order": draw(st.booleans()), "shape": draw(_SHAPES)}
    text = repr(header) if draw(st.booleans()) else draw(st.text(max_size=60))
    text = text.ljust(draw(st.integers(0, 120))) + "\n"
    version = draw(st.sampled_from([(1, 0), (2, 0), (3, 0), (9, 9)]))
    raw = text.encode("latin1", "replace")
    size = len(raw).to_bytes(2 if version[0] == 1 else 4, "little")
    return b"\x93NUMPY" + bytes(version) + size + raw + draw(st.binary(max_size=200))


_ARRAYS = hnp.arrays(
    dtype=st.sampled_from(
        [np.float64, np.float32, np.dtype(">f8"), np.float16, np.complex128, np.int64, np.bool_]
    ),
    shape=st.sampled_from([(N,), (N, 3), (N, 6), (7, 2), (4,), (), (1,), (N - 1, 3)]),
)
_CONTENT = st.one_of(
    _ARRAYS.map(_npy),
    _lying_npy(),
    st.binary(max_size=300),
    st.just(_npy(np.array([{"x": 1}], dtype=object), allow_pickle=True)),
    st.sampled_from(sorted(VALID_MEMBERS.values())),
    st.sampled_from(sorted(VALID_MEMBERS_V2.values())),
)
_NAMES = st.sampled_from([f"{k}.npy" for k in KNOWN]) | st.text(
    st.characters(exclude_categories=("Cs",), exclude_characters="\0"), min_size=1, max_size=12
)  # what zipfile can write as a name: non-empty, no NUL, encodable as UTF-8


@settings(max_examples=150, suppress_health_check=[HealthCheck.too_slow])
@given(
    changes=st.dictionaries(_NAMES, st.none() | _CONTENT, min_size=1, max_size=3),
    compression=st.sampled_from([zipfile.ZIP_STORED, zipfile.ZIP_DEFLATED]),
    velocities=st.booleans(),
    version=st.sampled_from([1, 2]),
)
def test_hostile_members_meet_the_contract(target, changes, compression, velocities, version):
    """Valid members of either version (with or without the optional velocities, so that an
    added member does not always exceed the member count) with some replaced (arrays of any
    shape, values and dtype; forged npy headers; random bytes; pickles), removed or added
    under any name."""
    members = dict(MEMBERS_OF[version])
    if not velocities:
        del members["base_velocity.npy"], members["arm_dq.npy"]
    for name, content in changes.items():
        if content is None:
            members.pop(name, None)
        else:
            members[name] = content
    _contract(target, _zip(members, compression))


# --- meta ---------------------------------------------------------------------------------------

_JSON = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=10),
    lambda inner: (
        st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner, max_size=4)
    ),
    max_leaves=20,
)
_VERSION = st.one_of(
    st.just(1),
    st.just(2),
    st.booleans(),
    st.integers(-3, 3),
    st.floats(),
    st.text(max_size=3),
    st.none(),
)


@st.composite
def _meta_text(draw) -> str:
    """A meta JSON text: an object with format, format_version and extra values, or something
    else (deep nesting, raw text, a non-object)."""
    choice = draw(st.integers(0, 3))
    if choice == 0:
        meta = draw(st.dictionaries(st.text(max_size=8), _JSON, max_size=4))
        meta["format"] = draw(st.sampled_from([FORMAT, FORMAT, "other", 1]))
        meta["format_version"] = draw(_VERSION)
        return json.dumps(meta)
    if choice == 1:
        depth = draw(st.integers(0, 3000))
        open_, close = draw(st.sampled_from([("[", "]"), ('{"a":', "}")]))
        body = open_ * depth + "0" + close * depth
        return f'{{"format": "{FORMAT}", "format_version": 1, "x": {body}}}'
    if choice == 2:
        return draw(st.text(max_size=200))
    return json.dumps(draw(_JSON))


@settings(max_examples=120, suppress_health_check=[HealthCheck.too_slow])
@given(text=_meta_text(), version=st.sampled_from([1, 2]))
def test_hostile_meta_meets_the_contract(target, text, version):
    """Any meta text on the members of either version: refused unless it is a JSON object of
    this format and the members' int version, within the depth cap, with finite numbers only."""
    members = {**MEMBERS_OF[version], "meta.npy": _npy(np.array(text))}
    outcome = _contract(target, _zip(members))
    if isinstance(outcome, PlanFile):
        assert json.loads(text)["format_version"] == version


# --- through the command line -------------------------------------------------------------------


@settings(max_examples=40, suppress_health_check=[HealthCheck.too_slow])
@given(
    data=st.one_of(
        st.binary(max_size=300),
        st.tuples(st.sampled_from(sorted(VALID_FILES)), st.floats(0.0, 0.99)).map(
            lambda kc: VALID_FILES[kc[0]][: int(kc[1] * len(VALID_FILES[kc[0]]))]
        ),
        st.dictionaries(_NAMES, _CONTENT, min_size=1, max_size=3).map(
            lambda changes: _zip({**VALID_MEMBERS, **changes})
        ),
    )
)
def test_cli_reports_refused_files_in_one_line(target, data):
    """``curlbot validate`` on files the reader refuses: status 2 and one ``error:`` line.
    (Files that load would run Drake, which is slow; they are left to the Drake tests.)"""
    if isinstance(_contract(target, data), PlanFileError):
        _cli_reports_one_error_line(target)


def test_cli_on_a_valid_plan_gets_past_loading(tmp_path, monkeypatch):
    """The CLI's refusal above comes from the reader: a valid plan reaches the validator (which
    is replaced here, so that Drake does not run)."""
    pytest.importorskip("pydrake", reason=DRAKE_MISSING)
    import sim.drake.validate

    reached = []

    def fake_validate(trajectory, stones, **kwargs):
        reached.append(trajectory)
        raise PlanFileError("stop before Drake")

    monkeypatch.setattr(sim.drake.validate, "validate", fake_validate)
    tr = Trajectory(
        t=ARRAYS["t"],
        base_pose=ARRAYS["base_pose"],
        arm_q=ARRAYS["arm_q"],
        stone_xy=ARRAYS["stone_xy"],
        release_time_s=float(ARRAYS["release_time"]),
        release=ReleaseState(*ARRAYS["release_state"]),
    )
    path = save_plan_file(tmp_path / "plan", tr, {})
    err = io.StringIO()
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(err):
        code = main(["validate", path])
    assert code == 2 and err.getvalue().splitlines()[-1] == "error: stop before Drake"
    assert len(reached) == 1 and np.array_equal(reached[0].t, ARRAYS["t"])
