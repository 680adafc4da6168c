"""The peers (:mod:`context_discovery.reproduction.baselines`) on small walks of
two suite worlds: two switching Markov chains and the paper's rooms world."""

from __future__ import annotations

import functools
from collections.abc import Callable

import numpy as np
import pytest

from context_discovery.errors import InvalidParameterError
from context_discovery.learning.hierarchy import HierarchicalTransitionModel
from context_discovery.learning.metrics import context_accuracy
from context_discovery.reproduction.baselines import (
    PEERS,
    BICCategoricalHMMPeer,
    CategoricalHMMPeer,
    CeilingPeer,
    CloneHMMPeer,
    DynamaxHMMPeer,
    FlatSpectralPeer,
    HierarchicalPeer,
    Peer,
    observation_clusters,
)
from context_discovery.worlds.markov import SourceWalk
from context_discovery.worlds.suite import SUITE

WORLDS = ("chains-2", "paper")


@functools.cache
def _walk(world: str, split: str, n_steps: int) -> SourceWalk:
    w = SUITE[world]
    return w.walk(n_steps, w.train_seeds[0] if split == "train" else w.test_seeds[0])


def _hmm_bic(k: int) -> Peer:
    pytest.importorskip("hmmlearn")
    return BICCategoricalHMMPeer(max_states=3, n_iter=5)


def _hmm(n_states: int) -> Callable[[int], Peer]:
    def make(k: int) -> Peer:
        pytest.importorskip("hmmlearn")
        return CategoricalHMMPeer(n_states=n_states * k, n_contexts=k, n_iter=5)
    return make


def _dynamax(k: int) -> Peer:
    pytest.importorskip("dynamax")
    return DynamaxHMMPeer(n_contexts=k, n_iter=5)


#: Small versions of the peers of PEERS, fast enough for the tests.
SMALL: dict[str, Callable[[int], Peer]] = {
    "hmm": _hmm(1),
    "hmm-4x": _hmm(4),
    "hmm-bic": _hmm_bic,
    "dynamax": _dynamax,
    "chmm": lambda k: CloneHMMPeer(n_clones=4, n_contexts=k, n_iter=10, chunk_length=1000),
    "flat-spectral": lambda k: FlatSpectralPeer(n_contexts=k),
    "paper": lambda k: HierarchicalPeer(HierarchicalTransitionModel.paper()),
    "defaults": lambda k: HierarchicalPeer(HierarchicalTransitionModel(n_restarts=1)),
    "ceiling": lambda k: CeilingPeer(n_contexts=k),
}


@functools.cache
def _fitted(world: str, name: str) -> Peer:
    train = _walk(world, "train", 30_000)
    return SMALL[name](SUITE[world].n_contexts).fit(train.episodes, train.context)


def test_small_peers_are_the_registry() -> None:
    assert list(SMALL) == list(PEERS)


@pytest.mark.parametrize("name", list(PEERS))
def test_registry_builds_each_peer_from_the_number_of_contexts(name: str) -> None:
    peer = PEERS[name](3)
    if isinstance(peer, HierarchicalPeer):
        model = (HierarchicalTransitionModel.paper() if name == "paper"
                 else HierarchicalTransitionModel())
        assert peer.model.get_params() == model.get_params()
    elif isinstance(peer, BICCategoricalHMMPeer):
        assert peer.max_states == 6  # its number of contexts is its own choice
    else:
        assert peer.n_contexts == 3  # type: ignore[attr-defined]


