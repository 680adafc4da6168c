"""The ``context-discovery`` command line: argument parsing and dispatch.

::

    context-discovery reproduce [EXPERIMENT|all] [--quick]    # EXPERIMENT: see --help
    context-discovery simulate WORLD --steps N --out FILE.npz
    context-discovery fit FILE.npz --out MODEL.npz
    context-discovery evaluate MODEL.npz FILE.npz
    context-discovery plot MODEL.npz FILE.npz

Every subcommand takes ``--help``, ``--seed``, ``--out`` and ``--quiet``.
Progress bars (tqdm, on stderr) appear only when stderr is a terminal and
``--quiet`` is not given. A user mistake (unknown world, missing or corrupt
file, bad number, unwritable output) prints one line ``context-discovery:
error: ...`` on stderr and exits with status 2, without a traceback, before
any work is done where it can be checked up front; set
``CONTEXT_DISCOVERY_DEBUG=1`` to see the traceback anyway. Ctrl-C exits with
status 130.

The experiments and the report schema of ``reproduce`` live in
:mod:`context_discovery.reproduction.reproduce`; the scores of ``evaluate`` in
:mod:`context_discovery.learning.evaluation`; what each subcommand does in
:mod:`context_discovery.cli.commands`.
"""

from __future__ import annotations

import _thread
import argparse
import math
import os
import sys
from collections.abc import Callable, Sequence
from typing import Any, NoReturn

from ..errors import InvalidParameterError
from ..validation import MAX_N_JOBS, split_list

__all__ = ["main", "build_parser"]

PROG = "context-discovery"


