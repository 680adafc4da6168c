"""The library: everything that learns from and scores observation sequences.

numpy arrays in, numpy arrays out, no worlds and no plotting. The modules are
imported by name (``context_discovery.learning.hierarchy``) or reached from
the package root (``cd.counting``, ``cd.HierarchicalTransitionModel``), so
that scikit-learn loads only when it is needed.

* :mod:`.hierarchy`: :class:`HierarchicalTransitionModel`, the estimator: it
  holds the parameters and runs three stages in turn,
* :mod:`.stack`: the levels stage (one level: :mod:`.levels`; restarts, the
  depth rule, their transform),
* :mod:`.contexts`: the contexts stage (the context layer, its EM, the
  choice of the number of contexts, the causal filter),
* :mod:`.prediction`: the next-observation model on top;
* :mod:`.counting`: sparse transition counting (Rust core);
* :mod:`.spectral`: spectral embedding and clustering of a transition graph;
* :mod:`.tracking`: the units and the context step by step, online;
* :mod:`.metrics`: context accuracy, purity, ARI/NMI, bits per step;
* :mod:`.model_file`: the model file (no pickle), each stage's arrays checked;
* :mod:`.parameters`: the estimator's parameters, declared and checked;
* :mod:`.chunks`: :class:`Chunks`, one long sequence given in pieces.
"""

from .chunks import Chunks

__all__ = ["Chunks"]
