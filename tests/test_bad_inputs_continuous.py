"""Every bad input of the continuous front end, the range-sensor world and
the continuous experiment, with the class it raises (from
context_discovery.errors) and the words its message must have."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest
from scipy import sparse

import context_discovery as cd
from context_discovery.errors import (
    CapacityError,
    FitError,
    InvalidParameterError,
    InvalidTypeError,
)
from context_discovery.learning.discretize import ObservationCodebook
from context_discovery.reproduction.continuous import continuous
from context_discovery.reproduction.sweep import sweep
from context_discovery.worlds.sensors import RangeSensorWorld

X = np.random.default_rng(0).normal(size=(50, 3)).astype(np.float32)


def fitted() -> ObservationCodebook:
    return ObservationCodebook(n_codes=4).fit(X)


def with_nan() -> np.ndarray:
    x = X.copy()
    x[7, 2] = np.nan
    return x


BAD_INPUTS: list[tuple[str, Callable[[], object], type[BaseException], str]] = [
    # ------------------------------------------------------------ codebook parameters
    ("n_codes 0", lambda: ObservationCodebook(n_codes=0).fit(X), InvalidParameterError,
     r"n_codes must be an integer in \[1, 4294967296\], got 0"),
    ("n_codes float", lambda: ObservationCodebook(n_codes=8.0).fit(X),  # type: ignore[arg-type]
     InvalidTypeError, r"n_codes must be .*, got float 8.0"),
    ("n_codes str", lambda: ObservationCodebook(n_codes="64").fit(X),  # type: ignore[arg-type]
     InvalidTypeError, r"n_codes must be .*, got str '64'"),
    ("n_codes bool", lambda: ObservationCodebook(n_codes=True).fit(X), InvalidTypeError,
     r"n_codes must be .*, got bool True"),
    ("more codes than rows", lambda: ObservationCodebook(n_codes=51).fit(X), FitError,
     r"n_codes=51 needs at least as many observations, got 50"),
    ("batch_size 0", lambda: ObservationCodebook(batch_size=0).fit(X), InvalidParameterError,
     r"batch_size must be a positive integer, got 0"),
    ("max_samples 0", lambda: ObservationCodebook(max_samples=0).fit(X), InvalidParameterError,
     r"max_samples must be a positive integer, got 0"),
    ("max_samples float", lambda: ObservationCodebook(max_samples=1e5).fit(X),  # type: ignore[arg-type]
     InvalidTypeError, r"max_samples must be a positive integer, got float"),
    ("random_state negative", lambda: ObservationCodebook(random_state=-1).fit(X),
     InvalidParameterError, r"random_state must be an integer in \[0, 4294967295\], got -1"),
    ("random_state str", lambda: ObservationCodebook(random_state="0").fit(X), InvalidTypeError,
     r"random_state must be None, an integer or a numpy.random.RandomState, got str"),
    # ------------------------------------------------------------ codebook input
    ("1-D observations", lambda: ObservationCodebook().fit(X[:, 0]), InvalidParameterError,
     r"observations must be 2-D, got shape \(50,\)"),
    ("3-D observations", lambda: ObservationCodebook().fit(X[None]), InvalidParameterError,
     r"observations must be 2-D, got shape \(1, 50, 3\)"),
    ("no rows", lambda: ObservationCodebook(n_codes=1).fit(X[:0]), InvalidParameterError,
     r"observations must have at least one row and one feature, got shape \(0, 3\)"),
    ("no features", lambda: ObservationCodebook(n_codes=1).fit(X[:, :0]),
     InvalidParameterError, r"at least one row and one feature, got shape \(50, 0\)"),
    ("NaN", lambda: ObservationCodebook(n_codes=2).fit(with_nan()), InvalidParameterError,
     r"observations must be finite, got nan at index \(7, 2\)"),
    ("infinity", lambda: ObservationCodebook(n_codes=2).fit(np.full((5, 2), np.inf)),
     InvalidParameterError, r"observations must be finite, got inf at index \(0, 0\)"),
    ("bool observations", lambda: ObservationCodebook(n_codes=2).fit(X > 0), InvalidTypeError,
     r"observations must hold real numbers, got dtype bool"),
    ("string observations", lambda: ObservationCodebook(n_codes=2).fit([["a", "b"]]),  # type: ignore[list-item]
     InvalidTypeError, r"observations must hold real numbers, got dtype <U1"),
    ("complex observations", lambda: ObservationCodebook(n_codes=2).fit(X + 1j),
     InvalidTypeError, r"observations must hold real numbers, got dtype complex"),
    ("ragged rows", lambda: ObservationCodebook(n_codes=2).fit(np.array([[1.0, 2.0], [3.0]],
                                                                        dtype=object)),
     InvalidParameterError, r"observations must be 2-D, got shape \(2,\)"),
    ("sparse observations", lambda: ObservationCodebook(n_codes=2).fit(sparse.csr_array(X)),
     InvalidTypeError, r"observations must be a dense array, got a sparse csr_array"),
    ("empty episode list", lambda: ObservationCodebook().fit([]), InvalidParameterError,
     r"observations must hold at least one episode, got an empty list"),
    ("a 1-D episode among 2-D ones", lambda: ObservationCodebook(n_codes=2).fit([X, X[:, 0]]),
     InvalidParameterError, r"observations must be a 2-D array of numbers, got a ragged list"),
    ("episodes not a list", lambda: ObservationCodebook(n_codes=2).fit({"a": X}),  # type: ignore[arg-type]
     InvalidParameterError, r"observations must be 2-D, got shape \(\)"),
    ("episodes of different widths", lambda: ObservationCodebook(n_codes=2).fit([X, X[:, :2]]),
     InvalidParameterError, r"every episode must have the same number of features, got "
                            r"\[2, 3\]"),
    ("NaN in an episode", lambda: ObservationCodebook(n_codes=2).fit([X, with_nan()]),
     InvalidParameterError, r"observations\[1\] must be finite, got nan at index \(7, 2\)"),
    ("transform with other features", lambda: fitted().transform(X[:, :2]),
     InvalidParameterError, r"observations have 2 features, the codebook was fitted on 3"),
    ("transform NaN", lambda: fitted().transform(with_nan()), InvalidParameterError,
     r"observations must be finite"),
    # ------------------------------------------------------------ the sensor world
    ("rooms not a RoomsWorld", lambda: RangeSensorWorld(rooms=cd.FourRooms()),  # type: ignore[arg-type]
     InvalidTypeError, r"rooms must be a RoomsWorld, got FourRooms"),
    ("negative noise", lambda: RangeSensorWorld(noise_std=-0.1), InvalidParameterError,
     r"noise_std must be a finite number >= 0.0, got -0.1"),
    ("NaN noise", lambda: RangeSensorWorld(noise_std=float("nan")), InvalidParameterError,
     r"noise_std must be a finite number >= 0.0, got nan"),
    ("infinite noise", lambda: RangeSensorWorld(noise_std=float("inf")), InvalidParameterError,
     r"noise_std must be a finite number >= 0.0, got inf"),
    ("noise as str", lambda: RangeSensorWorld(noise_std="0.2"),  # type: ignore[arg-type]
     InvalidTypeError, r"noise_std must be a real number, got str '0.2'"),
    ("noise as bool", lambda: RangeSensorWorld(noise_std=True), InvalidTypeError,
     r"noise_std must be a real number, got bool True"),
    ("max_range 0", lambda: RangeSensorWorld(max_range=0), InvalidParameterError,
     r"max_range must be an integer in \[1, 100\], got 0"),
    ("max_range float", lambda: RangeSensorWorld(max_range=2.5),  # type: ignore[arg-type]
     InvalidTypeError, r"max_range must be an integer in \[1, 100\], got float 2.5"),
    ("mean_visit 0", lambda: RangeSensorWorld(mean_visit=0), InvalidParameterError,
     r"mean_visit must be a positive integer, got 0"),
    ("n_steps 0", lambda: RangeSensorWorld().episodes(0), InvalidParameterError,
     r"n_steps must be a positive integer, got 0"),
    ("n_steps float", lambda: RangeSensorWorld().episodes(1e6),  # type: ignore[arg-type]
     InvalidTypeError, r"n_steps must be a positive integer, got float 1000000.0"),
    ("more steps than memory", lambda: RangeSensorWorld().episodes(10**15), CapacityError,
     r"n_steps=1000000000000000 needs 36.0 PB \(36 bytes per step\), more than the"),
    ("negative seed", lambda: RangeSensorWorld().episodes(10, seed=-1), InvalidParameterError,
     r"seed must be an integer in \[0, 18446744073709551615\], got -1"),
    # ------------------------------------------------------------ the experiment
    ("quick not a bool", lambda: continuous(quick="yes"),  # type: ignore[arg-type]
     InvalidTypeError, r"quick must be True or False, got str 'yes'"),
    ("negative training seed", lambda: continuous(seeds=[0, -3]), InvalidParameterError,
     r"seeds\[1\] must be an integer in \[0, 18446744073709551615\], got -3"),
    ("test seed too large", lambda: continuous(seeds=[2**64 - 10]), InvalidParameterError,
     r"seeds\[0\] \+ 1000 \(its test seed\) must be an integer in \[0, "
     r"18446744073709551615\], got 18446744073709552606"),
    ("n_jobs 0", lambda: continuous(n_jobs=0), InvalidParameterError,
     r"n_jobs must be an integer >= 1 or < 0 \(-1: all cores\), got 0"),
    ("n_jobs not an integer", lambda: continuous(n_jobs=1.5),  # type: ignore[arg-type]
     InvalidTypeError, r"n_jobs must be an integer, got float 1.5"),
    ("n_jobs absurd", lambda: continuous(n_jobs=10**19), InvalidParameterError,
     r"n_jobs must be at most 1024 \(and at least -1024; -1: all cores\), got "
     r"10000000000000000000"),
    ("n_jobs too negative", lambda: continuous(n_jobs=-1025), InvalidParameterError,
     r"n_jobs must be at most 1024 .*got -1025"),
    ("rooms n_jobs absurd", lambda: cd.experiments.rooms(n_jobs=10**19),
     InvalidParameterError, r"n_jobs must be at most 1024"),
    ("sweep n_jobs absurd", lambda: list(sweep(int, [("1",)], n_jobs=2**70)),
     InvalidParameterError, r"n_jobs must be at most 1024"),
    ("rooms n_jobs 0", lambda: cd.experiments.rooms(n_jobs=0), InvalidParameterError,
     r"n_jobs must be an integer >= 1 or < 0 \(-1: all cores\), got 0"),
    ("configurations not a mapping", lambda: continuous(configurations=["default"]),  # type: ignore[arg-type]
     InvalidTypeError, r"configurations must be a mapping of name to parameters, got list"),
    ("configuration not a mapping", lambda: continuous(configurations={"a": 64}),  # type: ignore[dict-item]
     InvalidTypeError, r"configurations\['a'\] must be a mapping of parameters, got int"),
    ("unknown configuration parameter", lambda: continuous(configurations={"a": {"noise": 1}}),
     InvalidParameterError, r"configurations\['a'\] has unknown parameter\(s\) \['noise'\]; "
                            r"use \['noise_std', 'max_range', 'n_codes'\]"),
    ("bad noise in a configuration", lambda: continuous(configurations={"a": {"noise_std": -1}}),
     InvalidParameterError, r"noise_std must be a finite number >= 0.0, got -1.0"),
    ("bad n_codes in a configuration", lambda: continuous(configurations={"a": {"n_codes": 0}}),
     InvalidParameterError, r"n_codes must be an integer in \[1, 4294967296\], got 0"),
    ("n_steps 1", lambda: continuous(n_steps=1), InvalidParameterError,
     r"n_steps must be an integer >= 2, got 1"),
    ("test_steps 0", lambda: continuous(test_steps=0), InvalidParameterError,
     r"test_steps must be an integer >= 2, got 0"),
]


@pytest.mark.parametrize(("call", "error", "match"), [row[1:] for row in BAD_INPUTS],
                         ids=[row[0] for row in BAD_INPUTS])
def test_bad_input(call: Callable[[], object], error: type[BaseException], match: str) -> None:
    with pytest.raises(error, match=match):
        call()
