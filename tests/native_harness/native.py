"""ctypes binding of the native runtime (src/cvfmu/native/runtime) with a hand-written C
model, for tests that compare it with the Python reference. Builds a shared library with gcc:
the runtime's sources plus the model's C file, -ffp-contract=off (no fused multiply-adds the
reference does not make)."""
from __future__ import annotations

import ctypes
import shutil
import subprocess
from pathlib import Path

import numpy as np

from cvfmu.native.build import NATIVE_INTEGRATORS, trsm_fused
from cvfmu.engine.simulation import MAX_STEPS, MAX_STEPS_PER_SECOND

ROOT = Path(__file__).resolve().parents[2]
RUNTIME = ROOT / "src" / "cvfmu" / "native" / "runtime"
HERE = Path(__file__).resolve().parent
CFLAGS = ["-std=c99", "-O2", "-Wall", "-Wextra", "-pedantic", "-Werror", "-ffp-contract=off",
          "-fPIC", "-shared", f"-DCVFMU_FUSED_TRSM={int(trsm_fused())}"]
METHODS = {"none": 0, "reimpose": 1, "baumgarte": 2}
#: an integrator is its index in NATIVE_INTEGRATORS, the order of the C table (cvfmu_tableaux.h)
INTEGRATORS = {name: k for k, name in enumerate(NATIVE_INTEGRATORS)}


def gcc() -> str | None:
    return shutil.which("gcc")


def build(model_c: Path, out_dir: Path) -> Path:
    """The shared library of the runtime and one model file."""
    lib = out_dir / f"lib{model_c.stem}.so"
    # every room of the runtime but the FMI binding (which needs the FMI headers)
    sources = [*sorted(p for p in RUNTIME.glob("*.c") if not p.name.startswith("cvfmu_fmi")),
               model_c]
    subprocess.run([gcc(), *CFLAGS, f"-I{RUNTIME}", "-o", str(lib), *map(str, sources), "-lm"],
                   check=True, capture_output=True, text=True)
    return lib


class Options(ctypes.Structure):
    _fields_ = [("method", ctypes.c_int), ("project_positions", ctypes.c_int),
                ("integrator", ctypes.c_int), ("rtol", ctypes.c_double),
                ("atol", ctypes.c_double), ("alpha", ctypes.POINTER(ctypes.c_double)),
                ("beta", ctypes.POINTER(ctypes.c_double)),
                ("track_diagnostics", ctypes.c_int),
                ("coordinate_names", ctypes.POINTER(ctypes.c_char_p)),
                ("speed_names", ctypes.POINTER(ctypes.c_char_p)),
                ("max_steps", ctypes.c_double), ("max_steps_per_second", ctypes.c_double)]


class Counters(ctypes.Structure):
    _fields_ = [("n_steps", ctypes.c_long), ("n_rhs", ctypes.c_long),
                ("max_abs_V", ctypes.c_double), ("max_residual", ctypes.c_double),
                ("projection_energy", ctypes.c_double), ("h", ctypes.c_double)]


class ModelSizes(ctypes.Structure):  # the leading fields of cvfmu_model
    _fields_ = [("name", ctypes.c_char_p)] + [(k, ctypes.c_int) for k in
                                              ("nq", "n", "m", "nh", "nw", "np", "ne", "nout")]


_D = ctypes.POINTER(ctypes.c_double)


def _arr(values):
    values = np.ascontiguousarray(values, dtype=float)
    return values, values.ctypes.data_as(_D)


class Library:
    def __init__(self, path: Path, model_symbol: str):
        self.lib = lib = ctypes.CDLL(str(path))
        getattr(lib, model_symbol).restype = ctypes.c_void_p
        self.model = getattr(lib, model_symbol)()
        self.sizes = ModelSizes.from_address(self.model)
        lib.cvfmu_sim_new.restype = ctypes.c_void_p
        lib.cvfmu_sim_new.argtypes = [ctypes.c_void_p, ctypes.POINTER(Options),
                                      ctypes.c_char_p, ctypes.c_size_t]
        lib.cvfmu_sim_free.argtypes = [ctypes.c_void_p]
        lib.cvfmu_sim_init.argtypes = [ctypes.c_void_p, _D, ctypes.POINTER(ctypes.c_int), _D,
                                       _D, _D, ctypes.c_int, ctypes.c_double]
        lib.cvfmu_sim_advance_to.argtypes = [ctypes.c_void_p, ctypes.c_double]
        lib.cvfmu_sim_set_input.argtypes = [ctypes.c_void_p, ctypes.c_int, ctypes.c_double]
        lib.cvfmu_sim_error.restype = ctypes.c_char_p
        lib.cvfmu_sim_error.argtypes = [ctypes.c_void_p]
        lib.cvfmu_sim_time.restype = ctypes.c_double
        lib.cvfmu_sim_time.argtypes = [ctypes.c_void_p]
        for name in ("cvfmu_sim_q", "cvfmu_sim_u", "cvfmu_sim_inputs"):
            getattr(lib, name).restype = _D
            getattr(lib, name).argtypes = [ctypes.c_void_p]
        lib.cvfmu_sim_violation.argtypes = [ctypes.c_void_p, _D, _D]
        lib.cvfmu_sim_outputs.argtypes = [ctypes.c_void_p, _D]
        lib.cvfmu_sim_counters.argtypes = [ctypes.c_void_p, ctypes.POINTER(Counters)]
        lib.cvfmu_sim_note_count.argtypes = [ctypes.c_void_p]
        lib.cvfmu_sim_note.restype = ctypes.c_char_p
        lib.cvfmu_sim_note.argtypes = [ctypes.c_void_p, ctypes.c_int]
        lib.cvfmu_sim_state_size.restype = ctypes.c_size_t
        lib.cvfmu_sim_state_size.argtypes = [ctypes.c_void_p]
        lib.cvfmu_sim_get_state.argtypes = [ctypes.c_void_p, _D]
        lib.cvfmu_sim_set_state.argtypes = [ctypes.c_void_p, _D, ctypes.c_size_t]
        lib.cvfmu_integrator_name.restype = ctypes.c_char_p
        lib.cvfmu_integrator_name.argtypes = [ctypes.c_int]
        lib.cvfmu_integrator_index.argtypes = [ctypes.c_char_p]

    def integrators(self) -> tuple[str, ...]:
        """The integrators of the C table, in its order (cvfmu_integrator_name)."""
        lib = self.lib
        return tuple(lib.cvfmu_integrator_name(k).decode()
                     for k in range(lib.cvfmu_integrator_count()))