class _Exit(Exception):
    def __init__(self, code: int) -> None:
        super().__init__(code)
        self.code = code


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line and that never calls
    ``sys.exit`` itself (so :func:`main` can return the status)."""

    def error(self, message: str) -> NoReturn:
        sys.stderr.write(f"{PROG}: error: {_one_line(message)} (see --help)\n")
        raise _Exit(2)

    def exit(self, status: int = 0, message: str | None = None) -> NoReturn:
        if message:
            sys.stderr.write(message)
        raise _Exit(status)


def _one_line(message: str) -> str:
    return " ".join(str(message).split())


# ------------------------------------------------------------ argument types
def _parse_int(text: str) -> int:
    text = text.strip()
    try:
        return int(text)
    except ValueError:
        pass
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
    if not math.isfinite(value) or not value.is_integer():
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}")
    return int(value)


def positive_int(text: str) -> int:
    """An integer >= 1 (``10_000_000`` and ``1e7`` are accepted)."""
    value = _parse_int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}")
    return value


def _nonneg_int(text: str) -> int:
    value = _parse_int(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected a non-negative integer, got {text!r}")
    return value


def seed_int(text: str) -> int:
    """A seed: an integer in ``[0, 2**64 - 1]``."""
    value = _parse_int(text)
    if not 0 <= value < 2**64:
        raise argparse.ArgumentTypeError(f"a seed must be in [0, 2**64 - 1], got {text!r}")
    return value


def jobs_int(text: str) -> int:
    """A number of parallel runs: an integer in ``[1, MAX_N_JOBS]``, or -1
    for every core."""
    value = _parse_int(text)
    if (value < 1 and value != -1) or value > MAX_N_JOBS:
        raise argparse.ArgumentTypeError(f"expected an integer from 1 to {MAX_N_JOBS} or -1 "
                                         f"(every core), got {text!r}")
    return value


def int_list(text: str) -> tuple[int, ...]:
    """Comma-separated positive integers, e.g. ``30,30,2``."""
    try:
        parts = split_list("--n-clusters", text, "integers")
    except InvalidParameterError as e:  # argparse prints the message of its own type
        raise argparse.ArgumentTypeError(str(e)) from None
    return tuple(positive_int(p) for p in parts)


# ------------------------------------------------------------ parser
_WORLD_HELP = (
    "Evaluate and plot rebuild the world from the trajectory's recorded world (its name, or "
    "for a rooms world with other shapes, object count or size: 'rooms' followed by those "
    "settings as JSON), so custom rooms worlds are scored and drawn with their own shapes"
)
_INFORMED_HELP = (
    "Informed steps are the in-room steps after the first room-type-specific observation of "
    "the room visit, the type-specific observations being those of the trajectory's world "
    "(RoomsWorld.type_specific_observations, as in reproduce). A trajectory with a single "
    "context gets a warning: its scores are meaningless"
)


def _common(p: argparse.ArgumentParser, seed_help: str) -> None:
    p.add_argument("--seed", type=seed_int, default=0, help=seed_help + " (default 0)")
    p.add_argument("--quiet", action="store_true",
                   help="no progress bars and no status messages (errors, warnings and the "
                        "results table of evaluate still print)")


def _add_reproduce(sub: argparse._SubParsersAction) -> None:
    from ..reproduction.reproduce import EXPERIMENTS, SUITE_EXPERIMENTS

    p = sub.add_parser(
        "reproduce", help="redo the paper's experiments: report.json + figures",
        description="Redo the paper's experiments at the paper's scale (10M training steps in "
                    "the rooms world) and write, per experiment, <out>/<experiment>/report.json "
                    "and the figures (PNG).",
    )
    p.add_argument("experiment", nargs="?", default="all",
                   choices=[*EXPERIMENTS, "all", *SUITE_EXPERIMENTS],
                   help="which experiment (default: all, the paper's; 'suite' and 'peers' "
                        "run the world suite and the peers, only when named)")
    p.add_argument("--quick", action="store_true",
                   help="the same code at a reduced scale (under a minute), for a first look")
    p.add_argument("--out", default="results", metavar="DIR",
                   help="output directory, made if missing (default: results/)")
    p.add_argument("--jobs", type=jobs_int, default=1, metavar="N",
                   help="independent runs (seeds x configurations) at once in worker "
                        f"processes, at most {MAX_N_JOBS}, -1: every core (default 1); the "
                        "numbers do not change")
    p.add_argument("--methods", default=None, metavar="M[,M...]",
                   help="suite and peers only: the methods to run (defaults, paper, "
                        "flat-spectral, hmm, hmm-4x, hmm-bic, chmm, and ceiling: the supervised "
                        "reference; default: the experiment's own)")
    p.add_argument("--worlds", default=None, metavar="W[,W...]",
                   help="suite and peers only: the suite's worlds to run (the 20 named "
                        "worlds, family-NNNN draws), or a split: development (the named "
                        "worlds and the family's development draws), held-out (the "
                        "family's held-out draws) or named (the 20 named worlds) "
                        "(default: all; the sample-efficiency curve only runs over all "
                        "of them)")
    _common(p, "shifts every seed of the experiments by this much; 0 gives the reported numbers")


def _add_simulate(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "simulate", help="simulate a random walk and save the trajectory (.npz)",
        description="Walk a world with the uniform random policy and save the trajectory "
                    "(observations, positions, contexts, room ids, and the world) as .npz. "
                    + _WORLD_HELP + ".",
    )
    p.add_argument("world", metavar="WORLD",
                   help="fourrooms, rooms (y/s shapes), rooms-alt (t/l shapes), or the path of "
                        "an ASCII map file ('#' wall, '.' free)")
    p.add_argument("--steps", type=positive_int, default=1_000_000, metavar="N",
                   help="number of steps (default 1,000,000; 1e7 and 10_000_000 are accepted)")
    p.add_argument("--observation", choices=["neighborhood", "position"], default="neighborhood",
                   help="3x3 occupancy code or one id per cell (default neighborhood)")
    p.add_argument("--object-sets", default=None, metavar="SPEC",
                   help="rooms world: the room types and their object shapes, e.g. "
                        "'y=#.#/.#./.#.;s=.##/##.' (types separated by ';', shapes of a type "
                        "by ',', rows by '/')")
    p.add_argument("--n-objects", type=_nonneg_int, default=None, metavar="N",
                   help="rooms world: objects per room (default 20)")
    p.add_argument("--room-size", type=positive_int, default=None, metavar="N",
                   help="rooms world: side of a room, walls included (default 50)")
    p.add_argument("--out", required=True, metavar="FILE.npz",
                   help="trajectory file to write (its directory must exist)")
    _common(p, "seed of the walk")


def _add_fit(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "fit", help="fit a hierarchical transition model on a trajectory",
        description="Fit a HierarchicalTransitionModel on the observations of a trajectory and "
                    "save it (.npz, no pickle).",
    )
    p.add_argument("trajectory", metavar="FILE.npz", help="trajectory written by simulate")
    p.add_argument("--out", required=True, metavar="MODEL.npz",
                   help="model file to write (its directory must exist)")
    p.add_argument("--paper", action="store_true",
                   help="the paper's settings (20, 18, ..., 2 clusters, 3-D embedding of T, "
                        "agglomerative) instead of the defaults")
    p.add_argument("--n-clusters", type=int_list, default=None, metavar="K1,K2,...",
                   help="cluster schedule, one count per level (e.g. 30,30,30,2)")
    _common(p, "random_state of the model (k-means, ARPACK)")


def _add_evaluate(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "evaluate", help="score a model's units against a trajectory's true contexts",
        description="Per level: context accuracy (one-to-one), informed in-room accuracy "
                    "(rooms world), purity, ARI, NMI; with --train, bits per step. Prints a "
                    "table and writes <out>/metrics.json (the field names of reproduce's "
                    "reports). " + _INFORMED_HELP + ". " + _WORLD_HELP + ".",
    )
    p.add_argument("model", metavar="MODEL", help="model file written by fit")
    p.add_argument("trajectory", metavar="FILE.npz", help="held-out trajectory")
    p.add_argument("--train", default=None, metavar="TRAIN.npz",
                   help="the training trajectory, to also compute bits per step")
    p.add_argument("--out", default="results", metavar="DIR",
                   help="directory for metrics.json, made if missing (default: results/)")
    _common(p, "recorded in metrics.json (evaluation draws no random numbers)")


def _add_plot(sub: argparse._SubParsersAction) -> None:
    from ..reproduction.reproduce import HEATMAP_STEPS

    p = sub.add_parser(
        "plot", help="heat maps of where the robot is while each unit is active",
        description="Heat maps of chosen units per level (paper Figs. 4-5) over the trajectory "
                    "(panels per room type in the rooms world) and, for a rooms-world "
                    "trajectory, over walks in two fixed test rooms. " + _WORLD_HELP + ".",
    )
    p.add_argument("model", metavar="MODEL", help="model file written by fit")
    p.add_argument("trajectory", metavar="FILE.npz", help="trajectory to map the units on")
    p.add_argument("--out", default="results", metavar="DIR",
                   help="directory for the PNG files, made if missing (default: results/)")
    p.add_argument("--steps", type=_nonneg_int, default=HEATMAP_STEPS, metavar="N",
                   help="steps of each test-room walk (rooms world; default 500,000; 0 skips "
                        "the test rooms)")
    p.add_argument("--levels", default=None, metavar="L1,L2,...",
                   help="levels to show (default all; negative counts from the top)")
    p.add_argument("--units-per-level", type=positive_int, default=2, metavar="K",
                   help="units shown per level (default 2)")
    _common(p, "seed of the test rooms and of their walks")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``context-discovery`` (all subcommands)."""
    from .._native import __version__

    parser = _Parser(
        prog=PROG,
        description="Context discovery with a hierarchical transition model (Hemion 2016): "
                    "redo the paper's experiments, simulate walks, fit, evaluate and plot.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for add in (_add_reproduce, _add_simulate, _add_fit, _add_evaluate, _add_plot):
        add(sub)
    return parser


# ------------------------------------------------------------ main
def _error_message(err: BaseException) -> str:
    if isinstance(err, OSError) and err.filename is not None and err.strerror:
        return f"{err.strerror}: {err.filename}"
    return _one_line(str(err)) or type(err).__name__


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the exit status (0 ok, 2 user error,
    130 interrupted). The package's heavy modules are imported in here, so a
    Ctrl-C while they load exits with 130 too."""
    dropped: list[BaseException] = []
    report_unraisable = sys.unraisablehook
    sys.unraisablehook = _interrupt_hook(report_unraisable, dropped)
    try:
        args = build_parser().parse_args(argv)
        from . import commands

        status = int(getattr(commands, args.command)(args))
        if dropped:  # a Ctrl-C that a finalizer swallowed
            raise KeyboardInterrupt
        return status
    except _Exit as ex:
        return ex.code
    except (ValueError, OSError) as err:
        if os.environ.get("CONTEXT_DISCOVERY_DEBUG"):
            raise
        sys.stderr.write(f"{PROG}: error: {_error_message(err)}\n")
        return 2
    except MemoryError as err:
        if os.environ.get("CONTEXT_DISCOVERY_DEBUG"):
            raise
        # a CapacityError names what was asked for; a bare MemoryError does not
        detail = _one_line(str(err)) or "not enough memory (try fewer steps)"
        sys.stderr.write(f"{PROG}: error: {detail}\n")
        return 2
    except KeyboardInterrupt:
        sys.stderr.write(f"{PROG}: interrupted\n")
        return 130
    finally:
        sys.unraisablehook = report_unraisable


def _interrupt_hook(report: Callable[[Any], object], dropped: list[BaseException]
                    ) -> Callable[[Any], None]:
    """An unraisable hook that does not let a finalizer swallow Ctrl-C: a
    KeyboardInterrupt raised inside a ``__del__`` or weak-reference callback
    (Python prints it as "Exception ignored" and carries on) is recorded and
    raised again in the main thread; anything else is reported as usual."""

    def hook(unraisable: Any) -> None:
        if unraisable.exc_type is not None and issubclass(unraisable.exc_type,
                                                          KeyboardInterrupt):
            dropped.append(unraisable.exc_value)
            _thread.interrupt_main()
        else:
            report(unraisable)

    return hook


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
