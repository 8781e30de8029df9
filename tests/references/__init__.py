"""The independent references the tests and the benchmarks hold results against: closed forms,
hand reductions and published values, each derived apart from cvfmu's method.

Imported as ``tests.references.<name>`` (the repository's root is on the path: pytest's
``pythonpath`` in pyproject.toml, and ``python -m benchmarks.<name>`` from the root)."""
