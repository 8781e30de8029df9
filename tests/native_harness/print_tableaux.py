"""Print the Runge-Kutta tableaux the native runtime uses as C data (17 significant digits,
which round-trips every double): one for each name of cvfmu.native.build.NATIVE_INTEGRATORS,
in its order, read from the class cvfmu.engine.integrators.INTEGRATORS[name] (scipy's own
for its pairs), and for each the cvfmu_tableau entry of cvfmu_rk.h that says how the step
uses it (which stages the error estimate sums; whether the post-step hook runs before the
last stage, as cvfmu.engine.integrators._ImposeBeforeLastStage does for Kutta-Merson). The
table CVFMU_TABLEAUX and its count CVFMU_N_TABLEAUX are all the C side knows of the
integrators: an integrator is an index into it, its name the option's value.
Run: python tests/native_harness/print_tableaux.py > src/cvfmu/native/runtime/cvfmu_tableaux.h
"""
import re

import numpy as np
import scipy

from cvfmu.engine.integrators import INTEGRATORS, _ImposeBeforeLastStage
from cvfmu.native.build import NATIVE_INTEGRATORS


def arr(name, values):
    values = np.asarray(values, dtype=float)
    width = values.shape[1] if values.ndim == 2 else 3  # a matrix prints one row a line
    values = values.ravel()
    body = ",\n    ".join(", ".join(f"{v:.17g}" for v in values[i:i + width])
                          for i in range(0, values.size, width))
    return f"static const double {name}[{values.size}] = {{\n    {body}\n}};\n"


def tableau(name):
    """The C arrays and the CVFMU_TABLEAUX entry of integrator `name`."""
    cls = INTEGRATORS[name]
    tag = "cvfmu_" + re.sub(r"\W", "_", name).lower()
    s = cls.n_stages
    hooked_first = issubclass(cls, _ImposeBeforeLastStage)
    # _ImposeBeforeLastStage's error estimate sums E[:s]: f(t + h, y_new) is made after it
    error_stages = s if hooked_first else s + 1
    A = np.zeros((s, s))  # scipy's RK45.A is 6 x 5: pad to n_stages x n_stages
    A[:, :np.asarray(cls.A).shape[1]] = np.asarray(cls.A)[:s]
    # DOP853 has two error estimates (its combined norm): E5 the main one, E3 the other
    two = hasattr(cls, "E3") and hasattr(cls, "E5")
    errors = {"E5": cls.E5, "E3": cls.E3} if two else {"E": cls.E}
    for e in errors.values():
        assert np.asarray(e).shape == (s + 1,), (name, np.asarray(e).shape)
    arrays = [arr(f"{tag}_A", A), arr(f"{tag}_B", cls.B), arr(f"{tag}_C", cls.C),
              *(arr(f"{tag}_{key}", e) for key, e in errors.items())]
    e, e3 = (f"{tag}_E5", f"{tag}_E3") if two else (f"{tag}_E", "NULL")
    entry = (f"    {{\"{name}\", {s}, {cls.order}, {cls.error_estimator_order}, "
             f"{tag}_A, {tag}_B, {tag}_C,\n     {e}, {e3}, {error_stages}, "
             f"{int(hooked_first)}}},")
    source = next(k for k in cls.__mro__ if "A" in vars(k))  # the class with the tableau
    return f"/* {name}: {source.__module__}.{source.__qualname__} */\n" + "\n".join(arrays), entry


def main():
    tableaux = [tableau(name) for name in NATIVE_INTEGRATORS]
    print("/* Runge-Kutta tableaux as data, printed by tests/native_harness/print_tableaux.py")
    print(" * for cvfmu.native.build.NATIVE_INTEGRATORS from cvfmu.engine.integrators.INTEGRATORS")
    print(f" * (scipy {scipy.__version__}; 17 significant digits: every coefficient is the same double")
    print(" * as in Python). A is row-major n_stages x n_stages; E has n_stages + 1 entries (the")
    print(" * last weighs f(t + h, y_new)). CVFMU_TABLEAUX says how the engine uses each")
    print(" * (cvfmu_tableau in cvfmu_rk.h); an integrator is an index into it. Included by")
    print(" * cvfmu_rk.c only. */")
    print("#ifndef CVFMU_TABLEAUX_H\n#define CVFMU_TABLEAUX_H\n")
    print('#include <stddef.h>\n\n#include "cvfmu_rk.h"\n')
    for arrays, _ in tableaux:
        print(arrays)
    print(f"#define CVFMU_N_TABLEAUX {len(tableaux)}\n")
    print("/* in the order of cvfmu.native.build.NATIVE_INTEGRATORS: name, stages, order,")
    print(" * error order, A, B, C, E, E3, error stages, hook before the last stage */")
    print("static const cvfmu_tableau CVFMU_TABLEAUX[CVFMU_N_TABLEAUX] = {")
    for _, entry in tableaux:
        print(entry)
    print("};\n")
    print("#endif")


if __name__ == "__main__":
    main()
