"""Timing and work-precision runs (not tests). Run each from the repository's root as a module,
``python -m benchmarks.<name>``: that puts the root on the path, so a benchmark imports the shared
timing helper (``benchmarks.timing``) and the tests' references (``tests.references``) by name."""
