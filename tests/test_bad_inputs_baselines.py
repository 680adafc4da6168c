"""Bad inputs of the peers (:mod:`context_discovery.reproduction.baselines`):
each raises its ``errors`` class with a message naming the argument and the
bad value."""

from __future__ import annotations

import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from sklearn.exceptions import NotFittedError

from context_discovery.cli import main
from context_discovery.errors import (
    CapacityError,
    InvalidParameterError,
    InvalidTypeError,
    SequenceError,
)
from context_discovery.learning.hierarchy import HierarchicalTransitionModel
from context_discovery.reproduction.baselines import (
    CategoricalHMMPeer,
    CloneHMMPeer,
    DynamaxHMMPeer,
    FlatSpectralPeer,
    HierarchicalPeer,
)
from context_discovery.reproduction.reproduce import EXPERIMENTS, check_selection
from context_discovery.reproduction.suite import PEER_METHODS, SuiteSelection

_EPISODES = [np.array([0, 1, 2, 1, 0, 2] * 20)]


def _chmm() -> CloneHMMPeer:
    return CloneHMMPeer(n_clones=2, n_iter=1)


def _hmm_4x() -> CategoricalHMMPeer:
    pytest.importorskip("hmmlearn")
    return CategoricalHMMPeer(n_states=8, n_contexts=2, n_iter=1)


BAD_INPUTS: list[tuple[str, Callable[[], object], type[BaseException], str]] = [
    ("chmm-n-clones-zero", lambda: CloneHMMPeer(n_clones=0), InvalidParameterError,
     r"^n_clones must be a positive integer, got 0$"),
    ("chmm-n-clones-float", lambda: CloneHMMPeer(n_clones=2.5), InvalidTypeError,  # type: ignore[arg-type]
     r"^n_clones must be a positive integer, got float 2.5$"),
    ("chmm-n-contexts-zero", lambda: CloneHMMPeer(n_contexts=0), InvalidParameterError,
     r"^n_contexts must be a positive integer, got 0$"),
    ("chmm-pseudocount-zero", lambda: CloneHMMPeer(pseudocount=0.0), InvalidParameterError,
     r"^pseudocount must be a finite number >= 1e-12, got 0.0$"),
    ("chmm-chunk-length-one", lambda: CloneHMMPeer(chunk_length=1), InvalidParameterError,
     r"^chunk_length must be an integer >= 2, got 1$"),
    ("hmm-n-contexts-zero", lambda: CategoricalHMMPeer(n_contexts=0), InvalidParameterError,
     r"^n_contexts must be a positive integer, got 0$"),
    ("hmm-fewer-states-than-contexts", lambda: CategoricalHMMPeer(n_states=2, n_contexts=3),
     InvalidParameterError, r"^n_states must be an integer >= 3, got 2$"),
    ("flat-n-contexts-zero", lambda: FlatSpectralPeer(n_contexts=0), InvalidParameterError,
     r"^n_contexts must be a positive integer, got 0$"),
    ("flat-variant", lambda: FlatSpectralPeer(variant="spectral"), InvalidParameterError,
     r"^variant must be one of 'njw', 'paper', got 'spectral'$"),
    ("chmm-fit-no-episode", lambda: _chmm().fit([]), SequenceError,
     r"^episodes must hold at least one step, got none$"),
    ("chmm-fit-empty-episode", lambda: _chmm().fit([np.array([], dtype=np.int64)]),
     SequenceError, r"^episodes must hold at least one step, got none$"),
    ("chmm-fit-float-symbols", lambda: _chmm().fit([np.array([0.5, 1.5])]), InvalidTypeError,
     r"^episode 0 must hold integers, got dtype float64$"),
    ("chmm-fit-negative-symbol", lambda: _chmm().fit(np.array([0, -1, 2])), SequenceError,
     r"^observations must be non-negative integers, got -1$"),
    ("chmm-fit-no-transition", lambda: _chmm().fit([np.array([3]), np.array([4])]),
     SequenceError, r"^episodes must hold at least one transition \(an episode of two steps "
     r"or more\), got 2 episode\(s\) of one step$"),
    ("flat-fit-no-transition", lambda: FlatSpectralPeer().fit(np.array([3])), SequenceError,
     r"^episodes must hold at least one transition"),
    ("chmm-transform-unfitted", lambda: _chmm().transform(_EPISODES), NotFittedError,
     r"^This CloneHMMPeer is not fitted yet: call fit\(\) first$"),
    ("chmm-transform-empty", lambda: _chmm().fit(_EPISODES).transform([]), SequenceError,
     r"^episodes must hold at least one step, got none$"),
    ("flat-fit-strings", lambda: FlatSpectralPeer().fit([np.array(["a", "b"])]),
     InvalidTypeError, r"^episode 0 must hold integers, got dtype <U1$"),
    ("flat-transform-unfitted", lambda: FlatSpectralPeer().transform(_EPISODES), NotFittedError,
     r"^This FlatSpectralPeer is not fitted yet: call fit\(\) first$"),
    ("hierarchical-fit-empty", lambda: HierarchicalPeer(HierarchicalTransitionModel()).fit([]),
     SequenceError, r"^episodes must hold at least one step, got none$"),
    ("hierarchical-transform-unfitted",
     lambda: HierarchicalPeer(HierarchicalTransitionModel()).transform(_EPISODES),
     NotFittedError, r"^This HierarchicalPeer is not fitted yet: call fit\(\) first$"),
    ("hmm-4x-fit-without-context", lambda: _hmm_4x().fit(_EPISODES), InvalidParameterError,
     r"^context is needed to map n_states=8 states to n_contexts=2 contexts, got None$"),
    ("hmm-4x-fit-context-length", lambda: _hmm_4x().fit(_EPISODES, np.zeros(5, np.int64)),
     SequenceError, r"^context must have one label per step, shape \(120,\), got \(5,\)$"),
    ("hmm-4x-fit-context-range", lambda: _hmm_4x().fit(_EPISODES, np.full(120, 2)),
     InvalidParameterError, r"^context must hold integers in \[-1, 1\], got 2 at index 0$"),
    ("hmm-fit-float-symbols", lambda: _hmm_4x().fit([np.array([0.5, 1.5])]), InvalidTypeError,
     r"^episode 0 must hold integers, got dtype float64$"),
]


