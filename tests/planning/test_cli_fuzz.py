"""Fuzzing the command line: generated arguments for the fast commands (``shot``, ``aim``,
``best``) either succeed with one JSON object or fail with one line ``error: ...`` and exit
status 2, never a traceback, within a bounded time.

The hypothesis profile of the suite is derandomised, so every run tries the same arguments; the
budget (``max_examples``) keeps the file to a few seconds.
"""

from __future__ import annotations

import contextlib
import io
import json
import time
import warnings

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from planning.cli import main

SECONDS_PER_CALL = 20.0
"""Bound on one generated command: the slowest valid one (``best`` with its default grid) takes
about a second here; twenty leaves room for a loaded machine, not for an unbounded loop."""

_numbers = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(-3.0, 12.0),
    st.sampled_from([0.0, -0.0, 1e-300, 1e155, -1e155, 1e308, 2.7, 2.65, 3.3, 9.4, 10.0]),
).map(repr)
_junk = st.one_of(
    st.sampled_from(["", "nan", "inf", "-inf", "1e999", "0x10", "1,2", "1,2,3", ",", "own", "--"]),
    st.text(max_size=12),
)
_value = st.one_of(_numbers, _numbers, _numbers, _junk)  # three numbers to one piece of junk
_team = st.sampled_from(["own", "opp", "OWN", "", "x"])


def _stone(with_team: bool):
    parts = [
        st.one_of(st.floats(-2.0, 12.0).map(repr), _value),
        st.one_of(st.floats(-1.0, 1.0).map(repr), _value),
    ]
    if with_team:
        parts.append(_team)
    return st.tuples(*parts).map(",".join)


def _option(name: str, values):
    """``--name=value``: a value such as ``-1e+155`` would otherwise read as an option."""
    return values.map(lambda v: [f"{name}={v}"])


def _maybe(name: str, values):
    """The option with a value, or nothing (half the time each)."""
    return st.one_of(st.just([]), _option(name, values))


def _stones(with_team: bool):
    return st.lists(_option("--stone", _stone(with_team)), max_size=4)


_shot = st.tuples(
    st.just(["shot"]),
    st.tuples(
        _option("--y0", st.one_of(st.floats(-0.8, 0.8).map(repr), _value)),
        _option("--speed", st.one_of(st.floats(0.0, 3.0).map(repr), _value)),
        _option("--heading", st.one_of(st.floats(-3.2, 3.2).map(repr), _value)),
    ).map(list),
    _stones(False),
)
_aim = st.tuples(
    st.just(["aim"]),
    st.one_of(
        st.tuples(
            st.tuples(st.just("--target"), _numbers, _numbers).map(list),
            _maybe("--y0", _numbers),
        ).map(list),
        st.tuples(
            st.tuples(st.just("--hit"), _numbers, _numbers).map(list),
            st.tuples(st.just("--thrown-goal"), _numbers, _numbers).map(list),
            _option("--struck-travel", _numbers),
        ).map(list),
    ),
    _stones(False),
)
_best = st.tuples(
    st.just(["best"]),
    st.tuples(
        _maybe("--samples", st.one_of(st.integers(-5, 10**9).map(str), _junk)),
        _maybe("--speed-noise", st.one_of(st.floats(0.0, 0.1).map(repr), _numbers)),
        _maybe("--heading-noise", st.one_of(st.floats(0.0, 0.01).map(repr), _numbers)),
        _maybe("--seed", st.one_of(st.integers(-(2**70), 2**70).map(str), _junk)),
        st.sampled_from([[], ["--any-throw"]]),
    ).map(list),
    st.lists(_option("--stone", _stone(True)), min_size=1, max_size=4),
)


def _argv(parts) -> list[str]:
    head, options, stones = parts
    tokens = [token for option in (*options, *stones) for token in option]
    return [*head, *tokens, "--json"]


def _call(argv: list[str]) -> tuple[int, str, str, float]:
    out, err = io.StringIO(), io.StringIO()
    start = time.perf_counter()
    with (
        contextlib.redirect_stdout(out),
        contextlib.redirect_stderr(err),
        warnings.catch_warnings(record=True) as caught,
    ):
        warnings.simplefilter("always")
        try:
            code = main(argv)
        except SystemExit as e:  # argparse: bad usage
            code = e.code
    for w in caught:  # numpy's overflow and invalid-value warnings mean a silent wrong number
        err.write(f"warning: {w.category.__name__}: {w.message}\n")
    return code, out.getvalue(), err.getvalue(), time.perf_counter() - start


def _assert_contract(argv: list[str]) -> None:
    code, out, err, seconds = _call(argv)
    assert seconds <= SECONDS_PER_CALL, f"{argv} took {seconds:.1f} s"
    assert "Traceback" not in err and "warning:" not in err, (argv, err)
    if code == 0:
        result = json.loads(out)  # one JSON object, finite numbers only
        assert isinstance(result, dict)
        assert "NaN" not in out and "Infinity" not in out
    else:
        assert code == 2, (argv, code, err)
        assert out == ""
        errors = [line for line in err.splitlines() if line.startswith("error:")]
        assert len(errors) == 1 and err.rstrip("\n").splitlines()[-1] == errors[0], err


@settings(max_examples=600, suppress_health_check=[HealthCheck.too_slow])
@given(st.one_of(_shot, _aim))
def test_shot_and_aim_arguments_keep_the_contract(parts):
    _assert_contract(_argv(parts))


@settings(max_examples=80, suppress_health_check=[HealthCheck.too_slow])
@given(_best)
def test_best_arguments_keep_the_contract(parts):
    _assert_contract(_argv(parts))
