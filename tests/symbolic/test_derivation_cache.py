"""A model is derived once: the numpy and the C printer read one derivation from one cache.

With an empty cache folder, a native build of the four-bar derives it once and writes its
derivation once; the Python module and the C file are printed from that derivation. A second
build derives nothing, in this process (the memo) or in a new one (the cached derivation),
even when the printed files are gone (a printer's change): it prints them again, the same
bytes, from the cached derivation.
"""
import dataclasses
import json
import os
import shutil
import subprocess
import sys

import pytest

from cvfmu.native import ccode
from cvfmu.native.build import compiler
from cvfmu.symbolic import cache, compile_model, load_model_file
from cvfmu.symbolic.model import Model
from tests.paths import ROOT

FOURBAR = ROOT / "models" / "fourbar.py"


@pytest.fixture
def counted(tmp_path, monkeypatch):
    """An empty cache folder, and the counts of Model.derive calls and of the files written
    there by kind (derivation, .py, .c)."""
    folder = tmp_path / "cache"
    monkeypatch.setenv("CVFMU_CACHE", str(folder))
    counts = {"derive": 0, "derivation": 0, "py": 0, "c": 0}
    derive, write = Model.derive, cache.write_atomically

    def counting_derive(self):
        counts["derive"] += 1
        return derive(self)

    def counting_write(path, data):
        kind = ("derivation" if path.name.endswith(cache.DERIVATION_SUFFIX)
                else path.suffix.lstrip("."))
        counts[kind] += 1
        return write(path, data)

    monkeypatch.setattr(Model, "derive", counting_derive)
    for module in (cache, ccode):  # each writes through its own binding of the name
        monkeypatch.setattr(module, "write_atomically", counting_write)
    return folder, counts


def _new_process(monkeypatch):
    """As a new process sees the cache: this process's memo of derivations emptied."""
    monkeypatch.setattr(cache, "_DERIVED", {})


def _printers(model_file, name):
    """What build_native_fmu asks of the two printers: the C file, then (building its
    template, the Python FMU) the Python module through compile_model."""
    model = load_model_file(model_file)
    model.name = name
    c_file = ccode.generated_c_path(model)
    _, py_file = compile_model(model)
    return c_file, py_file


def _files(folder):
    return sorted(p.name for p in folder.iterdir() if not p.name.endswith(".tmp"))


def test_one_derivation_feeds_both_printers(counted, monkeypatch):
    folder, counts = counted
    c_file, py_file = _printers(FOURBAR, "FourBar")
    assert counts == {"derive": 1, "derivation": 1, "py": 1, "c": 1}
    names = _files(folder)
    assert len(names) == 3 and sum(n.endswith(cache.DERIVATION_SUFFIX) for n in names) == 1
    printed = {c_file: c_file.read_bytes(), py_file: py_file.read_bytes()}

    # the same build again in this process: nothing derived, written or printed
    assert _printers(FOURBAR, "FourBar") == (c_file, py_file)
    assert counts == {"derive": 1, "derivation": 1, "py": 1, "c": 1}

    # a new process whose printers changed (the printed files gone): printed again, the same
    # bytes, from the cached derivation; nothing derived
    _new_process(monkeypatch)
    c_file.unlink()
    py_file.unlink()
    assert _printers(FOURBAR, "FourBar") == (c_file, py_file)
    assert counts == {"derive": 1, "derivation": 1, "py": 2, "c": 2}
    assert {p: p.read_bytes() for p in printed} == printed
    assert _files(folder) == names


def test_a_changed_model_is_derived_again_and_an_unreadable_derivation_is_remade(counted,
                                                                                 monkeypatch):
    folder, counts = counted
    model = load_model_file(FOURBAR)
    first = cache.derivation(model)
    assert counts["derive"] == 1
    p = model.parameters[0]
    model.parameters[0] = dataclasses.replace(p, default=2 * p.default)  # new content, key
    assert cache.derivation_key(model) != cache.derivation_key(load_model_file(FOURBAR))
    cache.derivation(model)
    assert (counts["derive"], counts["derivation"]) == (2, 2)

    _new_process(monkeypatch)
    path = cache.derivation_path(load_model_file(FOURBAR))
    path.write_bytes(b"not a pickle")
    again = cache.derivation(load_model_file(FOURBAR))
    assert (counts["derive"], counts["derivation"]) == (3, 3)
    assert again == first
    _new_process(monkeypatch)
    assert cache.derivation(load_model_file(FOURBAR)) == first  # read back, equal
    assert counts["derive"] == 3


#: a native build of the four-bar in a process of its own (an FMU built here would leave its
#: package imported from a folder that is gone), printing what it derived and wrote
BUILD = """
import json, sys
from cvfmu.native import ccode
from cvfmu.native.build import build_native_fmu
from cvfmu.symbolic import cache
from cvfmu.symbolic.model import Model

counts = {"derive": 0, "derivation": 0}
derive, write = Model.derive, cache.write_atomically

def counting_derive(self):
    counts["derive"] += 1
    return derive(self)

def counting_write(path, data):
    counts["derivation"] += path.name.endswith(cache.DERIVATION_SUFFIX)
    return write(path, data)

Model.derive = counting_derive
cache.write_atomically = ccode.write_atomically = counting_write
fmu = build_native_fmu(sys.argv[1], sys.argv[2], name="FourBar")
print(json.dumps({**counts, "fmu": fmu.name}))
"""


@pytest.mark.integration
@pytest.mark.skipif(not (compiler() and shutil.which("cmake")),
                    reason="no C compiler or cmake: native FMUs cannot be built here")
def test_a_native_build_derives_once_and_a_second_derives_nothing(tmp_path):
    folder = tmp_path / "cache"
    env = {**os.environ, "CVFMU_CACHE": str(folder)}

    def build(dest):
        done = subprocess.run([sys.executable, "-c", BUILD, str(FOURBAR), str(tmp_path / dest)],
                              check=True, env=env, capture_output=True, text=True)
        return json.loads(done.stdout.strip().splitlines()[-1])

    assert build("first") == {"derive": 1, "derivation": 1, "fmu": "FourBar.fmu"}
    assert build("second") == {"derive": 0, "derivation": 0, "fmu": "FourBar.fmu"}
    assert sum(n.endswith(cache.DERIVATION_SUFFIX) for n in _files(folder)) == 1