def test_clone_hmm_refuses_a_walk_beyond_the_memory(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("CONTEXT_DISCOVERY_MEMORY_LIMIT", "1000000")
    with pytest.raises(CapacityError, match=r"^n_clones=50 needs 1.2 MB \(24 bytes per pair "
                       r"of the 200 clones and 1800 bytes per step\), more than the 1.0 MB"):
        CloneHMMPeer(n_clones=50).fit(_EPISODES)


@pytest.mark.parametrize(("call", "error", "match"),
                         [row[1:] for row in BAD_INPUTS], ids=[row[0] for row in BAD_INPUTS])
def test_bad_input(call: Callable[[], object], error: type[BaseException], match: str) -> None:
    with pytest.raises(error, match=match):
        call()


def test_missing_dynamax_is_one_line_before_any_work(
        monkeypatch: pytest.MonkeyPatch, tmp_path: Path,
        capsys: pytest.CaptureFixture[str]) -> None:
    """Without dynamax, reproduce peers --methods dynamax stops at once with
    one line naming the extra; the default methods need no dynamax."""
    monkeypatch.setitem(sys.modules, "dynamax", None)
    monkeypatch.setitem(sys.modules, "dynamax.hidden_markov_model", None)
    code = main(["reproduce", "peers", "--methods", "defaults,dynamax", "--quick", "--out",
                 str(tmp_path / "out")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1
    assert 'dynamax is not installed (the optional extra dynamax): pip install ' \
           '"context-discovery[dynamax]"' in err[0]
    assert not (tmp_path / "out").exists()
    with pytest.raises(InvalidParameterError, match=r"^DynamaxHMMPeer: dynamax is not"):
        DynamaxHMMPeer(n_contexts=2).fit([np.array([0, 1, 0, 1])])
    assert "dynamax" not in PEER_METHODS


@pytest.mark.parametrize("args", [["peers"], ["peers", "--methods", "defaults,hmm"],
                                  ["suite", "--methods", "hmm-4x"]])
def test_missing_hmmlearn_is_one_line_before_any_work(
        args: list[str], monkeypatch: pytest.MonkeyPatch, tmp_path: Path,
        capsys: pytest.CaptureFixture[str]) -> None:
    """Without hmmlearn, a reproduce that would run an HMM peer stops at once
    with one line naming the extra to install, exit 2, nothing written (it
    was a ModuleNotFoundError traceback after the other methods had run,
    leaving an empty peers/ directory)."""
    monkeypatch.setitem(sys.modules, "hmmlearn", None)  # import hmmlearn fails
    monkeypatch.setitem(sys.modules, "hmmlearn.hmm", None)
    code = main(["reproduce", *args, "--quick", "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert len(err) == 1 and err[0].startswith("context-discovery: error: ")
    assert 'hmmlearn is not installed (the optional extra peers): pip install ' \
           '"context-discovery[peers]"' in err[0]
    assert not (tmp_path / "out").exists()
    with pytest.raises(InvalidParameterError, match=r"^CategoricalHMMPeer: hmmlearn is not"):
        CategoricalHMMPeer(n_states=2, n_contexts=2).fit([np.array([0, 1, 0, 1])])
    # the experiments without an HMM need no hmmlearn
    check_selection([*EXPERIMENTS, "suite"], None)
    check_selection(["peers"], SuiteSelection(methods=("defaults", "chmm")))
