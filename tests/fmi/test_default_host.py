"""Errors reach the user of a host that did not turn debug logging on: fmpy.simulate_fmu
with its defaults prints the FMU's message, naming the variable, the value and what is
allowed; the host does not crash."""
import subprocess
import sys

import pytest
from fmu_host import run_with_fmpy_defaults

pytestmark = pytest.mark.integration

@pytest.mark.parametrize("start, expected", [
    ({"lA": -1.0}, "parameter `lA` must be positive [m], got -1"),
    ({"method": "warp"}, "parameter `method` must be one of none, baumgarte, reimpose, eliminate, "
                         "got 'warp'"),
    ({"u1_0": float("nan")}, "parameter `u1_0` must be finite, got nan"),
    ({"torque": float("nan")}, "input `torque` must be finite, got nan"),
])
def test_bad_values_are_printed_by_a_default_fmpy_host(fmus, start, expected):
    done = run_with_fmpy_defaults(fmus["FourBar"], start)
    assert done.returncode == 0, done.stderr[-2000:]  # no crash
    assert done.stdout.startswith("returned"), done.stdout  # nor an exception in the host
    assert expected in done.stderr
    assert done.stderr.startswith("FourBar: error: ")


EXITS = """
import sys, fmpy
fmpy.simulate_fmu(sys.argv[1], stop_time=0.2)
slaves = [m for name, m in sys.modules.items() if name.startswith("cvfmu_") and name.endswith(".fmi.fmi2")]
print(sorted(p.rsplit("/", 1)[-1] for m in slaves for p in m._FINALIZED_AT_EXIT))
"""


def test_a_python_host_exits_cleanly_after_running_an_fmu(fmus):
    """pythonfmu frees its interpreter state twice at exit (a static pointer's destructor and
    the library's); the slave resets it from Python's atexit first. Before, about one host in
    twenty aborted at exit ("corrupted double-linked list"); ten in a row exit 0 now."""
    for _ in range(10):
        done = subprocess.run([sys.executable, "-c", EXITS, str(fmus["FourBar"])],
                              capture_output=True, text=True, timeout=120)
        assert done.returncode == 0, done.stderr[-2000:]
        assert done.stdout.strip() == "['FourBar.so']"