@pytest.mark.parametrize("world", WORLDS)
@pytest.mark.parametrize("name", list(SMALL))
def test_labels_are_causal_and_in_range(world: str, name: str) -> None:
    peer = _fitted(world, name)
    test = _walk(world, "test", 20_000)
    labels = peer.transform(test.episodes)
    assert labels.shape == test.context.shape and labels.dtype == np.int64
    low = -1 if isinstance(peer, HierarchicalPeer) else 0
    assert labels.min() >= low and labels.max() < peer.n_contexts_
    episode = test.episodes[0]
    whole = peer.transform([episode])
    for k in (1, 7, len(episode) // 3):
        np.testing.assert_array_equal(peer.transform([episode[:k]]), whole[:k])


@pytest.mark.parametrize("world", WORLDS)
@pytest.mark.parametrize("name", list(SMALL))
def test_unseen_symbols_are_fine(world: str, name: str) -> None:
    peer = _fitted(world, name)
    episode = _walk(world, "test", 20_000).episodes[0][:500].astype(np.int64)
    episode[100:103] = 10**6  # never seen in training
    labels = peer.transform([episode])
    assert labels.shape == episode.shape and labels.max() < peer.n_contexts_
    if name != "flat-spectral":  # the one peer without a prediction
        ll = peer.log_likelihood([episode])  # type: ignore[attr-defined]
        assert np.isfinite(ll) and ll < 0


@pytest.mark.parametrize("world", WORLDS)
def test_clone_hmm_em_increases_the_training_log_likelihood(world: str) -> None:
    lls = _fitted(world, "chmm").log_likelihoods_  # type: ignore[attr-defined]
    assert lls.shape == (10,)
    assert np.all(np.diff(lls) > 0)


def test_sticky_hmm_separates_two_chains_and_stays() -> None:
    # measured: 0.99 at 1M training steps (20 iterations); here 30k steps, 5
    test = _walk("chains-2", "test", 20_000)
    peer = _fitted("chains-2", "dynamax")
    assert context_accuracy(peer.transform(test.episodes), test.context, test.informed) > 0.9
    assert np.all(np.diag(peer.transmat_) > 0.99)  # type: ignore[attr-defined]


def test_sticky_hmm_of_one_context() -> None:
    pytest.importorskip("dynamax")
    train, test = _walk("paper", "train", 30_000), _walk("paper", "test", 20_000)
    peer = DynamaxHMMPeer(n_contexts=1).fit(train.episodes)
    assert np.all(peer.transform(test.episodes) == 0)
    assert np.isfinite(peer.log_likelihood(test.episodes))


def test_clone_hmm_separates_two_chains() -> None:
    # measured: 0.985 (30k training steps, 4 clones, 10 EM iterations)
    test = _walk("chains-2", "test", 20_000)
    labels = _fitted("chains-2", "chmm").transform(test.episodes)
    assert context_accuracy(labels, test.context, test.informed) > 0.9


def test_clone_hmm_log_likelihood_is_that_of_the_equivalent_hmm() -> None:
    hmm = pytest.importorskip("hmmlearn.hmm")
    peer = _fitted("chains-2", "chmm")
    t = peer.transitions_  # type: ignore[attr-defined]
    n_symbols, n_clones = t.shape[:2]
    model = hmm.CategoricalHMM(n_components=n_symbols * n_clones, n_features=n_symbols)
    model.startprob_ = np.full(n_symbols * n_clones, 1 / (n_symbols * n_clones))
    model.transmat_ = t.reshape(n_symbols * n_clones, -1)
    model.emissionprob_ = np.repeat(np.eye(n_symbols), n_clones, axis=0)
    episode = _walk("chains-2", "test", 20_000).episodes[0][:300]
    codes = np.searchsorted(peer.vocabulary_, episode)  # type: ignore[attr-defined]
    expected = model.score(codes[:, None]) - np.log(1 / n_symbols)  # the first symbol
    assert peer.log_likelihood([episode]) == pytest.approx(expected, rel=1e-9)  # type: ignore[attr-defined]


def test_categorical_hmm_log_likelihood_is_hmmlearns() -> None:
    hmm = pytest.importorskip("hmmlearn.hmm")
    peer = _fitted("chains-2", "hmm-4x")
    model = hmm.CategoricalHMM(n_components=peer.n_states,  # type: ignore[attr-defined]
                               n_features=peer.emissionprob_.shape[1])  # type: ignore[attr-defined]
    model.startprob_ = peer.startprob_  # type: ignore[attr-defined]
    model.transmat_ = peer.transmat_  # type: ignore[attr-defined]
    model.emissionprob_ = peer.emissionprob_  # type: ignore[attr-defined]
    episode = _walk("chains-2", "test", 20_000).episodes[0][:300]
    codes = np.searchsorted(peer.vocabulary_, episode)  # type: ignore[attr-defined]
    first = np.log(peer.startprob_ @ peer.emissionprob_[:, codes[0]])  # type: ignore[attr-defined]
    assert peer.log_likelihood([episode]) == pytest.approx(  # type: ignore[attr-defined]
        model.score(codes[:, None]) - first, rel=1e-9)


def test_categorical_hmm_maps_states_by_majority() -> None:
    # measured: states mapped 4 and 4, accuracy 0.82 (30k steps, 8 states, 5 iterations)
    peer = _fitted("chains-2", "hmm-4x")
    contexts = peer.state_contexts_  # type: ignore[attr-defined]
    assert contexts.shape == (8,) and set(contexts.tolist()) == {0, 1}
    test = _walk("chains-2", "test", 20_000)
    assert context_accuracy(peer.transform(test.episodes), test.context, test.informed) > 0.7


def test_clone_hmm_is_deterministic() -> None:
    train = _walk("chains-2", "train", 30_000)
    again = SMALL["chmm"](2).fit(train.episodes)
    np.testing.assert_array_equal(again.transitions_,  # type: ignore[attr-defined]
                                  _fitted("chains-2", "chmm").transitions_)  # type: ignore[attr-defined]


def test_flat_label_is_the_cluster_of_the_observation() -> None:
    peer = _fitted("paper", "flat-spectral")
    test = _walk("paper", "test", 20_000)
    observations = np.concatenate(test.episodes)
    labels = peer.transform(test.episodes)
    for symbol in np.unique(observations)[:20]:
        assert np.unique(labels[observations == symbol]).size == 1


def test_observation_clusters_leave_absent_symbols_out() -> None:
    counts = np.zeros((6, 6))
    counts[0, 1] = counts[1, 0] = counts[2, 3] = counts[3, 2] = 5
    import scipy.sparse as sp
    labels = observation_clusters(sp.csr_array(counts), 2)
    assert labels[4] == labels[5] == -1
    assert labels[0] == labels[1] != labels[2] == labels[3]


def test_the_ceiling_knows_the_chains_and_the_rooms() -> None:
    # measured: 1.000 on chains-2 and 0.991 on the paper's world (30k training
    # steps: a 10M-step walk gives 0.997 there)
    for world, least in (("chains-2", 0.99), ("paper", 0.95)):
        test = _walk(world, "test", 20_000)
        peer = _fitted(world, "ceiling")
        labels = peer.transform(test.episodes)
        assert context_accuracy(labels, test.context, test.informed) >= least
        # a refit gives the same numbers, from one run of the filter or two
        train = _walk(world, "train", 30_000)
        fresh = CeilingPeer(SUITE[world].n_contexts).fit(train.episodes, train.context)
        assert peer.log_likelihood(test.episodes) == fresh.log_likelihood(test.episodes)  # type: ignore[attr-defined]
        np.testing.assert_array_equal(fresh.transform(test.episodes), labels)


def test_the_ceiling_counts_the_true_tables() -> None:
    train = _walk("paper", "train", 30_000)
    peer = _fitted("paper", "ceiling")
    # the corridor (context -1) is a state of its own, never a label
    assert peer.n_states_ == 3 and _fitted("chains-2", "ceiling").n_states_ == 2  # type: ignore[attr-defined]
    np.testing.assert_allclose(peer.transmat_.sum(axis=1), 1.0)  # type: ignore[attr-defined]
    np.testing.assert_allclose(peer.bigrams_.sum(axis=2), 1.0)  # type: ignore[attr-defined]
    # a bigram counted in a state has (count + a) / (row total + a * size)
    seq = np.concatenate(train.episodes)
    state = np.where(train.context >= 0, train.context, 2)
    a, b = np.searchsorted(peer.vocabulary_, seq[:2])  # type: ignore[attr-defined]
    z = state[1]
    rows = (state[1:] == z) & (seq[:-1] == seq[0])
    count = int((rows & (seq[1:] == seq[1])).sum())
    size = peer.vocabulary_.size + 1  # type: ignore[attr-defined]
    expected = (count + 0.01) / (int(rows.sum()) + 0.01 * size)
    assert peer.bigrams_[z, a, b] == pytest.approx(expected)  # type: ignore[attr-defined]


def test_the_ceiling_needs_the_labels_and_some_smoothing() -> None:
    train = _walk("chains-2", "train", 30_000)
    with pytest.raises(InvalidParameterError, match=r"context"):
        CeilingPeer(2).fit(train.episodes)
    with pytest.raises(InvalidParameterError, match=r"smoothing"):
        CeilingPeer(2, smoothing=0.0)


def test_the_bic_peer_keeps_the_number_of_states_with_the_smallest_bic() -> None:
    peer = _fitted("chains-2", "hmm-bic")
    assert isinstance(peer, BICCategoricalHMMPeer)
    assert peer.bics_.shape == (3,) and np.all(np.isfinite(peer.bics_))
    assert peer.n_contexts_ == int(np.argmin(peer.bics_)) + 1 == peer.n_states
    # the chosen number refitted alone is the same model
    alone = CategoricalHMMPeer(n_states=peer.n_states, n_contexts=peer.n_states, n_iter=5)
    alone.fit(_walk("chains-2", "train", 30_000).episodes)
    np.testing.assert_array_equal(alone.transmat_, peer.transmat_)


@pytest.mark.parametrize("name", ["hmm", "chmm", "ceiling"])
def test_one_run_of_the_filter_gives_the_labels_and_the_likelihood(name: str) -> None:
    peer = _fitted("chains-2", name)
    test = _walk("chains-2", "test", 20_000)
    labels, log_likelihood = peer.labels_and_log_likelihood(test.episodes)  # type: ignore[attr-defined]
    np.testing.assert_array_equal(labels, peer.transform(test.episodes))
    assert log_likelihood == peer.log_likelihood(test.episodes)  # type: ignore[attr-defined]
