"""The paper's experiments (Section 5): one module per experiment, each building its
runs from a committed deck under ``examples/`` and writing figures and a
``summary.json`` under ``results/<experiment>/``; ``common`` holds what they all share,
``dense`` what experiments 3-6 share. ``paper`` runs them all; ``report`` collects
the summaries into tables, ``report_render`` writes the report; ``cli`` has the commands."""
