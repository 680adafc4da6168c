"""A discretising front end: continuous observation vectors -> integer codes.

The paper's model learns from discrete observations and names continuous
ones as future work, "a first step of discretization" (Sec. V). This is that
step: :class:`ObservationCodebook` quantises each observation vector to its
nearest k-means centre (scikit-learn's ``MiniBatchKMeans``), so that the codes
can be fed to :class:`~context_discovery.HierarchicalTransitionModel`, as a
scikit-learn pipeline step:

>>> import numpy as np
>>> from sklearn.pipeline import Pipeline
>>> from context_discovery import HierarchicalTransitionModel
>>> pipe = Pipeline([("codes", ObservationCodebook(n_codes=16, random_state=0)),
...                  ("hierarchy", HierarchicalTransitionModel())])

``fit`` and ``transform`` take one ``(n_steps, n_features)`` array (or a list
of rows) or a list of such 2-D arrays (episodes); episodes come back as a
list of code arrays, which the hierarchy reads as episodes (no transition
across an episode boundary).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import overload

import numpy as np
import scipy.sparse as sp
from sklearn.base import BaseEstimator, TransformerMixin
from sklearn.cluster import MiniBatchKMeans
from sklearn.utils import Tags, TransformerTags, check_random_state
from sklearn.utils.validation import check_is_fitted
from threadpoolctl import threadpool_limits

from ..errors import FitError, InvalidParameterError, InvalidTypeError
from ..validation import as_float_array, check_int, check_random_state_param

__all__ = ["ObservationCodebook", "code_dtype"]


Observations = np.ndarray | Sequence[np.ndarray]


def code_dtype(n_codes: int) -> np.dtype:
    """The smallest unsigned integer dtype that holds codes ``0 .. n_codes - 1``:
    uint8 up to 256 codes, uint16 up to 65,536, then uint32."""
    return np.dtype(np.min_scalar_type(max(n_codes - 1, 0)))


class ObservationCodebook(TransformerMixin, BaseEstimator):
    """Quantise observation vectors to the nearest of ``n_codes`` k-means
    centres.

    Parameters
    ----------
    n_codes : int, default 64
        Codebook size (k-means clusters), at least 1 and at most the number
        of rows it is fitted on. Data with fewer distinct vectors than
        ``n_codes`` (a noise-free sensor) may leave some codes unused.
    batch_size : int, default 4096
        ``MiniBatchKMeans`` mini-batch size.
    max_samples : int or None, default 200_000
        Fit on at most this many rows, drawn uniformly without replacement
        (seeded by ``random_state``); None fits on all rows. The centres of
        a few dozen codes settle long before; coding is over all rows.
    random_state : int, RandomState or None, default 0
        Seeds the subsample and ``MiniBatchKMeans`` (k-means++ starts, the
        best of 3 kept): an integer gives the same codebook every time.

    Attributes
    ----------
    cluster_centers_ : ndarray of float, shape (n_codes, ``n_features_in_``)
        The codes' centres; code ``k`` is row ``k``.
    n_features_in_ : int
        Features per observation seen in ``fit``.
    kmeans_ : sklearn.cluster.MiniBatchKMeans
        The fitted k-means.
    """

    def __init__(self, n_codes: int = 64, batch_size: int = 4096,
                 max_samples: int | None = 200_000, random_state: object = 0) -> None:
        self.n_codes = n_codes
        self.batch_size = batch_size
        self.max_samples = max_samples
        self.random_state = random_state

    def check_params(self) -> None:
        """Check every parameter; raise the error :meth:`fit` would raise."""
        check_int("n_codes", self.n_codes, 1, 2**32)
        check_int("batch_size", self.batch_size, 1)
        if self.max_samples is not None:
            check_int("max_samples", self.max_samples, 1)
        check_random_state_param("random_state", self.random_state)

    def fit(self, observations: Observations, y: None = None) -> ObservationCodebook:
        """Fit the centres.

        Parameters
        ----------
        observations : array_like of float, shape (n_steps, n_features), or list of such
            Finite real numbers; a list (episodes) is fitted as one array.
        y : None
            Ignored (scikit-learn convention).

        Returns
        -------
        self

        Raises
        ------
        FitError
            When there are fewer rows than ``n_codes``.
        """
        self.check_params()
        x, _ = _as_rows(observations, None)
        if x.shape[0] < self.n_codes:
            raise FitError(f"n_codes={self.n_codes} needs at least as many observations, got "
                           f"{x.shape[0]}")
        rng = check_random_state(self.random_state)
        if self.max_samples is not None and x.shape[0] > self.max_samples:
            x = x[np.sort(rng.choice(x.shape[0], self.max_samples, replace=False))]
        # one thread: each mini-batch step is a parallel region too small to
        # gain from a second thread, and on a loaded machine waiting for it
        # made the fit 5x slower (6 s against 1.1 s for 300k rows, 2 cores);
        # the centres are the same bit for bit
        with threadpool_limits(limits=1):
            self.kmeans_ = MiniBatchKMeans(n_clusters=int(self.n_codes),
                                           batch_size=int(self.batch_size), n_init=3,
                                           random_state=rng).fit(x)
        self.cluster_centers_ = self.kmeans_.cluster_centers_
        self.n_features_in_ = int(x.shape[1])
        return self

    @overload
    def transform(self, observations: np.ndarray) -> np.ndarray: ...
    @overload
    def transform(self, observations: Sequence[np.ndarray]) -> list[np.ndarray]: ...
    # (a list of 2-D arrays is episodes; a list of rows comes back as one array)

    def transform(self, observations: Observations) -> np.ndarray | list[np.ndarray]:
        """The code of every observation: the index of its nearest centre.

        Parameters
        ----------
        observations : array_like of float, shape (n_steps, ``n_features_in_``), or list of such
            Converted to the dtype the codebook was fitted on (the centres'
            dtype, float32 or float64) when of another one, as
            scikit-learn's own estimators do: float32 or integer
            observations code with a float64 codebook, and the other way.

        Returns
        -------
        ndarray of :func:`code_dtype` (``n_codes``), shape (n_steps,), or list of such
            One array per episode when given a list, else one array.
        """
        check_is_fitted(self, "kmeans_")
        x, lengths = _as_rows(observations, self.n_features_in_)
        # k-means' compiled predict takes the centres' dtype only ("Buffer dtype mismatch")
        x = x.astype(self.cluster_centers_.dtype, copy=False)
        codes = self.kmeans_.predict(x).astype(code_dtype(int(self.n_codes)))
        if lengths is None:
            return codes
        return np.split(codes, np.cumsum(lengths)[:-1])

    def __sklearn_tags__(self) -> Tags:
        tags = super().__sklearn_tags__()
        # floats in, integer codes out
        tags.transformer_tags = TransformerTags(preserves_dtype=[])
        return tags


def _as_rows(observations: object, n_features: int | None
             ) -> tuple[np.ndarray, list[int] | None]:
    """Observations as one float 2-D array, and the episode lengths when they
    came as a list of episodes (None for one array)."""
    if sp.issparse(observations):
        raise InvalidTypeError("observations must be a dense array, got a sparse "
                               f"{type(observations).__name__}")
    if isinstance(observations, list | tuple) and not observations:
        raise InvalidParameterError("observations must hold at least one episode, got an "
                                    "empty list")
    # a list of 2-D arrays is episodes; a list of rows is one array
    if isinstance(observations, list | tuple) and all(np.ndim(e) == 2 for e in observations):
        episodes = [as_float_array(e, f"observations[{i}]", ndim=2)
                    for i, e in enumerate(observations)]
        widths = {e.shape[1] for e in episodes}
        if len(widths) > 1:
            raise InvalidParameterError(f"observations: every episode must have the same "
                                        f"number of features, got {sorted(widths)}")
        lengths = [e.shape[0] for e in episodes]
        x = np.concatenate(episodes)
    else:
        x, lengths = as_float_array(observations, "observations", ndim=2), None
    if x.shape[0] == 0 or x.shape[1] == 0:
        raise InvalidParameterError(f"observations must have at least one row and one "
                                    f"feature, got shape {x.shape}")
    if n_features is not None and x.shape[1] != n_features:
        raise InvalidParameterError(f"observations have {x.shape[1]} features, the codebook "
                                    f"was fitted on {n_features}")
    return x, lengths
