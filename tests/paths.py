"""The folders the tests read, named once: a test finds the checkout's data from here,
whatever folder of tests/ it sits in (``from tests.paths import ROOT, TESTS``)."""
from pathlib import Path

#: tests/, where the shared folders are (c_host/, native_harness/, references/)
TESTS = Path(__file__).resolve().parent
#: the checkout: models/, scenarios/, src/, docs/
ROOT = TESTS.parent
