"""The estimator's parameters: what each may be, checked in one place.

:data:`PARAMETER_CONSTRAINTS` declares, for every constructor parameter of
:class:`~context_discovery.learning.hierarchy.HierarchicalTransitionModel`,
what it may be, in the manner of scikit-learn's ``_parameter_constraints``
(one entry per parameter, checked by one function rather than in
``__init__``). Each entry is a check of :mod:`context_discovery.validation`,
so that a mistake raises :class:`~context_discovery.errors.InvalidTypeError`
or :class:`~context_discovery.errors.InvalidParameterError` with the
package's one-line message, and returns the value in its canonical form.
A check takes the number of levels too, for the two parameters given per
level (``n_components``) or naming a level (``context_level``).

:func:`check_parameters` applies the table (in its order: the first bad
parameter is the one reported); :func:`stack_settings` and
:func:`context_choice` hand the checked values to the levels stage and the
contexts stage; :func:`n_levels_allowed` is the range of depths a schedule
allows (a model file is checked against it).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any, cast

from ..errors import InvalidParameterError
from ..validation import (
    check_bool,
    check_choice,
    check_float,
    check_int,
    check_int_tuple,
    check_n_jobs,
    check_per_level,
    check_random_state_param,
)
from . import spectral
from .contexts.selection import context_levels
from .stack import StackSettings

__all__ = ["PARAMETER_CONSTRAINTS", "check_parameters", "stack_settings",
           "context_choice", "n_levels_allowed"]

#: ``check(name, value, n_levels)``: ``value`` checked, in its canonical
#: form; ``n_levels`` is the number of levels of the schedule (or of the
#: fitted model, for the context layer's parameters).
Constraint = Callable[[str, object, int], object]

#: The most contexts a layer may have (its labels fit in an ``int8`` row).
MAX_CONTEXTS = 127


def _schedule(name: str, value: object, n_levels: int) -> tuple[int, ...]:
    """``n_clusters``: clusters per level, at least 2 but on the last level."""
    schedule = check_int_tuple(name, value, low=1)
    for i, k in enumerate(schedule[:-1]):
        if k < 2:
            raise InvalidParameterError(
                f"{name}[{i}] must be >= 2 (only the last level may have 1 cluster: a "
                f"1-cluster level collapses everything above it into one event), got {k}"
            )
    return schedule


def _n_contexts(name: str, value: object, n_levels: int) -> int | None:
    """``n_contexts``: None for "auto" (chosen from the data) and for no
    layer (None), else the fixed number."""
    if value is None or value == "auto":
        return None
    return check_int(name, value, 1, MAX_CONTEXTS)


def _any_levels(check: Callable[[str, object], object]) -> Constraint:
    """A check that does not depend on the number of levels."""
    return lambda name, value, n_levels: check(name, value)


def _or_none(check: Callable[[str, object], object]) -> Constraint:
    """``check``, with None allowed (and kept)."""
    return lambda name, value, n_levels: None if value is None else check(name, value)


#: Every parameter and its check, in the order they are checked.
PARAMETER_CONSTRAINTS: dict[str, Constraint] = {
    "n_clusters": _schedule,
    "n_components": lambda name, value, n_levels: check_per_level(name, value, n_levels),
    "embedding": _any_levels(lambda name, v: check_choice(name, v, ("njw", "paper"))),
    "clustering": _any_levels(lambda name, v: check_choice(name, v,
                                                           ("kmeans", "agglomerative"))),
    "weighting": _any_levels(lambda name, v: check_choice(name, v,
                                                          ("duration", "count", "none"))),
    "collapse_repeats": _any_levels(check_bool),
    "min_count": _any_levels(lambda name, v: check_int(name, v, 0)),
    "n_init": _any_levels(lambda name, v: check_int(name, v, 1)),
    "n_restarts": _any_levels(lambda name, v: check_int(name, v, 1)),
    "random_state": _any_levels(check_random_state_param),
    "min_events": _or_none(lambda name, v: check_int(name, v, 1)),
    "n_jobs": _or_none(lambda name, v: check_n_jobs(v)),
    # the context layer's: checked even without a layer (n_contexts=None)
    "max_contexts": _any_levels(lambda name, v: check_int(name, v, 1, MAX_CONTEXTS)),
    "min_dwell": _any_levels(lambda name, v: check_float(name, v, 1.0)),
    "context_level": lambda name, value, n_levels: context_levels(value, n_levels),
    "n_contexts": _n_contexts,
}

#: The context layer's parameters (checked again on the levels fitted).
_CONTEXT_PARAMETERS = ("max_contexts", "min_dwell", "context_level", "n_contexts")


def check_parameters(params: Mapping[str, object]) -> dict[str, Any]:
    """Every parameter of ``params`` (``get_params()``) checked against
    :data:`PARAMETER_CONSTRAINTS`, for the levels of the schedule:
    ``{name: canonical value}`` (``n_clusters`` a tuple, ``n_components``
    one entry per level, ``context_level`` the levels to try, ``n_contexts``
    None for "auto").

    Raises
    ------
    InvalidTypeError, InvalidParameterError
        For the first parameter (in the table's order) that is not allowed.
    """
    schedule = _schedule("n_clusters", params["n_clusters"], 0)
    return {name: check(name, params[name], len(schedule))
            for name, check in PARAMETER_CONSTRAINTS.items()}


def stack_settings(params: Mapping[str, object]) -> StackSettings:
    """The levels stage's settings from the estimator's parameters (checked)."""
    checked = check_parameters(params)
    return StackSettings(
        schedule=checked["n_clusters"], components=checked["n_components"],
        # the checks allowed only the variants and methods of spectral
        embedding=cast(spectral.Variant, checked["embedding"]),
        clustering=cast(spectral.Method, checked["clustering"]),
        weighting=checked["weighting"], collapse=checked["collapse_repeats"],
        min_count=checked["min_count"], n_init=checked["n_init"],
        n_restarts=checked["n_restarts"], min_events=checked["min_events"],
        n_jobs=1 if checked["n_jobs"] is None else checked["n_jobs"])


def context_choice(params: Mapping[str, object],
                   n_levels: int) -> tuple[int | None, tuple[int, ...]]:
    """The context layer's ``(fixed number of contexts or None for "auto",
    the levels to try)`` on a hierarchy of ``n_levels`` levels, checked."""
    checked = {name: PARAMETER_CONSTRAINTS[name](name, params[name], n_levels)
               for name in _CONTEXT_PARAMETERS}
    return (cast("int | None", checked["n_contexts"]),
            cast("tuple[int, ...]", checked["context_level"]))


def n_levels_allowed(params: Mapping[str, object]) -> range:
    """The numbers of levels a fit with these (checked) parameters can
    make: the schedule's length, or from 2 up to it with the depth rule
    (``min_events`` stops the hierarchy at level 1 at the earliest)."""
    n_scheduled = len(_schedule("n_clusters", params["n_clusters"], 0))
    fewest = n_scheduled if params["min_events"] is None else min(2, n_scheduled)
    return range(fewest, n_scheduled + 1)