class NativeError(RuntimeError):
    pass


class NativeSimulation:
    """The native twin of cvfmu.Simulation for one model library."""

    def __init__(self, library: Library, *, p, q0, u0, w0=(), method="reimpose",
                 integrator="kutta_merson", rtol=1e-8, atol=1e-10, project_positions=False,
                 alpha=0.0, beta=0.0, consistent_start=True, track=True, on=None,
                 coordinate_names=None, speed_names=None, max_steps=MAX_STEPS,
                 max_steps_per_second=MAX_STEPS_PER_SECOND):
        self.L, lib, sz = library, library.lib, library.sizes
        m = sz.m
        self._alpha, a_ptr = _arr(np.broadcast_to(np.asarray(alpha, float), (m,)))
        self._beta, b_ptr = _arr(np.broadcast_to(np.asarray(beta, float), (m,)))
        self._names = []
        names_ptrs = []
        for names in (coordinate_names, speed_names):
            if names is None:
                names_ptrs.append(None)
            else:
                arr = (ctypes.c_char_p * len(names))(*[s.encode() for s in names])
                self._names.append(arr)
                names_ptrs.append(ctypes.cast(arr, ctypes.POINTER(ctypes.c_char_p)))
        opts = Options(METHODS[method], int(project_positions), INTEGRATORS[integrator],
                       rtol, atol, a_ptr, b_ptr, int(track), names_ptrs[0], names_ptrs[1],
                       max_steps, max_steps_per_second)
        err = ctypes.create_string_buffer(1024)
        self.sim = lib.cvfmu_sim_new(library.model, ctypes.byref(opts), err, 1024)
        if not self.sim:
            raise NativeError(err.value.decode())
        self.nq, self.n, self.m, self.nw, self.nout = sz.nq, sz.n, sz.m, sz.nw, sz.nout
        keep = [_arr(p), _arr(q0), _arr(u0), _arr(w0 if len(w0) else [0.0])]
        on_arr = None if on is None else (ctypes.c_int * len(on))(*on)
        rc = lib.cvfmu_sim_init(self.sim, keep[0][1], on_arr, keep[1][1], keep[2][1],
                                keep[3][1] if self.nw else None, int(consistent_start), 0.0)
        if rc:
            raise NativeError(self.error)

    def __del__(self):
        if getattr(self, "sim", None):
            self.L.lib.cvfmu_sim_free(self.sim)
            self.sim = None

    @property
    def error(self) -> str:
        return self.L.lib.cvfmu_sim_error(self.sim).decode()

    def advance_to(self, t):
        if self.L.lib.cvfmu_sim_advance_to(self.sim, t):
            raise NativeError(self.error)

    def set_input(self, k, value):
        if self.L.lib.cvfmu_sim_set_input(self.sim, k, value):
            raise NativeError(self.error)

    @property
    def t(self):
        return self.L.lib.cvfmu_sim_time(self.sim)

    @property
    def q(self):
        return np.ctypeslib.as_array(self.L.lib.cvfmu_sim_q(self.sim), (self.nq,)).copy()

    @property
    def u(self):
        return np.ctypeslib.as_array(self.L.lib.cvfmu_sim_u(self.sim), (self.n,)).copy()

    def violation(self):
        V, r = np.zeros(max(self.m, 1)), np.zeros(max(self.m, 1))
        self.L.lib.cvfmu_sim_violation(self.sim, V.ctypes.data_as(_D), r.ctypes.data_as(_D))
        return V[:self.m], r[:self.m]

    def outputs(self):
        y = np.zeros(max(self.nout, 1))
        self.L.lib.cvfmu_sim_outputs(self.sim, y.ctypes.data_as(_D))
        return y[:self.nout]

    def counters(self) -> dict:
        c = Counters()
        self.L.lib.cvfmu_sim_counters(self.sim, ctypes.byref(c))
        return {k: getattr(c, k) for k, _ in Counters._fields_}

    @property
    def notes(self) -> list[str]:
        lib = self.L.lib
        return [lib.cvfmu_sim_note(self.sim, k).decode()
                for k in range(lib.cvfmu_sim_note_count(self.sim))]

    def get_state(self) -> np.ndarray:
        state = np.zeros(self.L.lib.cvfmu_sim_state_size(self.sim))
        self.L.lib.cvfmu_sim_get_state(self.sim, state.ctypes.data_as(_D))
        return state

    def set_state(self, state):
        state = np.ascontiguousarray(state, dtype=float)
        if self.L.lib.cvfmu_sim_set_state(self.sim, state.ctypes.data_as(_D), state.size):
            raise NativeError(self.error)
