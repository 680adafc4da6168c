"""The paper's reproduction: experiments, figures and the ``reproduce`` runner.

* :mod:`.experiments`: the paper's experiments as functions;
* :mod:`.figures`: the paper's figures, from your own runs;
* :mod:`.baselines`: the other methods (the peers) and the ceiling behind one
  interface, for the world suite;
* :mod:`.reproduce`: ``context-discovery reproduce``: runs the experiments and
  writes ``report.json`` and the figures; :mod:`.runners` runs each
  experiment, :mod:`.report` is the schema of ``report.json``, :mod:`.console`
  what a run shows;
* :mod:`.tables`: the Markdown tables and the results page, from the reports.

Imports matplotlib (through :mod:`.figures`) only when a figure is drawn.
"""
