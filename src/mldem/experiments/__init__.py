"""The paper's experiments (Section 5): one module per experiment, each building its
runs from a committed deck under ``examples/`` and writing figures and a
``summary.json`` under ``results/<experiment>/``; ``common`` holds what they share."""
